"""The adversarial round as written out in :mod:`sb3_decairl.trainers.adversarial`: k discriminator updates on expert and
rollout batches, then the relabelling, for every adversarial trainer; the discriminators as parts; the behaviour-cloning
term as a loss-term object handed to the generator."""

from __future__ import annotations

import pytest

from sb3_decairl.baselines import MAAIRL, DecGAIL, SuperSuitPPO
from sb3_decairl.baselines.gail import GAILDiscriminator, PenalizedGAILDiscriminator, gail_discriminator_step, gradient_penalty
from sb3_decairl.dec_airl import AIRLDiscriminator, DecAIRL
from sb3_decairl.envs import OnionSortingVecEnv
from sb3_decairl.trainers.adversarial import AdversarialTrainer
from sb3_decairl.trainers.bc_loss import BCLoss

SMALL = {"n_steps": 32, "batch_size": 64, "n_epochs": 1, "demo_batch_size": 48, "reward_hid_sizes": (16,),
         "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}
ROUND = 4 * 32


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(500)


def _build(cls, demos, **kwargs):
    if cls is SuperSuitPPO:
        return SuperSuitPPO("sb3_decairl/OnionSorting-v0", demos, seed=0, n_envs=4, **{**SMALL, **kwargs})
    return cls(OnionSortingVecEnv(4, seed=0), demos, seed=0, **{**SMALL, **kwargs})


@pytest.mark.parametrize("cls", [DecAIRL, MAAIRL, DecGAIL, SuperSuitPPO])
def test_every_round_is_k_discriminator_updates_then_the_relabelling(cls, demos, monkeypatch):
    trainer = _build(cls, demos, n_disc_updates_per_round=3)
    assert isinstance(trainer, AdversarialTrainer) and type(trainer)._round is AdversarialTrainer._round
    calls = []
    part = trainer.discriminator
    update, relabel = part.update, part.relabel
    monkeypatch.setattr(part, "update", lambda expert, generated: calls.append(("update", len(expert), len(generated)))
                        or update(expert, generated))
    monkeypatch.setattr(part, "relabel", lambda rollout: calls.append(("relabel", len(rollout))) or relabel(rollout))
    trainer.learn(2 * ROUND)
    one_round = [("update", 48, 48)] * 3 + [("relabel", ROUND)]
    assert calls == 2 * one_round
    assert set(trainer._disc_stats) >= {"loss", "acc_expert", "acc_gen"}  # the part's last update


def test_the_discriminators_are_parts_the_trainers_take(demos):
    airl, ma_airl, gail, supersuit = (_build(c, demos) for c in (DecAIRL, MAAIRL, DecGAIL, SuperSuitPPO))
    assert type(airl.discriminator) is AIRLDiscriminator and not airl.discriminator.per_agent
    assert type(ma_airl.discriminator) is AIRLDiscriminator and ma_airl.discriminator.per_agent
    assert type(supersuit.discriminator) is AIRLDiscriminator
    assert type(gail.discriminator) is PenalizedGAILDiscriminator and not gail.discriminator.reads_log_pi
    for trainer in (airl, ma_airl, gail, supersuit):  # the net and optimizer the file saves are the part's
        assert trainer.disc_optimizer is trainer.discriminator.optimizer
    for trainer in (ma_airl, gail, supersuit):  # their learned reward is the discriminator's
        assert trainer.reward_net is trainer.discriminator.net
    # DecAIRL's is a reward net of its own, trained by a part of the same kind beside the discriminator
    assert type(airl.reward_discriminator) is AIRLDiscriminator and airl.reward_net is airl.reward_discriminator.net
    assert airl.reward_net is not airl.discriminator.net
    assert _build(DecAIRL, demos, separate_reward_net=False).reward_net is not None
    airl.gen_reward = "softplus"  # the setting is the part's
    assert airl.discriminator.gen_reward == "softplus" and airl._config()["gen_reward"] == "softplus"
    with pytest.raises(ValueError, match="gen_reward"):
        airl.gen_reward = "gail"
    with pytest.raises(ValueError, match="softplus"):
        gail.gen_reward = "airl"


def test_the_bc_term_is_a_loss_term_object_handed_to_the_generator(demos):
    trainer = _build(DecAIRL, demos, bc_coef=0.5)
    trainer.learn(ROUND)
    term = trainer.gen_algo.aux_loss_fn
    assert isinstance(term, BCLoss) and term.coef == 0.5 and term.generator is trainer.gen_algo
    assert term().requires_grad and term().item() > 0
    paper = _build(DecAIRL, demos, bc_coef=0.0)
    paper.learn(ROUND)
    assert paper.bc_loss() is None and paper.gen_algo.aux_loss_fn is None


def test_the_gail_parts_keep_their_earlier_import_paths():
    from sb3_decairl.baselines import co_gail, dec_gail
    from sb3_decairl.baselines.co_gail import nets

    assert nets.GAILDiscriminator is co_gail.GAILDiscriminator is GAILDiscriminator
    assert nets.gradient_penalty is co_gail.gradient_penalty is gradient_penalty
    assert dec_gail.gail_discriminator_step is gail_discriminator_step
