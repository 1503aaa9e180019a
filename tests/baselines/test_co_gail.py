"""Co-GAIL baseline: gradient penalty, reward scaling, latent code, recognition losses, masks, persistence, learning."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest
import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.vec_env import VecNormalize

from sb3_decairl.baselines import CoGAIL
from sb3_decairl.baselines.gail import PenalizedGAILDiscriminator
from sb3_decairl.baselines.co_gail import (
    CoGAILAgentPolicy,
    GAILDiscriminator,
    RecognitionNet,
    ReturnNormalizer,
    code_consistency_loss,
    gradient_penalty,
)
from sb3_decairl.baselines.latent import LatentCodeLayout, LatentCodeVecEnv
from sb3_decairl.evaluation.callbacks import LBACallback
from sb3_decairl.demos import JointDemos
from sb3_decairl.evaluation import evaluate_team, lba
from sb3_decairl.envs.onion.model import N_ACTIONS
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import onion_action_masks, onion_static_metrics
from sb3_decairl.trainers.adversarial import AdversarialTrainer, Batch

#: a tiny budget: 4 envs x 32 steps per round, small nets, short warm-ups
SMALL = {
    "n_steps": 32,
    "batch_size": 64,
    "n_epochs": 2,
    "demo_batch_size": 64,
    "disc_epochs": 1,
    "disc_warmup_epochs": 2,
    "bc_epochs": 1,
    "policy_kwargs": {"net_arch": {"pi": [32], "vf": [32]}},
    "disc_hid_sizes": (32,),
}


@pytest.fixture(scope="module")
def demos(onion_demos) -> JointDemos:
    return onion_demos(2000)


def small_trainer(demos: JointDemos, seed: int = 0, n_envs: int = 4, **kwargs) -> CoGAIL:
    return CoGAIL(OnionSortingVecEnv(n_envs, seed=seed), demos, seed=seed, **{**SMALL, **kwargs})


def random_masked_actions(rng: np.random.Generator, masks: np.ndarray) -> np.ndarray:
    """One allowed action per agent and env, uniformly among the allowed ones."""
    out = np.zeros((masks.shape[0], 2), dtype=np.int64)
    for i, row in enumerate(masks):
        for k in range(2):
            out[i, k] = rng.choice(np.flatnonzero(row[k * N_ACTIONS : (k + 1) * N_ACTIONS]))
    return out


# ---------------------------------------------------------------------- the gradient penalty
def test_gradient_penalty_of_a_linear_discriminator_is_lambda_times_norm_minus_one_squared():
    """For D(x) = w.x + b the gradient is w everywhere, so the penalty is lambda (||w|| - 1)^2 at any interpolate."""
    gen = th.Generator().manual_seed(0)
    w, b = th.randn(7, generator=gen), th.tensor(0.3)
    x_e, x_g, alpha = th.randn(5, 7, generator=gen), th.randn(5, 7, generator=gen), th.rand(5, generator=gen)
    penalty = gradient_penalty(lambda x: x @ w + b, x_e, x_g, alpha, lam=10.0)
    assert penalty.item() == pytest.approx(10.0 * (w.norm().item() - 1.0) ** 2, rel=1e-5)
    unit = w / w.norm()
    assert gradient_penalty(lambda x: x @ unit, x_e, x_g, alpha, lam=10.0).item() == pytest.approx(0.0, abs=1e-10)


@pytest.mark.parametrize("via", ["part", "disc_step"])
def test_disc_step_loss_is_bce_plus_the_penalty_on_one_hot_inputs(demos, via):
    """With a linear discriminator (no hidden layer) the step's loss is the two BCE terms (their sum, the official
    loss) plus 10 (||W|| - 1)^2: the round's part's update, and the earlier ``disc_step`` (deprecated) alike."""
    trainer = small_trainer(demos, disc_hid_sizes=())
    disc = trainer.reward_net
    assert isinstance(disc, GAILDiscriminator)
    linear = disc.net.mlp[0]
    assert isinstance(linear, th.nn.Linear) and len(disc.net.mlp) == 1
    obs, acts = trainer._expert_tensors
    e_obs, e_acts, g_obs = obs[:16], acts[:16], obs[16:32]
    g_acts = th.randint(0, N_ACTIONS, (16, 2), generator=th.Generator().manual_seed(1))
    inputs = disc.input_vectors(g_obs, g_acts)
    d = trainer.agent_layout.global_obs_dim
    assert inputs.shape == (16, d + 12) and th.equal(inputs[:, d : d + 6], F.one_hot(g_acts[:, 0], N_ACTIONS).float())
    w = linear.weight.detach().clone()
    disc.eval()
    with th.no_grad():
        # the step normalizes with statistics that include this batch: compute them the same way first
        stats = {k: v.clone() for k, v in disc.state_dict().items()}
        disc.train()
        logits = disc(th.cat([e_obs, g_obs]), th.cat([e_acts, g_acts]))
        disc.load_state_dict(stats)
    bce = F.binary_cross_entropy_with_logits(logits[:16], th.ones(16)) + F.binary_cross_entropy_with_logits(logits[16:], th.zeros(16))
    if via == "part":
        expert = Batch((e_obs, e_acts), th.zeros(16), mix_weights=th.rand(16))
        stats = trainer.discriminator.update(expert, Batch((g_obs, g_acts), th.zeros(16)))
        loss = stats["loss"] + stats["grad_penalty"]
        assert stats["loss"] == pytest.approx(bce.item(), rel=1e-6)
    else:
        with pytest.warns(DeprecationWarning, match="disc_step is deprecated"):
            loss = trainer.disc_step(e_obs, e_acts, g_obs, g_acts, th.rand(16))
    assert loss == pytest.approx(bce.item() + 10.0 * (w.norm().item() - 1.0) ** 2, rel=1e-5)
    assert not th.equal(linear.weight.detach(), w)


# ---------------------------------------------------------------------- reward
def test_return_normalizer_on_a_hand_computed_case():
    """R <- gamma R + r per env (reset after an episode end), var from SB3's RunningMeanStd (prior count 1e-4 at
    mean 0, var 1), reward / sqrt(var + 1e-8) with the variance after the step's update."""
    norm = ReturnNormalizer(gamma=0.5, n_envs=2)
    rewards = np.array([[1.0, 2.0], [3.0, -1.0], [2.0, 0.0]])
    dones = np.array([[False, True], [False, False], [False, False]])
    out = norm(rewards.reshape(-1), dones.reshape(-1)).reshape(3, 2)
    returns = [[1.0, 2.0], [3.5, -1.0], [3.75, -0.5]]  # env 1 restarts after step 0
    eps, seen = 1e-4, []
    for t in range(3):
        seen += returns[t]
        count = eps + len(seen)
        mean = sum(seen) / count
        var = (eps * 1.0 + sum(x * x for x in seen)) / count - mean**2
        np.testing.assert_allclose(out[t], rewards[t] / np.sqrt(var + 1e-8), rtol=1e-5)
    np.testing.assert_allclose(norm.returns, [3.75, -0.5])


def test_reward_is_the_logit_and_the_round_scales_it(demos):
    trainer = small_trainer(demos, disc_epochs=0, disc_warmup_epochs=0)
    obs, acts = demos.obs[:50], demos.acts[:50]
    reward = trainer.reward(obs, acts)
    with th.no_grad():
        trainer.reward_net.eval()
        logit = trainer.reward_net(th.as_tensor(obs), th.as_tensor(acts)).numpy()
        d = th.sigmoid(th.as_tensor(logit, dtype=th.float64))
    np.testing.assert_allclose(reward, logit, rtol=1e-6)
    np.testing.assert_allclose(reward, (th.log(d) - th.log1p(-d)).numpy(), rtol=1e-4, atol=1e-6)
    assert trainer.reward(obs[0], acts[0]) == pytest.approx(float(reward[0]), rel=1e-6)
    # the hook (no discriminator epochs here): the logit of the rollout divided by the running return std
    n = 4 * 8
    aug = trainer.latent.add_code(demos.obs[:n], np.full((n, 2), 0.5, dtype=np.float32))
    dones = demos.dones[:n]
    expected = ReturnNormalizer(trainer.gen_algo.gamma, 4)(trainer.reward(demos.obs[:n], demos.acts[:n]), dones)
    got = trainer.gen_algo.reward_fn(aug, demos.acts[:n], aug, dones)
    np.testing.assert_allclose(got, expected, rtol=1e-5)
    assert trainer.n_rounds == 1


# ---------------------------------------------------------------------- the round: the shared one, Co-GAIL's batches
def test_the_round_is_the_shared_one_with_the_gail_part(demos, monkeypatch):
    """The base's round (the part's update on every pair, then its relabelling), the shared GAIL part with the
    official loss and reward, and Co-GAIL's passes: the warm-up round's 2 passes of 128 / 64 = 2 batches, then 1."""
    trainer = small_trainer(demos)
    assert isinstance(trainer, AdversarialTrainer) and type(trainer)._round is AdversarialTrainer._round
    part = trainer.discriminator
    assert isinstance(part, PenalizedGAILDiscriminator) and not part.reads_log_pi
    assert part.bce == "sum" and part.gen_reward == trainer.gen_reward == "logit" and part.grad_penalty == 10.0
    assert type(trainer.reward_net) is GAILDiscriminator and trainer.reward_net is part.net
    assert trainer.disc_optimizer is part.optimizer and part.rng is trainer._rng
    with pytest.raises(ValueError, match="logit"):
        trainer.gen_reward = "softplus"
    calls = []
    update, relabel = part.update, part.relabel
    monkeypatch.setattr(part, "update", lambda expert, generated: calls.append(("update", len(expert), len(generated)))
                        or update(expert, generated))
    monkeypatch.setattr(part, "relabel", lambda rollout: calls.append(("relabel", len(rollout))) or relabel(rollout))
    trainer.learn(2 * 4 * 32)
    assert calls == [("update", 64, 64)] * 4 + [("relabel", 128)] + [("update", 64, 64)] * 2 + [("relabel", 128)]
    assert set(trainer._disc_stats) == {"loss", "grad_penalty", "acc", "acc_expert", "acc_gen"}


@pytest.mark.parametrize(("n_rows", "batch_size", "n_rounds"), [(150, 64, 0), (150, 64, 1), (40, 64, 1)])
def test_the_batches_are_drawn_ahead_in_the_order_of_the_epoch_loop(demos, n_rows, batch_size, n_rounds):
    """The pre-drawn pairs are those of the earlier loop (per pass a permutation of the rollout cut into full batches,
    per batch the expert rows and then the mixing weights, all from the trainer's stream), and leave the stream where
    that loop left it: 150 rows in batches of 64 (2 a pass, 22 rows left out), and a rollout smaller than a batch."""
    trainer = small_trainer(demos, demo_batch_size=batch_size, disc_warmup_epochs=3, disc_epochs=2)
    trainer.n_rounds = n_rounds  # 0: the warm-up round's 3 passes; then 2
    rng = np.random.default_rng(5)
    obs = th.as_tensor(rng.random((n_rows, trainer.agent_layout.global_obs_dim)), dtype=th.float32)
    acts = th.as_tensor(rng.integers(0, N_ACTIONS, (n_rows, 2)))
    rollout = Batch((obs, acts), th.zeros(n_rows))
    earlier = np.random.default_rng()
    earlier.bit_generator.state = trainer._rng.bit_generator.state
    pairs = trainer._discriminator_batches(rollout)

    expert_obs, expert_acts = trainer._expert_tensors
    n = min(batch_size, n_rows)
    expected = []
    for _ in range(3 if n_rounds == 0 else 2):  # the earlier _disc_epoch, draw by draw
        order = earlier.permutation(n_rows)
        for start in range(0, n_rows - n + 1, n):
            exp_idx = th.as_tensor(earlier.choice(trainer._expert_rows, size=n, replace=n > len(trainer._expert_rows)))
            alpha = th.as_tensor(earlier.uniform(size=n), dtype=th.float32)
            expected.append((th.as_tensor(order[start : start + n]), exp_idx, alpha))
    assert len(pairs) == len(expected) == (3 if n_rounds == 0 else 2) * (n_rows // n)
    for (expert, generated), (gen_idx, exp_idx, alpha) in zip(pairs, expected):
        assert th.equal(generated.inputs[0], obs[gen_idx]) and th.equal(generated.inputs[1], acts[gen_idx])
        assert th.equal(expert.inputs[0], expert_obs[exp_idx]) and th.equal(expert.inputs[1], expert_acts[exp_idx])
        assert th.equal(expert.mix_weights, alpha) and generated.mix_weights is None
        assert th.equal(expert.log_pi, th.zeros(n)) and th.equal(generated.log_pi, th.zeros(n))
    assert trainer._rng.bit_generator.state == earlier.bit_generator.state


def test_the_discriminator_answers_for_its_net_for_a_release(demos):
    """``CoGAIL.discriminator`` was the net; it is the round's part now, and the net's face (calling it, its state,
    its modes) reaches the net, ``reward_net``, with a DeprecationWarning."""
    trainer = small_trainer(demos)
    obs, acts = th.as_tensor(demos.obs[:10]), th.as_tensor(demos.acts[:10])
    with pytest.warns(DeprecationWarning, match="reward_net"):
        state = trainer.discriminator.state_dict()
    assert state.keys() == trainer.reward_net.state_dict().keys()
    with pytest.warns(DeprecationWarning, match="reward_net"):
        trainer.discriminator.eval()
    assert not trainer.reward_net.training
    with pytest.warns(DeprecationWarning, match="reward_net"):
        logits = trainer.discriminator(obs, acts)
    assert th.equal(logits, trainer.reward_net(obs, acts))
    with pytest.raises(AttributeError, match="no_such_thing"):
        trainer.discriminator.no_such_thing  # noqa: B018


# ---------------------------------------------------------------------- latent code
def test_latent_code_layout_puts_z_in_the_human_slice():
    raw = OnionSortingVecEnv(1).agent_layout
    codes = LatentCodeLayout(raw)
    assert codes.code_agent == "human" and codes.augmented.obs_dims == [raw.obs_dims[0], raw.obs_dims[1] + 2]
    assert codes.code_slice == slice(raw.global_obs_dim, raw.global_obs_dim + 2)
    s = np.random.default_rng(0).random((3, raw.global_obs_dim)).astype(np.float32)
    z = np.array([[0.1, -0.2]] * 3, dtype=np.float32)
    aug = codes.add_code(s, z)
    np.testing.assert_array_equal(codes.strip_code(aug), s)
    np.testing.assert_array_equal(codes.code_of(aug), z)
    np.testing.assert_array_equal(codes.augmented.local_obs(aug, "human")[:, -2:], z)
    robot_first = LatentCodeLayout(raw, code_agent="robot")
    aug_r = robot_first.add_code(s, z)
    np.testing.assert_array_equal(robot_first.augmented.local_obs(aug_r, "robot")[:, -2:], z)
    np.testing.assert_array_equal(robot_first.strip_code(aug_r), s)
    assert LatentCodeLayout.from_dict(codes.to_dict()).augmented == codes.augmented
    with pytest.raises(ValueError, match="code_agent"):
        LatentCodeLayout(raw, code_agent="dog")


def test_latent_code_is_uniform_constant_within_an_episode_resampled_at_its_start_and_seeded():
    def run(seed: int) -> tuple[list[np.ndarray], int]:
        venv = LatentCodeVecEnv(OnionSortingVecEnv(4, seed=0), seed=seed)
        rng = np.random.default_rng(0)
        obs = venv.reset()
        codes = [venv.codes_layout.code_of(obs)]
        episodes = 0
        for _ in range(250):
            masks = venv.action_masks()
            np.testing.assert_array_equal(masks, venv.venv.action_masks())
            np.testing.assert_array_equal(venv.action_mask_rule(obs), onion_action_masks(venv.codes_layout.strip_code(obs)))
            prev = codes[-1]
            obs, _, dones, infos = venv.step(random_masked_actions(rng, masks))
            z = venv.codes_layout.code_of(obs)
            np.testing.assert_array_equal(z[~dones], prev[~dones])
            for i in np.flatnonzero(dones):
                np.testing.assert_array_equal(venv.codes_layout.code_of(infos[i]["terminal_observation"]), prev[i])
                assert not np.array_equal(z[i], prev[i])
            episodes += int(dones.sum())
            codes.append(z)
        return codes, episodes

    codes, episodes = run(3)
    assert episodes >= 4
    every = np.concatenate(codes)
    assert every.min() >= -1.0 and every.max() <= 1.0 and every.std() > 0.3
    again, _ = run(3)
    assert all(np.array_equal(a, b) for a, b in zip(codes, again))
    other, _ = run(4)
    assert not np.array_equal(codes[0], other[0])
    venv = LatentCodeVecEnv(OnionSortingVecEnv(2, seed=0), seed=0)
    first = venv.codes_layout.code_of(venv.reset())
    assert not np.array_equal(first, venv.codes_layout.code_of(venv.reset()))  # every reset draws new codes


# ---------------------------------------------------------------------- recognition net and losses
def test_recognition_net_shapes():
    net = RecognitionNet(3, spaces.Discrete(4))
    assert [type(m) for m in net.net] == [th.nn.Linear, th.nn.ReLU, th.nn.Linear, th.nn.Tanh]
    assert net.net[0].in_features == 3 + 4 and net.net[0].out_features == 64 and net.net[2].out_features == 2
    z = net(th.randn(5, 3), th.tensor([0, 1, 2, 3, 0]))
    assert z.shape == (5, 2) and bool((z.abs() < 1).all())
    box = RecognitionNet(3, spaces.Box(-1, 1, (2,)))
    assert box.net[0].in_features == 5 and box(th.randn(5, 3), th.randn(5, 2)).shape == (5, 2)


def test_code_consistency_loss_by_hand():
    pred = th.tensor([[0.5, 0.0], [0.0, 0.0]])
    z = th.tensor([[0.5, 0.3], [0.3, 0.4]])
    assert code_consistency_loss(pred, z, 0.1).item() == pytest.approx(0.1 * (0.3 + 0.5) / 2)


def test_code_and_inverse_losses_match_the_nets_by_hand(demos):
    trainer = small_trainer(demos)
    gen, policy = trainer.gen_algo, trainer.gen_algo.policy
    q = policy.recognition.net
    rng = np.random.default_rng(0)
    s = th.as_tensor(demos.obs[:8])
    z = th.as_tensor(rng.uniform(-1, 1, (8, 2)).astype(np.float32))
    acts = th.as_tensor(demos.acts[:8])
    obs = th.cat([s, z], dim=1)  # the human is the last agent: [s, z]

    def q_by_hand(state, human):
        return th.tanh(q[2](th.relu(q[0](th.cat([state, F.one_hot(human, N_ACTIONS).float()], dim=1)))))

    expected_code = 0.1 * th.sqrt(((q_by_hand(s, acts[:, 1]) - z) ** 2).sum(dim=1)).mean()
    code = gen.code_loss(obs, acts)
    assert code.item() == pytest.approx(expected_code.item(), rel=1e-5)

    masks = onion_action_masks(demos.obs[:8])
    inv = gen.inverse_loss(s, acts[:, 1], masks)
    z_hat = q_by_hand(s, acts[:, 1])
    actor, head = policy.mlp_extractor.actor_nets[1], policy.action_nets[1]
    logits = head(actor(th.cat([s, z_hat], dim=1)))
    logits = th.where(th.as_tensor(masks[:, N_ACTIONS:]), logits, th.tensor(-1e8))
    expected_inv = -0.1 * F.log_softmax(logits, dim=1).gather(1, acts[:, 1:2]).mean()
    assert inv.item() == pytest.approx(expected_inv.item(), rel=1e-5)

    # gradients: the inverse loss trains q and the human's actor; the discrete code loss trains q only
    policy.zero_grad()
    inv.backward()
    assert q[0].weight.grad.abs().sum() > 0 and actor[0].weight.grad.abs().sum() > 0
    policy.zero_grad(set_to_none=True)
    gen.code_loss(obs, acts).backward()
    assert q[0].weight.grad.abs().sum() > 0 and actor[0].weight.grad is None


# ---------------------------------------------------------------------- masks
def test_rollouts_and_bc_act_under_the_onion_masks(demos):
    trainer = small_trainer(demos, bc_epochs=1)
    seen = []
    calls = []
    policy = trainer.policy
    evaluate = policy.evaluate_actions_per_agent

    def spy(obs, acts, masks=None):
        calls.append((obs.detach().numpy().copy(), masks))
        return evaluate(obs, acts, masks)

    policy.evaluate_actions_per_agent = spy
    trainer.pretrain_bc()
    policy.evaluate_actions_per_agent = evaluate
    assert calls
    for obs, masks in calls:
        assert masks is not None
        np.testing.assert_array_equal(masks, onion_action_masks(trainer.latent.strip_code(obs)))

    hook = trainer.gen_algo.reward_fn

    def capture(obs, acts, next_obs, dones, action_masks=None):
        seen.append((obs.copy(), acts.copy(), action_masks.copy()))
        return hook(obs, acts, next_obs, dones)

    trainer.gen_algo.reward_fn = capture
    trainer.learn(3 * 4 * 32)
    assert len(seen) == 3
    for obs, acts, masks in seen:
        np.testing.assert_array_equal(masks, onion_action_masks(trainer.latent.strip_code(obs)))
        assert trainer.agent_layout.actions_allowed(masks, acts).all()


def test_demo_rows_with_forbidden_actions_are_left_out(demos):
    acts = demos.acts.copy()
    masks = onion_action_masks(demos.obs)
    bad = np.flatnonzero(~masks[:, :N_ACTIONS].all(axis=1))[:5]
    acts[bad, 0] = [np.flatnonzero(~m[:N_ACTIONS])[0] for m in masks[bad]]
    # without recorded masks (recorded ones would refuse these rows outright), so the env's mask rule judges them
    corrupted = JointDemos(demos.obs, acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout,
                           truncated=demos.truncated, action_masks=None)
    with pytest.warns(UserWarning, match="forbids"):
        trainer = small_trainer(corrupted)
    assert not np.isin(bad, trainer._expert_rows).any()
    losses = trainer.pretrain_bc(1)
    assert np.isfinite(losses).all()


# ---------------------------------------------------------------------- persistence, seeding, deployment
def test_save_load_round_trip(demos, tmp_path):
    trainer = small_trainer(demos)
    trainer.learn(2 * 4 * 32)
    trainer.save(tmp_path / "cogail")
    path = tmp_path / "cogail.zip"
    with zipfile.ZipFile(path) as archive:
        assert sorted(archive.namelist()) == ["co_gail.json", "generator.pth", "tensors.pth"]
        tensors = th.load(io.BytesIO(archive.read("tensors.pth")), weights_only=True)
        generator = th.load(io.BytesIO(archive.read("generator.pth")), weights_only=True)
        config = json.loads(archive.read("co_gail.json"))
    assert any(k.startswith("recognition.") for k in generator["policy"])  # q is saved with the policy
    assert "__schedule__" in config["generator"]["hyperparameters"]["learning_rate"]  # the decay, as a schedule
    assert set(tensors) == {"discriminator", "disc_optimizer", "return_normalizer"}
    loaded = CoGAIL.load(path)
    for progress in (1.0, 0.6, 0.0):
        assert loaded.gen_algo.learning_rate(progress) == pytest.approx(trainer.gen_algo.learning_rate(progress))
    obs = demos.obs[:300]
    masks = onion_action_masks(obs)
    for state in (None, (np.random.default_rng(0).uniform(-1, 1, (300, 2)).astype(np.float32),)):
        a, _ = trainer.predict(obs, state, deterministic=True, action_masks=masks)
        b, _ = loaded.predict(obs, state, deterministic=True, action_masks=masks)
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(trainer.reward(obs, demos.acts[:300]), loaded.reward(obs, demos.acts[:300]))
    for key, value in trainer.policy.state_dict().items():
        assert th.equal(value, loaded.policy.state_dict()[key]), key
    assert loaded.normalizer.rms.var == trainer.normalizer.rms.var and loaded.n_rounds == 2 and loaded.bc_done
    robot_a, robot_b = trainer.agent_policy("robot"), loaded.agent_policy("robot")
    state = robot_a.observe_human(obs, demos.acts[:300, 1])
    np.testing.assert_array_equal(state[0], robot_b.observe_human(obs, demos.acts[:300, 1])[0])
    np.testing.assert_array_equal(robot_a.predict(obs, state, deterministic=True)[0], robot_b.predict(obs, state, deterministic=True)[0])
    resumed = CoGAIL.load(path, env=OnionSortingVecEnv(4, seed=1), demos=demos)
    resumed.learn(4 * 32, reset_num_timesteps=False)
    assert resumed.num_timesteps == 3 * 4 * 32 and resumed.n_rounds == 3


def test_same_seed_same_parameters(demos):
    def run(seed):
        trainer = small_trainer(demos, seed=seed)
        trainer.learn(2 * 4 * 32)
        return {**trainer.policy.state_dict(), **{f"d.{k}": v for k, v in trainer.reward_net.state_dict().items()}}

    a, b, c = run(1), run(1), run(2)
    assert all(th.equal(a[k], b[k]) for k in a)
    assert not all(th.equal(a[k], c[k]) for k in a)


def test_robot_policy_recovers_z_from_the_human(demos):
    trainer = small_trainer(demos)
    robot = trainer.agent_policy("robot")
    assert isinstance(robot, CoGAILAgentPolicy) and set(trainer.policies) == {"robot", "human"}
    obs, human = demos.obs[:20], demos.acts[:20, 1]
    masks = onion_action_masks(obs)
    a0, state0 = robot.predict(obs, deterministic=True, action_mask=masks[:, :N_ACTIONS])
    np.testing.assert_array_equal(state0[0], 0.0)
    np.testing.assert_array_equal(a0, trainer.predict(obs, deterministic=True, action_masks=masks)[0][:, 0])
    state = robot.observe_human(obs, human)
    with th.no_grad():
        z_hat = trainer.policy.recognize(th.as_tensor(obs), th.as_tensor(human)).numpy()
    np.testing.assert_allclose(state[0], z_hat, rtol=1e-6)
    a1, kept = robot.predict(obs, state, deterministic=True, action_mask=masks[:, :N_ACTIONS])
    np.testing.assert_array_equal(a1, trainer.predict(obs, state, deterministic=True, action_masks=masks)[0][:, 0])
    np.testing.assert_array_equal(kept[0], state[0])
    starts = np.zeros(20, dtype=bool)
    starts[:5] = True
    _, reset = robot.predict(obs, state, episode_start=starts, deterministic=True, action_mask=masks[:, :N_ACTIONS])
    np.testing.assert_array_equal(reset[0][:5], 0.0)
    np.testing.assert_array_equal(reset[0][5:], state[0][5:])
    single, _ = robot.predict(obs[0], deterministic=True, action_mask=masks[0, :N_ACTIONS])
    assert np.ndim(single) == 0


def test_options_are_checked(demos):
    with pytest.raises(ValueError, match="VecNormalize"):
        CoGAIL(VecNormalize(OnionSortingVecEnv(2, seed=0)), demos, **SMALL)
    with pytest.raises(ValueError, match="actor_obs"):
        small_trainer(demos, policy_kwargs={"actor_obs": "local"})
    with pytest.raises(ValueError, match="demo_batch_size"):
        small_trainer(demos, demo_batch_size=0)


class _Capture(KVWriter):
    def __init__(self) -> None:
        self.dumps: list[dict] = []

    def write(self, key_values, key_excluded, step=0) -> None:
        self.dumps.append(dict(key_values))


class _CountSteps(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.steps = 0

    def _on_step(self) -> bool:
        self.steps += 1
        return True


def test_callbacks_and_logging_run_through_the_generator(demos):
    """SB3 callbacks and the package's LBACallback (which asks ``model.predict`` on raw states) work, and the Co-GAIL
    losses and discriminator statistics are logged."""
    trainer = small_trainer(demos)
    capture = _Capture()
    trainer.set_logger(Logger(None, [capture]))
    counter = _CountSteps()
    held = demos.subsample(200, seed=1)
    tracker = LBACallback(held.obs, held.acts, held.agent_layout, onion_action_masks(held.obs))
    trainer.learn(2 * 4 * 32, callback=[counter, tracker])
    assert counter.steps == 2 * 32 and len(tracker.history) == 3
    assert all(0.0 <= h[agent] <= 1.0 for h in tracker.history for agent in ("robot", "human"))
    keys = set().union(*capture.dumps)
    for key in ("train/code_loss", "train/inv_loss", "disc/loss", "disc/grad_penalty", "disc/return_std", "bc/loss"):
        assert key in keys, key
    assert all(np.isfinite(d[k]) for d in capture.dumps for k in d if k.startswith(("train/code", "train/inv", "disc/")))


# ---------------------------------------------------------------------- learning
def test_bc_warm_start_fits_the_onion_demonstrations(demos):
    """BC alone fits the expert on its states: the human's LBA on the demonstration states (z = 0) passes 0.9."""
    trainer = small_trainer(demos, bc_epochs=30, bc_lr=1e-3, policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [32]}})
    masks = onion_action_masks(demos.obs)

    def human_lba() -> float:
        return lba(trainer, demos.obs, expert_actions=demos.acts, agent_layout=trainer.agent_layout, action_masks=masks)["human"]

    before = human_lba()
    losses = trainer.pretrain_bc()
    after = human_lba()
    assert losses[-1] < losses[0]
    assert before < 0.9 < after, (before, after)
    metrics = onion_static_metrics(trainer, demos)
    assert metrics["lba_demo_human"] == pytest.approx(after)
    team = evaluate_team(OnionSortingVecEnv(4, seed=0), trainer, n_episodes=4, seed=0, use_action_masks=True,
                         vec_adverse=lambda venv: venv.last_adverse)
    assert team["n_episodes"] == 4


def test_learns_on_the_feeding_env_id():
    """The continuous path: Box agents, the Gaussian mode in the code loss, the L2 inverse loss, the id as env."""
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import FeedingEnv
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    venv = make_joint_vec_env(FeedingEnv, n_envs=1, seed=0)
    feeding = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=100, seed=0)
    venv.close()
    trainer = CoGAIL("sb3_decairl/Feeding-v0", feeding, n_envs=1, seed=0, n_steps=64, batch_size=32, n_epochs=1,
                     demo_batch_size=32, disc_epochs=1, disc_warmup_epochs=1, bc_epochs=1,
                     policy_kwargs={"net_arch": {"pi": [32], "vf": [32]}}, disc_hid_sizes=(32,))
    before = {k: v.clone() for k, v in trainer.policy.state_dict().items()}
    trainer.learn(128)
    assert trainer.num_timesteps == 128 and trainer.n_rounds == 2
    after = trainer.policy.state_dict()
    assert all(th.isfinite(v).all() for v in after.values())
    assert not th.equal(before["recognition.net.0.weight"], after["recognition.net.0.weight"])
    # the Box code loss reaches the human's actor through its mode
    obs = th.as_tensor(trainer.latent.add_code(feeding.obs[:8], np.zeros((8, 2), dtype=np.float32)))
    trainer.policy.zero_grad(set_to_none=True)
    trainer.gen_algo.code_loss(obs, th.as_tensor(feeding.acts[:8])).backward()
    assert trainer.policy.mlp_extractor.actor_nets[1][0].weight.grad.abs().sum() > 0
    robot = trainer.agent_policy("robot")
    state = robot.observe_human(feeding.obs[:3], feeding.acts[:3, 7:])
    actions, _ = robot.predict(feeding.obs[:3], state, deterministic=True)
    assert actions.shape == (3, 7) and np.abs(actions).max() <= 1.0
    trainer.env.close()


def test_arguments_and_reward_inputs_are_checked_as_decairls(demos):
    env = OnionSortingVecEnv(2, seed=0)
    with pytest.raises(TypeError, match="demo_batch_size must be an integer"):
        CoGAIL(env, demos, demo_batch_size=1.5)
    with pytest.raises(ValueError, match="disc_lr must be > 0"):
        CoGAIL(env, demos, disc_lr=-1.0)
    with pytest.raises(TypeError, match="gen_reward is an argument of the AIRL trainers"):
        CoGAIL(env, demos, gen_reward="airl")
    trainer = CoGAIL(env, demos, bc_epochs=0)
    with pytest.raises(ValueError, match="integer dtype"):
        trainer.reward(demos.obs[:3], demos.acts[:3] + 0.7)
    with pytest.raises(ValueError, match=r"must lie in \[0, 6\)"):
        trainer.reward(demos.obs[:3], demos.acts[:3] * 0 + 99)
    assert not hasattr(CoGAIL, "load_legacy_format")  # DecAIRL's earlier format is DecAIRL's alone
