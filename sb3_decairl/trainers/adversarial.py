"""The adversarial round written out: the trainer base of Dec-AIRL, MA-AIRL, DecGAIL and SuperSuitPPO, and the
discriminator part each of them takes (docs/design.md, 3.1).

A round is the paper's Algorithm 1 once (:meth:`AdversarialTrainer._round`):

1. the generator collects a rollout with its current policies (SB3's ``collect_rollouts``, inside its own ``learn``);
2. the discriminator is updated ``n_disc_updates_per_round`` times, each on a batch of expert rows and as many rollout
   rows (:meth:`Discriminator.update`);
3. the rollout is relabelled with the discriminator's reward (:meth:`Discriminator.relabel`);
4. the trainer's own reward learning on the same rollout, if any (:meth:`AdversarialTrainer._learn_reward`:
   DecAIRL's separate reward net, which the generator's rewards do not read);
5. the generator updates on the relabelled rollout (SB3's ``train``), with the trainer's behaviour-cloning term, where
   set, in every minibatch loss (a :class:`~sb3_decairl.trainers.bc_loss.BCLoss` the trainer hands it).

Steps 2 to 4 run where SB3 lets a round run between a rollout and its update without taking ``learn`` apart: DecPPO's
reward hook (``reward_fn``) calls the trainer's :meth:`~AdversarialTrainer._relabel`, which reads the rollout as a
:class:`Batch` and returns :meth:`~AdversarialTrainer._round`'s rewards (SuperSuitPPO's rollout-end callback does the
same for SB3's PPO). So callbacks, progress bars, tensorboard, ``VecNormalize`` and bit-identical resumes behave as in
SB3.

The discriminators are parts, not trainer internals: AIRL's ``D = sigmoid(f - log pi)``
(:class:`~sb3_decairl.dec_airl.discriminator.AIRLDiscriminator`, with ``log pi`` per agent for MA-AIRL) and GAIL's
``D = sigmoid(d(s, a))`` with a gradient penalty (:class:`~sb3_decairl.baselines.gail.PenalizedGAILDiscriminator`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch as th
from torch import nn

from sb3_decairl.trainers.base import DemoTrainer


@dataclass(frozen=True)
class Batch:
    """Rows a discriminator reads: the reward net's inputs and the policy's ``log pi`` term of each row.

    :param inputs: ``(obs, acts, next_obs, terminated)`` tensors (the true joint states, the joint actions), or the
        first of them that the discriminator's net reads (GAIL's ``d(s, a)`` in Co-GAIL: ``(obs, acts)``)
    :param log_pi: the ``log pi`` the discriminator's logit subtracts (joint ``[B]``, per agent ``[B, n_agents]``, or
        zeros for a discriminator that reads none)
    :param policy_obs: the observations the policy acted on (where they differ from the true states of ``inputs``),
        for ``log pi`` of other actions; ``None``: the states of ``inputs``
    :param masks: the joint action masks of the rows (``[B, sum_i n_i]``), or ``None``
    :param mix_weights: where drawn with the rows, the weights ``[B]`` in ``[0, 1]`` of the interpolates between these
        expert rows and the pair's rollout rows (a gradient penalty's, GAIL's part); ``None``: the part draws its own
    """

    inputs: tuple[th.Tensor, ...]
    log_pi: th.Tensor
    policy_obs: th.Tensor | None = None
    masks: np.ndarray | None = None
    mix_weights: th.Tensor | None = None

    def __len__(self) -> int:
        return int(self.inputs[0].shape[0])

    def rows(self, index: Any) -> Batch:
        """The batch of the rows ``index`` selects (an index tensor or array, or a slice)."""
        mask_index = index.cpu().numpy() if isinstance(index, th.Tensor) else index
        return Batch(tuple(x[index] for x in self.inputs), self.log_pi[index],
                     None if self.policy_obs is None else self.policy_obs[index],
                     None if self.masks is None else self.masks[mask_index],
                     None if self.mix_weights is None else self.mix_weights[index])


class Discriminator:
    """The round's discriminator: a net, its optimizer, one update step and the relabelling of a rollout.

    Subclasses give :meth:`update` and :meth:`generator_reward` (and, where the logit has no ``log pi`` term,
    ``reads_log_pi = False``).

    :param net: the discriminator's network, ``forward_parts(obs, acts, next_obs, terminated) -> (f, g)``: the logit's
        reward part ``f`` and the learned reward ``g`` reported
    :param optimizer: its optimizer
    """

    #: whether the logit subtracts the policy's ``log pi`` (AIRL's does, GAIL's does not)
    reads_log_pi = True
    #: the generator's reward the part gives (its name, as the trainers' ``gen_reward`` argument takes it)
    gen_reward: str

    def __init__(self, net: nn.Module, optimizer: th.optim.Optimizer) -> None:
        self.net = net
        self.optimizer = optimizer
        #: the last update's loss and accuracies
        self.stats: dict[str, float] = {}
        #: what the last relabelling reported (the learned reward's mean)
        self.relabel_stats: dict[str, float] = {}

    def log_pi(self, agent_log_probs: th.Tensor) -> th.Tensor:
        """The logit's ``log pi`` from per-agent log-probs ``[B, n_agents]``: the joint one, their sum."""
        return agent_log_probs.sum(dim=1)

    def update(self, expert: Batch, generated: Batch) -> dict[str, float]:
        """One gradient step on ``expert`` rows (label 1) and as many ``generated`` rows (label 0).

        :return: the step's loss and accuracies (also kept in :attr:`stats`)
        """
        raise NotImplementedError

    def generator_reward(self, f: th.Tensor, log_pi: th.Tensor) -> th.Tensor:
        """The generator's reward from the logit's reward part ``f`` and the rows' ``log pi``."""
        raise NotImplementedError

    def relabel(self, rollout: Batch) -> th.Tensor:
        """The generator's reward of every rollout row under the current discriminator (eval mode: its input
        statistics untouched; no gradient)."""
        with th.no_grad():
            self.net.eval()
            f, g = self.net.forward_parts(*rollout.inputs)
            self.net.train()
        self.relabel_stats = {"learned_reward_mean": float(g.mean())}
        return self.generator_reward(f, rollout.log_pi)


class AdversarialTrainer(DemoTrainer):
    """A trainer whose round is the paper's Algorithm 1 (:meth:`_round`) around an SB3 generator.

    Subclasses build :attr:`discriminator`, set :attr:`demo_batch_size` and :attr:`n_disc_updates_per_round`, read a
    rollout as a :class:`Batch` in their generator's hook (:meth:`_relabel`) and give the expert rows
    (:meth:`_expert_batch`). A subclass whose round draws its batch pairs otherwise overrides
    :meth:`_discriminator_batches` (Co-GAIL: passes over the whole rollout) and needs no ``n_disc_updates_per_round``.
    """

    #: the round's discriminator part
    discriminator: Discriminator
    #: expert rows (and as many rollout rows) per discriminator update
    demo_batch_size: int
    #: discriminator updates per round (Algorithm 1's k)
    n_disc_updates_per_round: int

    # ------------------------------------------------------------------ the round
    def _round(self, rollout: Batch) -> th.Tensor:
        """One round of the paper's Algorithm 1, between the generator's rollout and its update:

        1. the generator has collected ``rollout`` with its current policies (SB3's ``collect_rollouts``, which hands
           it to the trainer's reward hook, :meth:`_relabel`, which reads it as a :class:`Batch` and calls this);
        2. the discriminator is updated ``n_disc_updates_per_round`` times, each on ``demo_batch_size`` expert rows
           (label 1) and as many rollout rows (label 0);
        3. the rollout is relabelled with the learned reward (the rewards returned);
        4. the trainer's reward learning of its own, if any, on the same rollout (:meth:`_learn_reward`: DecAIRL's
           separate reward net), which changes nothing the generator gets;
        5. the generator then updates on the rewards (SB3's ``train``), with the behaviour-cloning term
           :meth:`bc_loss` in every minibatch loss where ``bc_coef > 0``.

        :param rollout: the whole rollout, as the discriminator reads it
        :return: the generator's reward of every rollout row
        """
        for expert, generated in self._discriminator_batches(rollout):
            self.discriminator.update(expert, generated)
        rewards = self.discriminator.relabel(rollout)
        self._learn_reward(rollout)
        return rewards

    def _learn_reward(self, rollout: Batch) -> None:
        """Step 4 of the round: reward learning beside the discriminator on the round's rollout; none here."""

    def _discriminator_batches(self, rollout: Batch) -> list[tuple[Batch, Batch]]:
        """The round's ``n_disc_updates_per_round`` (expert, rollout) batch pairs of ``demo_batch_size`` rows each
        (fewer where the rollout is smaller), drawn from the demo-sampling stream before any update
        (:meth:`_batch_pairs`)."""
        return self._batch_pairs(rollout, self.n_disc_updates_per_round, self.demo_batch_size, self._rng)

    def _batch_pairs(self, rollout: Batch, k: int, batch_size: int, rng: np.random.Generator) -> list[tuple[Batch, Batch]]:
        """``k`` (expert, rollout) batch pairs of ``batch_size`` rows each (fewer where the rollout is smaller), drawn
        from ``rng``. The policy does not change during the updates, so the expert rows' ``log pi`` of all of them is
        computed in one pass."""
        if k == 0:
            return []
        n = min(batch_size, len(rollout))
        rows = self._disc_expert_rows()
        draws = []
        for _ in range(k):
            gen_idx = th.as_tensor(rng.integers(0, len(rollout), size=n), device=self.device)
            draws.append((gen_idx, rows[rng.choice(len(rows), size=n, replace=n > len(rows))]))
        expert = self._expert_batch(np.concatenate([idx for _, idx in draws]))
        return [(expert.rows(slice(i * n, (i + 1) * n)), rollout.rows(gen_idx)) for i, (gen_idx, _) in enumerate(draws)]

    def _disc_expert_rows(self) -> np.ndarray:
        """The demonstration rows the discriminator's expert batches are drawn from (those usable under the masks)."""
        return self._expert_rows

    def _expert_batch(self, idx: np.ndarray) -> Batch:
        """Demonstration rows ``idx`` as the discriminator reads them, with the current policy's ``log pi``."""
        raise NotImplementedError

    @property
    def _disc_stats(self) -> dict[str, float]:
        """The last discriminator update's loss and accuracies."""
        return self.discriminator.stats

    # ------------------------------------------------------------------ the discriminator's settings, net and optimizer
    @property
    def gen_reward(self) -> str:
        """The generator's reward (the trainer's ``gen_reward`` argument), the discriminator's."""
        return self.discriminator.gen_reward

    @gen_reward.setter
    def gen_reward(self, kind: str) -> None:
        self.discriminator.gen_reward = kind

    @property
    def reward_net(self) -> nn.Module:
        """The discriminator's network (the learned reward is its ``base``)."""
        return self.discriminator.net

    @property
    def disc_optimizer(self) -> th.optim.Optimizer:
        """The discriminator's optimizer."""
        return self.discriminator.optimizer

