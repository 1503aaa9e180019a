"""DecAIRL (Algorithm 1): discriminator, generator rewards, raw observations, persistence, demo sources, learning."""

from __future__ import annotations

import io
import gymnasium as gym
import numpy as np
import pytest
import torch as th
import torch.nn.functional as F
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_decairl.dec_airl.airl import reward_net_inputs
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.evaluation.callbacks import LBACallback
from sb3_decairl.demos import JointDemos
from sb3_decairl.evaluation import lba
from sb3_decairl.dec_airl import DecAIRL
from sb3_decairl.dec_ppo import DecPPO
from sb3_decairl.trainers.bc_loss import BCLoss
from sb3_decairl.envs.onion.model import JOINT_OBS, N_ACTIONS
from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv
from sb3_decairl.tasks import onion_action_masks, record_onion_demos

#: DecPPO settings small enough for a 2-core CI machine
SMALL = {"n_steps": 32, "batch_size": 256, "n_epochs": 2}
SMALL_NET = {"reward_hid_sizes": (32, 32), "policy_kwargs": {"net_arch": {"pi": [32], "vf": [32]}}}


@pytest.fixture(scope="module")
def demos(onion_demos) -> JointDemos:
    return onion_demos(2000)


def small_trainer(demos, n_envs=4, seed=0, env=None, **kwargs) -> DecAIRL:
    """A small DecAIRL whose learned reward is its discriminator's (these tests are about the discriminator; the
    separate reward net has its own, tests/dec_airl/test_separate_reward_net.py)."""
    params = {**SMALL, **SMALL_NET, "demo_batch_size": 256, "separate_reward_net": False, **kwargs}
    return DecAIRL(env if env is not None else OnionSortingVecEnv(n_envs, seed=seed), demos, seed=seed, **params)


def collect_batch(trainer: DecAIRL) -> tuple[np.ndarray, ...]:
    """One rollout of the trainer's current policy, as the reward hook receives it (nets untouched)."""
    captured = []
    before = {k: v.clone() for k, v in trainer.reward_net.state_dict().items()}

    def capture(obs, acts, next_obs, dones):
        captured.append(tuple(np.array(x) for x in (obs, acts, next_obs, dones)))
        return np.zeros(len(dones), dtype=np.float32)

    hook, trainer.gen_algo.reward_fn = trainer.gen_algo.reward_fn, capture
    policy_state = {k: v.clone() for k, v in trainer.gen_algo.policy.state_dict().items()}
    try:
        # collect only: DecPPO.train would update the policy; restore it afterwards
        trainer.gen_algo.learn(trainer.gen_algo.n_steps * trainer.gen_algo.n_envs)
    finally:
        trainer.gen_algo.reward_fn = hook
        trainer.gen_algo.policy.load_state_dict(policy_state)
    assert len(captured) == 1
    after = trainer.reward_net.state_dict()
    assert all(th.equal(before[k], after[k]) for k in before)
    return captured[0]


def tensors(trainer, batch):
    return reward_net_inputs(trainer.agent_layout, trainer.device, *batch)


def shaped_by_hand(trainer: DecAIRL, obs, acts, next_obs, dones) -> th.Tensor:
    """f = g(s, a) + gamma (1 - d) h(s') - h(s), built from the nets' layers (eval-mode normalization)."""
    net = trainer.reward_net
    one_hot = th.cat([F.one_hot(acts[:, i], N_ACTIONS).float() for i in range(acts.shape[1])], dim=1)
    g = net.base.mlp(th.cat([net.base.obs_norm(obs), one_hot], dim=1)).squeeze(-1)
    pot = net.potential
    h = pot.mlp(pot.obs_norm(obs)).squeeze(-1)
    h_next = pot.mlp(pot.obs_norm(next_obs)).squeeze(-1)
    return g + net.gamma * (1.0 - dones) * h_next - h


def joint_log_prob_by_hand(trainer: DecAIRL, obs, acts, masks=None) -> th.Tensor:
    with th.no_grad():
        _, per_agent, _ = trainer.gen_algo.policy.evaluate_actions_per_agent(obs, acts, masks)
    assert per_agent.shape == (obs.shape[0], 2)
    return per_agent.sum(dim=1)


# ---------------------------------------------------------------------- 1. discriminator learns
def test_discriminator_accuracy_rises_on_separable_data(demos):
    # at the start logits ~ f + 2 log 6 > 0 for both classes (acc 0.5); a larger lr moves past that quickly
    trainer = small_trainer(demos, n_disc_updates_per_round=1, disc_lr=3e-3)
    batch = collect_batch(trainer)
    accs, losses = [], []
    for _ in range(200):
        trainer.gen_algo.reward_fn(*batch)
        accs.append(trainer._disc_stats["acc"])
        losses.append(trainer._disc_stats["loss"])
    assert set(trainer._disc_stats) == {"loss", "acc", "acc_expert", "acc_gen"}
    # an untrained discriminator cannot tell the two apart (its first logits are measured before the update)
    assert 0.3 <= accs[0] <= 0.7, accs[:5]
    assert np.mean(accs[-10:]) > 0.9, accs[-10:]
    assert trainer._disc_stats["acc_expert"] > 0.8 and trainer._disc_stats["acc_gen"] > 0.8
    assert np.mean(losses[-10:]) < 0.5 * losses[0], (losses[0], losses[-10:])


# ---------------------------------------------------------------------- 2. logits by hand
def test_logits_are_shaped_reward_minus_joint_log_prob(demos):
    trainer = small_trainer(demos, n_disc_updates_per_round=3)
    batch = collect_batch(trainer)
    trainer.gen_algo.reward_fn(*batch)  # non-trivial weights and running statistics
    obs, acts, next_obs, dones = tensors(trainer, batch)
    dones = dones.clone()
    dones[::3] = 1.0  # exercise both branches of (1 - d)
    assert trainer.reward_net.base.obs_norm.count > 0
    trainer.reward_net.eval()
    with th.no_grad():
        logits = trainer.discriminator_logits(obs, acts, next_obs, dones)
        expected = shaped_by_hand(trainer, obs, acts, next_obs, dones) - joint_log_prob_by_hand(trainer, obs, acts)
    assert logits.shape == (obs.shape[0],)
    th.testing.assert_close(logits, expected, rtol=1e-5, atol=1e-5)
    # the log-prob term matters: it is not just f
    assert not th.allclose(logits, shaped_by_hand(trainer, obs, acts, next_obs, dones).detach())


# ---------------------------------------------------------------------- 3. generator rewards
@pytest.mark.parametrize("gen_reward", ["airl", "softplus", "shaped"])
def test_generator_reward_formulas(demos, gen_reward):
    trainer = small_trainer(demos, gen_reward=gen_reward, n_disc_updates_per_round=0)
    f = th.tensor([-2.0, 0.0, 0.5, 3.0])
    log_pi = th.tensor([-1.0, -3.0, -0.1, -5.0])
    logits = f - log_pi
    formula = {
        "airl": logits,
        "softplus": -th.log(1.0 - th.sigmoid(logits)),  # -log(1 - D)
        "shaped": f,
    }[gen_reward]
    th.testing.assert_close(trainer.generator_reward(f, log_pi), formula, rtol=1e-5, atol=1e-5)

    batch = collect_batch(trainer)
    before = {k: v.clone() for k, v in trainer.reward_net.state_dict().items()}
    rewards = trainer.gen_algo.reward_fn(*batch)
    after = trainer.reward_net.state_dict()
    assert all(th.equal(before[k], after[k]) for k in before), "no discriminator update was asked for"
    assert trainer.reward_net.training, "the hook must leave the reward net in training mode"
    assert rewards.shape == (len(batch[3]),) and rewards.dtype == np.float32
    obs, acts, next_obs, dones = tensors(trainer, batch)
    with th.no_grad():
        f_hand = shaped_by_hand(trainer, obs, acts, next_obs, dones)
        # the onion env masks actions: log pi is the masked policy's, found by the env's own rule
        lp = joint_log_prob_by_hand(trainer, obs, acts, onion_action_masks(batch[0]))
        assert not th.allclose(lp, joint_log_prob_by_hand(trainer, obs, acts))
    expected = {"airl": f_hand - lp, "softplus": F.softplus(f_hand - lp), "shaped": f_hand}[gen_reward]
    np.testing.assert_allclose(rewards, expected.numpy(), rtol=1e-4, atol=1e-5)


# ---------------------------------------------------------------------- 4. raw observations under VecNormalize
def _is_onion_state(rows: np.ndarray) -> np.ndarray:
    """Row is exactly one of the 256 joint states or the all-ones sink."""
    return (rows[:, None, :] == JOINT_OBS[None]).all(-1).any(-1)


def _record_reward_net_inputs(trainer, monkeypatch):
    """Record every (obs, next_obs, terminal flags) batch the shaped reward net evaluates (disc steps, relabel)."""
    seen = {"obs": [], "next_obs": [], "dones": []}
    forward_parts = trainer.reward_net.forward_parts

    def recording_forward_parts(obs, acts, next_obs, dones):
        seen["obs"].append(obs.detach().cpu().numpy().copy())
        seen["next_obs"].append(next_obs.detach().cpu().numpy().copy())
        seen["dones"].append(dones.detach().cpu().numpy().copy())
        return forward_parts(obs, acts, next_obs, dones)

    monkeypatch.setattr(trainer.reward_net, "forward_parts", recording_forward_parts)
    return seen


def test_reward_net_sees_raw_observations_under_vec_normalize(demos, monkeypatch):
    env = VecNormalize(OnionSortingVecEnv(4, seed=0), norm_obs=True, norm_reward=False)
    trainer = small_trainer(demos, env=env, n_disc_updates_per_round=2)
    assert trainer.get_vec_normalize_env() is env
    seen = _record_reward_net_inputs(trainer, monkeypatch)
    trainer.learn(3 * 32 * 4)
    assert env.obs_rms.count > 100, "the policy trained on normalized observations"
    assert len(seen["obs"]) == 3 * 3  # (2 disc steps + relabel) x 3 rounds
    obs = np.concatenate(seen["obs"])
    next_obs = np.concatenate(seen["next_obs"])
    dones = np.concatenate(seen["dones"]) > 0.5
    assert np.all((obs == 0.0) | (obs == 1.0)), "reward net received normalized observations"
    assert np.all(_is_onion_state(obs))
    # next states inside episodes are the raw observations too
    assert np.all(_is_onion_state(next_obs[~dones]))

    # and the policy's log-prob term is computed on what the policy sees (normalized)
    obs_t = th.as_tensor(demos.obs[:64])
    acts_t = th.as_tensor(demos.acts[:64])
    normalized = th.as_tensor(env.normalize_obs(demos.obs[:64])).float()
    with th.no_grad():
        _, expected, _ = trainer.gen_algo.policy.evaluate_actions(normalized, acts_t)
    th.testing.assert_close(trainer._log_policy(obs_t, acts_t, None), expected)


def test_terminal_next_observations_are_raw_under_vec_normalize(demos, monkeypatch):
    env = VecNormalize(OnionSortingVecEnv(4, seed=0), norm_obs=True, norm_reward=False)
    trainer = small_trainer(demos, env=env, n_disc_updates_per_round=0)
    seen = _record_reward_net_inputs(trainer, monkeypatch)
    trainer.learn(3 * 32 * 4)
    next_obs = np.concatenate(seen["next_obs"])
    dones = np.concatenate(seen["dones"]) > 0.5
    assert dones.any()
    assert np.all(_is_onion_state(next_obs[dones])), np.abs(next_obs[dones] - np.round(next_obs[dones])).max()


# ---------------------------------------------------------------------- 5. persistence
def test_save_load_round_trip(demos, tmp_path):
    trainer = small_trainer(demos, gen_reward="softplus", demo_batch_size=200)
    trainer.learn(3 * 32 * 4)
    path = tmp_path / "model.zip"
    trainer.save(path)
    assert path.exists()

    loaded = DecAIRL.load(path, env=OnionSortingVecEnv(4, seed=1))
    assert loaded.gen_reward == "softplus" and loaded.demo_batch_size == 200
    assert loaded.gen_algo.reward_fn == loaded._relabel
    obs, acts = demos.obs[:500], demos.acts[:500]
    np.testing.assert_array_equal(
        loaded.predict(obs, deterministic=True)[0], trainer.predict(obs, deterministic=True)[0]
    )
    np.testing.assert_array_equal(loaded.reward(obs, acts), trainer.reward(obs, acts))
    assert loaded.reward(obs[0], acts[0]) == pytest.approx(float(trainer.reward(obs[:1], acts[:1])[0]))
    opt_a, opt_b = trainer.disc_optimizer.state_dict(), loaded.disc_optimizer.state_dict()
    assert opt_a["state"].keys() == opt_b["state"].keys() and len(opt_a["state"]) > 0
    for k in opt_a["state"]:
        th.testing.assert_close(opt_a["state"][k]["exp_avg"], opt_b["state"][k]["exp_avg"])

    with pytest.raises(ValueError, match="demonstrations"):
        loaded.learn(128)
    loaded.demos = demos
    steps_before = {k: float(v["step"]) for k, v in loaded.disc_optimizer.state_dict()["state"].items()}
    loaded.learn(2 * 32 * 4)
    assert loaded.num_timesteps >= 2 * 32 * 4
    # the loaded discriminator went on from the saved optimizer state: exactly 2 rounds x its updates more
    steps_after = {k: float(v["step"]) for k, v in loaded.disc_optimizer.state_dict()["state"].items()}
    expected = 2 * loaded.n_disc_updates_per_round
    assert all(steps_after[k] == steps_before[k] + expected for k in steps_before), (steps_before, steps_after)
    assert not np.array_equal(loaded.reward(obs, acts), trainer.reward(obs, acts))

    with_demos = DecAIRL.load(path, env=OnionSortingVecEnv(4, seed=2), demos=demos)
    with_demos.learn(32 * 4)
    assert with_demos.num_timesteps == 32 * 4


def test_load_refuses_foreign_files(demos, tmp_path):
    text = tmp_path / "not_a_model.zip"
    text.write_text("hello")
    with pytest.raises(ValueError, match="DecAIRL"):
        DecAIRL.load(text)
    ppo = DecPPO("DecMlpPolicy", OnionSortingVecEnv(2, seed=0), n_steps=16, batch_size=32)
    ppo_path = tmp_path / "dec_ppo.zip"
    ppo.save(ppo_path)
    with pytest.raises(ValueError, match="DecAIRL"):
        DecAIRL.load(ppo_path)


# ---------------------------------------------------------------------- 6. demonstration sources
@pytest.fixture(scope="module")
def episode_demos() -> JointDemos:
    return record_onion_demos(n_episodes=4, seed=3)


def test_every_demo_source_gives_the_same_expert_data(episode_demos, tmp_path):
    path = tmp_path / "demos.npz"
    episode_demos.save(path)
    sources = {
        "JointDemos": episode_demos,
        "str path": str(path),
        "Path": path,
        "trajectories": episode_demos.to_trajectories(),
    }
    env = OnionSortingVecEnv(2, seed=0)
    for name, source in sources.items():
        trainer = DecAIRL(env, source, seed=0, **SMALL, **SMALL_NET)
        got = trainer.demos
        assert isinstance(got, JointDemos), name
        assert got.agent_layout == env.agent_layout, name
        for field in ("obs", "acts", "next_obs", "dones", "truncated"):
            np.testing.assert_array_equal(getattr(got, field), getattr(episode_demos, field), err_msg=f"{name}: {field}")
        assert got.n_episodes == episode_demos.n_episodes, name


def test_bad_demo_sources_and_options_are_refused(episode_demos, tmp_path):
    env = OnionSortingVecEnv(2, seed=0)
    with pytest.raises(TypeError, match="demos must be"):
        DecAIRL(env, 42, **SMALL)
    with pytest.raises(TypeError, match="demos must be"):
        DecAIRL(env, [], **SMALL)
    agent_layout = env.agent_layout
    other = AgentLayout(["alice", "bob"], agent_layout.obs_spaces, agent_layout.action_spaces)
    foreign = JointDemos(
        episode_demos.obs, episode_demos.acts, episode_demos.next_obs, episode_demos.dones,
        episode_demos.episode_index, other,
    )
    with pytest.raises(ValueError, match="layout"):
        DecAIRL(env, foreign, **SMALL)
    foreign_path = tmp_path / "foreign.npz"
    foreign.save(foreign_path)
    with pytest.raises(ValueError, match="layout"):
        DecAIRL(env, foreign_path, **SMALL)
    with pytest.raises((FileNotFoundError, ValueError), match="no_such"):
        DecAIRL(env, tmp_path / "no_such.npz", **SMALL)
    with pytest.raises(ValueError, match="gen_reward"):
        DecAIRL(env, episode_demos, gen_reward="gail", **SMALL)
    with pytest.raises(ValueError, match="demo_batch_size"):
        DecAIRL(env, episode_demos, demo_batch_size=0, **SMALL)


# ---------------------------------------------------------------------- 7. it learns
@pytest.mark.slow  # a learning run (about a minute); the benchmarks measure learning at full budgets
def test_small_budget_beats_random_policy_lba():
    demos = record_onion_demos(n_pairs=10_000, seed=0)
    held_out = record_onion_demos(n_pairs=2000, seed=1000)
    masks = onion_action_masks(held_out.obs)
    trainer = DecAIRL(OnionSortingVecEnv(32, seed=0), demos, seed=0)
    before = lba(trainer, held_out.obs, expert_actions=held_out.acts, agent_layout=held_out.agent_layout, action_masks=masks)
    trainer.learn(LEARN_BUDGET)
    after = lba(trainer, held_out.obs, expert_actions=held_out.acts, agent_layout=held_out.agent_layout, action_masks=masks)
    for agent in ("robot", "human"):
        assert after[agent] >= before[agent] + 0.3, (before, after)


LEARN_BUDGET = 130_000


# ---------------------------------------------------------------------- 8. LBACallback
class _Capture(KVWriter):
    def __init__(self) -> None:
        self.dumps: list[dict] = []

    def write(self, key_values, key_excluded, step=0) -> None:
        self.dumps.append(dict(key_values))


def test_lba_callback_logs_and_stops_at_target(demos):
    held_out = record_onion_demos(n_pairs=300, seed=7)
    masks = onion_action_masks(held_out.obs)
    trainer = small_trainer(demos)
    tracker = LBACallback(held_out.obs, held_out.acts, held_out.agent_layout, masks, eval_freq=1, target=0.0)
    rollout = 32 * 4
    trainer.learn(20 * rollout, callback=tracker)
    assert len(tracker.history) == 1, tracker.history
    entry = tracker.history[0]
    assert set(entry) == {"timesteps", "wall_time", "robot", "human"}
    assert entry["timesteps"] == 0, "the first measurement is of the untrained policy, at the first rollout start"
    assert entry["wall_time"] >= 0.0
    assert trainer.num_timesteps < rollout, "training did not stop at the target before the first update"
    # no update ran, so the logged figures are those of the policy as it is now
    now = lba(trainer, held_out.obs, expert_actions=held_out.acts, agent_layout=held_out.agent_layout, action_masks=masks)
    assert {a: entry[a] for a in ("robot", "human")} == pytest.approx(now)
    assert tracker.reached(0.0) is entry and tracker.reached(1.01) is None


def test_lba_callback_without_target_tracks_every_eval_freq_rollouts(demos):
    held_out = record_onion_demos(n_pairs=300, seed=7)
    masks = onion_action_masks(held_out.obs)
    trainer = small_trainer(demos)
    capture = _Capture()
    trainer.set_logger(Logger(None, [capture]))
    tracker = LBACallback(held_out.obs, held_out.acts, held_out.agent_layout, masks, eval_freq=2)
    rollout = 32 * 4
    trainer.learn(4 * rollout, callback=tracker)
    assert trainer.num_timesteps == 4 * rollout
    logged = {k: v for d in capture.dumps for k, v in d.items()}
    assert logged["eval/lba_robot"] == tracker.history[1]["robot"], "the measurement before rollout 3 is logged"
    assert "disc/acc" in logged and "disc/gen_reward_mean" in logged
    # before rollouts 1 and 3 (after 0 and 2 updates), and after the last update when training ends
    assert [h["timesteps"] for h in tracker.history] == [0, 2 * rollout, 4 * rollout]
    # evaluate() measures the current policy, exactly as metrics.lba does, and appends to the history
    now = lba(trainer, held_out.obs, expert_actions=held_out.acts, agent_layout=held_out.agent_layout, action_masks=masks)
    assert tracker.evaluate() == now
    assert tracker.history[-1]["timesteps"] == 4 * rollout and len(tracker.history) == 4
    with pytest.raises(ValueError, match="eval_freq"):
        LBACallback(held_out.obs, held_out.acts, held_out.agent_layout, eval_freq=0)
    with pytest.raises(ValueError, match="differ in length"):
        LBACallback(held_out.obs, held_out.acts[:-1], held_out.agent_layout)


# ---------------------------------------------------------------------- 9. masks on every entry point
def _record_hook_calls(monkeypatch) -> list[dict]:
    """Wrap DecAIRL's reward hook on the class, so trainers built anywhere (CLI, rl-zoo3) are observed."""
    calls: list[dict] = []
    original = DecAIRL._relabel

    def observed(self, obs, acts, next_obs, dones, **extras):
        gen = reward_net_inputs(self.agent_layout, self.device, obs, acts, next_obs, dones)
        # log pi as the discriminator computes it for samples without rollout masks (the expert's path)
        rule_log_pi = self._log_policy(gen[0], gen[1], self._generator_masks(obs, None)).numpy()
        unmasked = self._log_policy(gen[0], gen[1], None).numpy()
        calls.append({"rule": rule_log_pi, "unmasked": unmasked, "expert_masks": self._expert_masks,
                      "demo_obs": self.demos.obs, **extras})
        return original(self, obs, acts, next_obs, dones, **_hook_extras(extras))

    monkeypatch.setattr(DecAIRL, "_relabel", observed)
    return calls


def _hook_extras(extras: dict) -> dict:
    """The rollout arrays DecAIRL's hook takes (a spy taking ``**extras`` receives them all)."""
    return {k: extras[k] for k in ("terminated", "action_masks", "agent_log_probs")}


def _check_masked_log_pi(calls: list[dict]) -> None:
    assert calls, "the reward hook never ran"
    for call in calls:
        rollout = call["agent_log_probs"].sum(axis=1)
        assert call["action_masks"] is not None, "the rollout kept its action masks"
        np.testing.assert_allclose(call["rule"], rollout, rtol=1e-5, atol=1e-5)
        assert not np.allclose(call["unmasked"], rollout, atol=1e-3), "masking must matter here"
        np.testing.assert_array_equal(call["expert_masks"], onion_action_masks(call["demo_obs"]))


@pytest.mark.parametrize("path", ["id", "gym", "vec_env"])
def test_discriminator_log_pi_is_the_rollouts_on_python_paths(demos, path, monkeypatch):
    calls = _record_hook_calls(monkeypatch)
    env = {"id": "sb3_decairl/OnionSorting-v0", "gym": gym.make("sb3_decairl/OnionSorting-v0"),
           "vec_env": OnionSortingVecEnv(4, seed=0)}[path]
    trainer = DecAIRL(env, demos, seed=0, n_envs=4, **SMALL, **SMALL_NET, demo_batch_size=256)
    trainer.learn(2 * trainer.gen_algo.n_steps * trainer.gen_algo.n_envs)
    _check_masked_log_pi(calls)


def test_discriminator_log_pi_is_the_rollouts_on_the_cli_path(demos, tmp_path, monkeypatch):
    from sb3_decairl.cli import main

    calls = _record_hook_calls(monkeypatch)
    demos.save(tmp_path / "d.npz")
    assert main(["train", str(tmp_path / "d.npz"), "--timesteps", "256", "--n-envs", "2", "--no-progress",
                 "--output", str(tmp_path / "m.zip")]) == 0
    _check_masked_log_pi(calls)


def test_discriminator_log_pi_is_the_rollouts_on_the_zoo_path(demos, tmp_path, monkeypatch):
    pytest.importorskip("rl_zoo3")
    import pathlib

    from sb3_decairl.zoo import main

    calls = _record_hook_calls(monkeypatch)
    monkeypatch.chdir(tmp_path)
    demos.save(tmp_path / "onion_demos.npz")
    conf = pathlib.Path(__file__).resolve().parents[2] / "zoo_configs" / "dec_airl.yml"
    main(["train", "--algo", "dec_airl", "--env", "sb3_decairl/OnionSorting-v0", "--conf-file", str(conf),
          "-n", "256", "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--seed", "0",
          "-params", "n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:1", "demo_batch_size:64"])
    _check_masked_log_pi(calls)


def test_demos_without_masks_on_a_masked_env_without_a_rule_are_refused(demos):
    from sb3_decairl.envs.onion.env import make_joint_onion_sorting_env

    plain = JointDemos(demos.obs, demos.acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout,
                       truncated=demos.truncated)
    env = DummyVecEnv([lambda: _MasksWithoutRule(make_joint_onion_sorting_env())])
    with pytest.raises(ValueError, match="no action_masks and the env no action_mask_rule"):
        DecAIRL(env, plain, **SMALL)
    trainer = DecAIRL(env, demos, **SMALL)  # recorded masks: fine
    np.testing.assert_array_equal(trainer._expert_masks, demos.action_masks)
    overridden = DecAIRL(env, plain, action_mask_fn=onion_action_masks, **SMALL)
    np.testing.assert_array_equal(overridden._expert_masks, demos.action_masks)


class _MasksWithoutRule(gym.Wrapper):
    """An env with action masks but no rule from observations to masks."""

    action_mask_rule = None

    def action_masks(self):
        return self.env.unwrapped.action_masks()


def test_demo_rows_with_forbidden_actions_are_left_out_of_expert_batches(demos):
    bad = demos.acts.copy()
    masks = onion_action_masks(demos.obs)
    forbidden = np.flatnonzero(~masks[:, :6].all(axis=1))[:7]
    for row in forbidden:
        bad[row, 0] = int(np.flatnonzero(~masks[row, :6])[0])
    noisy = JointDemos(demos.obs, bad, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout)
    with pytest.warns(UserWarning, match="7 of 2000 demonstration rows"):
        trainer = small_trainer(noisy)
    assert len(trainer._expert_rows) == len(demos) - 7
    assert not np.isin(forbidden, trainer._expert_rows).any()


# ---------------------------------------------------------------------- 10. terminated, not done
def test_time_limit_ends_keep_the_potential_on_both_sides(monkeypatch):
    env = OnionSortingVecEnv(4, seed=0, max_steps=5)
    expert_demos = JointDemos.record(OnionSortingVecEnv(4, seed=1, max_steps=5), OnionSortingExpert(), n_episodes=8, seed=1)
    assert expert_demos.truncated.sum() == 8 and not expert_demos.terminals.any(), "the expert never fails"
    trainer = DecAIRL(env, expert_demos, seed=0, n_steps=20, batch_size=80, n_epochs=1, demo_batch_size=40,
                      n_disc_updates_per_round=1, separate_reward_net=False, **SMALL_NET)
    seen = _record_reward_net_inputs(trainer, monkeypatch)
    hook_args = []
    original = trainer._relabel

    def spy(obs, acts, next_obs, dones, **extras):
        hook_args.append((dones.copy(), extras["terminated"].copy(), extras["truncated"].copy()))
        return original(obs, acts, next_obs, dones, **_hook_extras(extras))

    trainer.gen_algo.reward_fn = spy
    trainer.learn(80)
    dones, terminated, truncated = hook_args[0]
    assert truncated.sum() > 0, "some rollout episodes were cut by the time limit"
    np.testing.assert_array_equal(dones, terminated | truncated)
    # disc step: 40 expert rows (never terminal) then 40 rollout rows; relabel: the rollout's terminated flags
    disc_flags, relabel_flags = seen["dones"]
    assert not disc_flags[:40].any()
    np.testing.assert_array_equal(relabel_flags, terminated.astype(np.float32))
    assert relabel_flags.sum() < dones.sum(), "truncated rows are not passed as terminal"


# ---------------------------------------------------------------------- 11. defaults and entry points
def test_defaults_are_one_set_across_entry_points(demos):
    from sb3_decairl.dec_airl.dec_airl import DEFAULT_ROLLOUT_SIZE

    by_id = DecAIRL("sb3_decairl/OnionSorting-v0", demos, seed=0)
    assert isinstance(by_id.get_env(), OnionSortingVecEnv), "an id with a batched VecEnv gets it"
    assert by_id.get_env().num_envs == 32 and by_id.gen_algo.n_steps * 32 == DEFAULT_ROLLOUT_SIZE
    single = DecAIRL(gym.make("sb3_decairl/OnionSorting-v0"), demos, seed=0)
    assert single.gen_algo.n_steps == DEFAULT_ROLLOUT_SIZE, "one env runs as many rounds per budget as 32 copies"
    snippet = DecAIRL(OnionSortingVecEnv(n_envs=32, seed=0), demos, seed=0, policy_kwargs={"actor_obs": "global"})
    assert snippet.policy.actor_obs == "global"
    for trainer in (by_id, single, snippet):
        assert trainer.policy.net_arch == by_id.policy.net_arch, "user policy_kwargs merge over the defaults"
        assert trainer.reward_net.config() == by_id.reward_net.config()
        assert trainer.gen_algo.learning_rate == by_id.gen_algo.learning_rate


# ---------------------------------------------------------------------- 12. model selection without an oracle
def test_held_out_demo_callback_keeps_and_restores_the_best_policy(demos):
    from sb3_decairl.evaluation.callbacks import HeldOutDemoCallback

    train, held_out = demos.split_episodes(0.25, seed=0)
    assert len(train) + len(held_out) == len(demos)
    assert not np.isin(np.unique(held_out.episode_index), train.episode_index).any()
    trainer = small_trainer(train)
    selector = HeldOutDemoCallback(held_out)
    rollout = 32 * 4
    trainer.learn(6 * rollout, callback=selector)
    scores = [h["score"] for h in selector.history]
    assert len(scores) == 7 and selector.best_score == max(scores)
    best = max(i for i, s in enumerate(scores) if s == max(scores))
    assert selector.best_timesteps == selector.history[best]["timesteps"]
    assert all("disc_acc" in h for h in selector.history[1:]), "discriminator accuracy of the last round"
    now = lba(trainer, held_out.obs, expert_actions=held_out.acts, agent_layout=held_out.agent_layout,
              action_masks=held_out.action_masks)
    assert min(now.values()) == selector.best_score, "training ended with the best held-out policy"


# ---------------------------------------------------------------------- 9. behaviour-cloning warm start
def _actor_and_other_params(trainer: DecAIRL) -> tuple[dict[int, th.Tensor], dict[str, th.Tensor]]:
    actor_ids = {id(p) for p in trainer.actor_parameters()}
    policy = trainer.gen_algo.policy
    actor = {id(p): p.detach().clone() for p in trainer.actor_parameters()}
    other = {n: p.detach().clone() for n, p in policy.named_parameters() if id(p) not in actor_ids}
    other.update({f"reward_net.{n}": p.detach().clone() for n, p in trainer.reward_net.named_parameters()})
    return actor, other


def test_bc_warm_start_raises_lba_and_touches_only_the_actors(demos):
    held_out = record_onion_demos(n_pairs=500, seed=11)
    masks = onion_action_masks(held_out.obs)
    trainer = small_trainer(demos, bc_epochs=5, bc_batch_size=128)
    before = lba(trainer, held_out.obs, expert_actions=held_out.acts, agent_layout=held_out.agent_layout, action_masks=masks)
    actor_before, other_before = _actor_and_other_params(trainer)
    losses = trainer.pretrain_bc()
    after = lba(trainer, held_out.obs, expert_actions=held_out.acts, agent_layout=held_out.agent_layout, action_masks=masks)
    assert len(losses) == 5 and losses[-1] < losses[0]
    for agent in ("robot", "human"):
        assert after[agent] >= before[agent] + 0.3, (before, after)
    actor_after, other_after = _actor_and_other_params(trainer)
    assert any(not th.equal(actor_before[k], actor_after[k]) for k in actor_before)
    assert all(th.equal(other_before[k], other_after[k]) for k in other_before)
    assert trainer.bc_done


def test_bc_warm_start_is_seeded_and_runs_once_in_learn(demos):
    a = small_trainer(demos, bc_epochs=2, bc_batch_size=256)
    a.learn(128)  # the global torch RNG is seeded at construction: build and run one after the other
    b = small_trainer(demos, bc_epochs=2, bc_batch_size=256)
    b.learn(128)
    assert a.bc_losses == b.bc_losses and len(a.bc_losses) == 2
    state_a, state_b = a.gen_algo.policy.state_dict(), b.gen_algo.policy.state_dict()
    assert all(th.equal(state_a[k], state_b[k]) for k in state_a)
    calls = []
    a.pretrain_bc = lambda *args, **kw: calls.append(1)  # type: ignore[method-assign]
    a.learn(128, reset_num_timesteps=False)
    assert not calls  # the warm start ran before the first round only


def test_bc_on_box_agents_fits_the_demonstrated_actions():
    """Gaussian max-likelihood on the feeding domain (Box agents): the mean actions move to the expert's."""
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import FeedingEnv
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=0)
    feeding_demos = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=400, seed=0)
    trainer = DecAIRL(venv, feeding_demos, seed=0, n_steps=16, batch_size=32, n_epochs=1, demo_batch_size=32,
                      reward_hid_sizes=(16,), policy_kwargs={"net_arch": {"pi": [64], "vf": [16]}},
                      bc_epochs=30, bc_batch_size=64, bc_lr=3e-3)

    def mse() -> float:
        actions, _ = trainer.predict(feeding_demos.obs, deterministic=True)
        return float(np.mean((actions - feeding_demos.acts) ** 2))

    std_before = trainer.policy.agent_std("robot").mean().item()
    before = mse()
    losses = trainer.pretrain_bc()
    after = mse()
    venv.close()
    assert losses[-1] < losses[0] - 1.0
    assert after < 0.5 * before, (before, after)
    assert trainer.policy.agent_std("robot").mean().item() < std_before  # the likelihood fits the spread too


def test_bc_options_are_checked(demos):
    with pytest.raises(ValueError, match="bc_epochs"):
        small_trainer(demos, bc_epochs=-1)
    with pytest.raises(ValueError, match="bc_batch_size"):
        small_trainer(demos, bc_batch_size=0)


def test_bc_flag_survives_save_and_load(demos, tmp_path):
    trainer = small_trainer(demos, bc_epochs=1)
    trainer.pretrain_bc()
    trainer.save(tmp_path / "t.zip")
    loaded = DecAIRL.load(tmp_path / "t.zip", env=OnionSortingVecEnv(4, seed=0), demos=demos)
    assert loaded.bc_done and loaded.bc_epochs == 1


def _demo_log_likelihood(trainer, demos) -> float:
    masks = onion_action_masks(demos.obs)
    with th.no_grad():
        _, log_probs, _ = trainer.gen_algo.policy.evaluate_actions_per_agent(
            th.as_tensor(demos.obs, dtype=th.float32), th.as_tensor(demos.acts, dtype=th.long), masks)
    return float(log_probs.sum(dim=1).mean())


def test_bc_term_enters_every_minibatch_loss_and_pulls_the_actors_to_the_demonstrations(demos, monkeypatch):
    """``bc_coef`` adds the BC loss of a demonstration batch to the generator's loss: logged as ``train/aux_loss``,
    and after the same rounds the actors give the demonstrated actions a higher likelihood than without it."""
    from stable_baselines3.common.logger import configure

    with_term = small_trainer(demos, bc_coef=1.0)
    with_term.gen_algo.set_logger(configure(None, []))
    seen = []
    term = with_term.bc_loss()  # the loss-term object learn hands to the generator
    assert isinstance(term, BCLoss) and term.coef == 1.0 and term.generator is with_term.gen_algo
    original = BCLoss.__call__
    monkeypatch.setattr(BCLoss, "__call__", lambda self: seen.append(self.coef) or original(self))
    with_term.learn(512)
    assert isinstance(with_term.gen_algo.aux_loss_fn, BCLoss)
    without = small_trainer(demos, bc_coef=0.0)  # the paper's method
    without.learn(512)
    gen = with_term.gen_algo
    n_minibatches = gen.n_epochs * -(-gen.n_steps * gen.n_envs // gen.batch_size) * (gen.num_timesteps // (gen.n_steps * gen.n_envs))
    assert len(seen) == n_minibatches > 0
    assert _demo_log_likelihood(with_term, demos) > _demo_log_likelihood(without, demos) + 0.05
    assert without.gen_algo.aux_loss_fn is None


def test_bc_term_is_seeded_saved_and_checked(demos, tmp_path):
    assert small_trainer(demos).bc_coef == 1.0  # the package default
    a, b = small_trainer(demos, bc_coef=0.5), small_trainer(demos, bc_coef=0.5)
    assert th.equal(a.bc_term(), b.bc_term())
    assert a.bc_term().item() > 0  # a negative log-likelihood, scaled by bc_coef
    a.save(tmp_path / "t.zip")
    assert DecAIRL.load(tmp_path / "t.zip", env=OnionSortingVecEnv(4, seed=0), demos=demos).bc_coef == 0.5
    with pytest.raises(ValueError, match="bc_coef"):
        small_trainer(demos, bc_coef=-1.0)


def _with_obs(demos: JointDemos, obs: np.ndarray) -> JointDemos:
    return JointDemos(obs, demos.acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout,
                      truncated=demos.truncated)


def test_bc_state_weights_balanced_draws_every_distinct_state_equally(demos):
    assert small_trainer(demos).bc_state_weights == "visited"  # the package default
    trainer = small_trainer(demos, bc_state_weights="balanced")
    probabilities = trainer.bc_row_probabilities()
    states = demos.obs  # the expert's rows are all usable (each action valid under its mask)
    assert len(probabilities) == len(states)
    _, inverse, counts = np.unique(states, axis=0, return_inverse=True, return_counts=True)
    assert counts.max() > 1  # the onion line repeats its states
    per_state = np.bincount(inverse.reshape(-1), weights=probabilities)
    np.testing.assert_allclose(per_state, 1.0 / len(counts))
    assert probabilities.sum() == pytest.approx(1.0)
    # the draws follow the probabilities: a state the expert repeats is drawn less often than its share of the rows
    common = int(np.argmax(counts))
    assert per_state[common] < counts[common] / len(states)
    assert small_trainer(demos, bc_state_weights="uniform").bc_row_probabilities() is None


def test_bc_state_weights_visited_balances_only_the_states_the_learner_reached(demos):
    trainer = small_trainer(demos, bc_state_weights="visited")
    assert trainer.bc_row_probabilities() is None  # nothing reached yet: uniform
    distinct, inverse, counts = np.unique(demos.obs, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    reached = [int(np.argmax(counts)), int(np.argmin(counts))]  # the most and the least repeated state
    outside = np.random.default_rng(0).uniform(size=(5, demos.obs.shape[1])).astype(np.float32)  # not demonstrated
    trainer.note_reached_states(np.concatenate([distinct[reached], distinct[reached[:1]], outside]))
    probabilities = trainer.bc_row_probabilities()
    per_state = np.bincount(inverse, weights=probabilities, minlength=len(counts))
    # each reached state weighs as much as the others in all, whatever its copies
    assert per_state[reached[0]] == pytest.approx(per_state[reached[1]])
    # a row elsewhere weighs as an average row of the reached states
    rows_reached = counts[reached].sum()
    others = ~np.isin(inverse, reached)
    np.testing.assert_allclose(probabilities[others] / per_state[reached[0]], len(reached) / rows_reached)
    assert probabilities.sum() == pytest.approx(1.0)
    np.testing.assert_array_equal(np.sort(trainer.reached_demo_states(), axis=0), np.sort(distinct[reached], axis=0))


def test_bc_state_weights_visited_learns_the_states_its_rollouts_reach(demos):
    trainer = small_trainer(demos, bc_state_weights="visited")
    trainer.learn(256)
    reached = trainer.reached_demo_states()
    assert 0 < len(reached) < len(np.unique(demos.obs, axis=0))  # a short run reaches some demonstrated states
    demo_rows = {row.tobytes() for row in np.asarray(demos.obs, dtype=np.float32)}
    assert all(row.tobytes() in demo_rows for row in reached)
    assert trainer.bc_row_probabilities() is not None


@pytest.mark.parametrize("mode", ["balanced", "visited"])
def test_bc_state_weights_change_nothing_where_no_state_repeats(demos, mode):
    rng = np.random.default_rng(0)
    jitter = rng.uniform(0.0, 1e-3, size=demos.obs.shape)
    unique = _with_obs(demos, (demos.obs * (1 - 1e-3) + jitter).astype(np.float32))  # within [0, 1], no repeats
    weighted, uniform = small_trainer(unique, bc_state_weights=mode), small_trainer(unique, bc_state_weights="uniform")
    weighted.note_reached_states(unique.obs[:10])
    assert weighted.bc_row_probabilities() is None
    assert weighted.reached_demo_states() is None  # nothing to track, nothing in the file
    assert th.equal(weighted.bc_term(), uniform.bc_term())  # the same draws as the uniform ones
    repeated = small_trainer(demos, bc_state_weights=mode)
    repeated.note_reached_states(demos.obs[:10])
    assert not th.equal(repeated.bc_term(), small_trainer(demos, bc_state_weights="uniform").bc_term())


def _rewrite_config(src_path, dst_path, edit) -> None:
    import json
    import zipfile

    with zipfile.ZipFile(src_path) as src, zipfile.ZipFile(dst_path, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "dec_airl.json":
                config = json.loads(data)
                edit(config)
                data = json.dumps(config).encode()
            dst.writestr(item, data)


def test_bc_state_weights_are_saved_checked_and_read_from_earlier_files(demos, tmp_path):
    env = OnionSortingVecEnv(4, seed=0)
    small_trainer(demos).save(tmp_path / "t.zip")
    assert DecAIRL.load(tmp_path / "t.zip", env=env, demos=demos).bc_state_weights == "visited"
    small_trainer(demos, bc_state_weights="balanced").save(tmp_path / "u.zip")
    assert DecAIRL.load(tmp_path / "u.zip", env=env, demos=demos).bc_state_weights == "balanced"
    # files of the option's earlier form (bc_balance_states) and from before it load as they drew
    for old_value, expected in ((True, "balanced"), (False, "uniform"), (None, "uniform")):
        def edit(config, old_value=old_value):
            del config["bc_state_weights"]
            if old_value is not None:
                config["bc_balance_states"] = old_value
        _rewrite_config(tmp_path / "u.zip", tmp_path / "old.zip", edit)
        assert DecAIRL.load(tmp_path / "old.zip", env=env, demos=demos).bc_state_weights == expected
    _rewrite_config(tmp_path / "u.zip", tmp_path / "bad.zip", lambda config: config.update(bc_state_weights="rare"))
    with pytest.raises(ValueError, match="bc_state_weights"):
        DecAIRL.load(tmp_path / "bad.zip", env=env, demos=demos)
    with pytest.raises(ValueError, match="bc_state_weights must be one of"):
        small_trainer(demos, bc_state_weights="yes")
    # the earlier argument still works, with a warning, and not together with the new one
    with pytest.warns(DeprecationWarning, match="bc_balance_states"):
        assert small_trainer(demos, bc_balance_states=True).bc_state_weights == "balanced"
    for given in ("uniform", "visited"):  # the default named explicitly conflicts too
        with pytest.warns(DeprecationWarning), pytest.raises(TypeError, match="bc_state_weights only"):
            small_trainer(demos, bc_balance_states=False, bc_state_weights=given)
    with pytest.warns(DeprecationWarning):
        assert small_trainer(demos, bc_balance_states=False).bc_state_weights == "uniform"  # what False drew
    with pytest.warns(DeprecationWarning), pytest.raises(TypeError, match="bc_balance_states must be a bool"):
        small_trainer(demos, bc_balance_states="yes")


def test_bc_state_weights_visited_resumes_with_the_states_it_reached(demos, tmp_path):
    trainer = small_trainer(demos, bc_state_weights="visited")
    trainer.learn(256)
    trainer.save(tmp_path / "t.zip")
    loaded = DecAIRL.load(tmp_path / "t.zip", env=OnionSortingVecEnv(4, seed=0), demos=demos)
    np.testing.assert_array_equal(np.sort(loaded.reached_demo_states(), axis=0),
                                  np.sort(trainer.reached_demo_states(), axis=0))
    np.testing.assert_allclose(loaded.bc_row_probabilities(), trainer.bc_row_probabilities())
    # a file loaded without demonstrations keeps them until some are given
    bare = DecAIRL.load(tmp_path / "t.zip")
    bare.demos = demos
    np.testing.assert_allclose(bare.bc_row_probabilities(), trainer.bc_row_probabilities())


def test_bc_state_weights_visited_refuses_a_malformed_reached_states_tensor(demos, tmp_path):
    import zipfile

    trainer = small_trainer(demos, bc_state_weights="visited")
    trainer.note_reached_states(demos.obs[:50])
    trainer.save(tmp_path / "t.zip")
    width = demos.obs.shape[1]
    for bad in (th.zeros(3, width + 1), th.zeros(3, width, dtype=th.bfloat16), th.zeros(3, width, dtype=th.int64),
                th.zeros(width), th.zeros(3, width, requires_grad=True)):
        with zipfile.ZipFile(tmp_path / "t.zip") as src, zipfile.ZipFile(tmp_path / "bad.zip", "w") as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "reward_net.pth":
                    nets = th.load(io.BytesIO(data), weights_only=True)
                    nets["bc_reached_states"] = bad
                    buffer = io.BytesIO()
                    th.save(nets, buffer)
                    data = buffer.getvalue()
                dst.writestr(item, data)
        with pytest.raises(ValueError, match=rf"bc_reached_states.*(shape \[n, {width}\]|has dtype (bfloat16|int64))"):
            DecAIRL.load(tmp_path / "bad.zip", env=OnionSortingVecEnv(4, seed=0), demos=demos)


def test_bc_row_weights_match_negative_and_positive_zero():
    from sb3_decairl.common.bc_row_weights import BCRowWeights

    states = np.array([[0.0, 1.0], [0.0, 1.0], [0.5, 1.0]], dtype=np.float32)
    weights = BCRowWeights("visited", states)
    weights.note_visited(np.array([[-0.0, 1.0]], dtype=np.float32))  # the same state as np.unique sees it
    np.testing.assert_allclose(weights.visited_states(), [[0.0, 1.0]])
    with pytest.raises(ValueError, match="bc_state_weights must be one of"):
        BCRowWeights("rare", states)


@pytest.mark.parametrize("mode", ["uniform", "balanced", "visited"])
def test_bc_row_weights_draw_the_numbers_numpy_would(demos, mode):
    from sb3_decairl.common.bc_row_weights import BCRowWeights

    weights = BCRowWeights(mode, demos.obs)
    weights.note_visited(demos.obs[:300])
    probabilities = weights.probabilities()
    a, b = np.random.default_rng(7), np.random.default_rng(7)
    for _ in range(3):  # the kept cumulative sum gives choice's draws call after call
        drawn = weights.draw(a, 256)
        expected = b.integers(len(demos.obs), size=256) if probabilities is None else b.choice(len(demos.obs), 256, p=probabilities)
        np.testing.assert_array_equal(drawn, expected)
    assert (probabilities is None) == (mode == "uniform")
    weights.note_visited(demos.obs[300:2000])  # newly reached states: new probabilities, a new cumulative sum
    if mode == "visited":
        assert not np.allclose(weights.probabilities(), probabilities)
    probabilities = weights.probabilities()
    drawn = weights.draw(a, 256)
    expected = b.integers(len(demos.obs), size=256) if probabilities is None else b.choice(len(demos.obs), 256, p=probabilities)
    np.testing.assert_array_equal(drawn, expected)


def test_bc_row_weights_stay_uniform_where_the_reweighting_is_negligible():
    from sb3_decairl.common.bc_row_weights import NEGLIGIBLE_REWEIGHTING, BCRowWeights

    distinct = np.arange(1000, dtype=np.float32)[:, None]
    assert NEGLIGIBLE_REWEIGHTING == 0.01

    def reached(copies: int) -> BCRowWeights:
        """1,000 rows: state 0 held ``copies`` times, every other state once; the learner reaches states 0 and 1."""
        weights = BCRowWeights("visited", np.concatenate([np.repeat(distinct[:1], copies, axis=0), distinct[1:1001 - copies]]))
        weights.note_visited(distinct[:2])
        assert len(weights.visited_states()) == 2
        return weights

    # 10 copies: the weights move 0.45% of the draw mass (a continuous task's few exact repeats): uniform draws
    few = reached(10)
    assert few.probabilities() is None
    np.testing.assert_array_equal(few.draw(np.random.default_rng(3), 64), np.random.default_rng(3).integers(1000, size=64))
    # 30 copies: 1.45%, drawn by the weights; 500 copies: far more
    for copies in (30, 500):
        probabilities = reached(copies).probabilities()
        assert probabilities is not None
        assert 0.5 * np.abs(probabilities - 1 / 1000).sum() > NEGLIGIBLE_REWEIGHTING


def test_bc_state_weights_track_nothing_without_the_term(demos):
    trainer = small_trainer(demos, bc_coef=0.0)
    assert trainer.bc_state_weights == "visited"
    trainer.learn(256)
    assert trainer.reached_demo_states() is None and trainer.bc_row_probabilities() is None
    with_term = small_trainer(demos)
    with_term.learn(256)
    assert len(with_term.reached_demo_states()) > 0
