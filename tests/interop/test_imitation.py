"""imitation's types in and out, imitation's rollout on the package's envs, the learned reward as a RewardNet.

The duck-typed conversions run in both lanes; the tests that build real imitation objects skip where imitation is
not installed (the current-stack lane) and run in the imitation lane (``pip install -e ".[test,imitation]"``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import torch as th

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.dec_airl.airl import reward_net_inputs
from sb3_decairl.common import compat
from sb3_decairl.demos import JointDemos
from sb3_decairl.interop.imitation import (
    RolloutInfoVecWrapper,
    as_imitation_policy,
    joint_demos_from_imitation,
    joint_demos_from_transitions,
    reward_fn_of,
)
from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv

SMALL = {"n_steps": 32, "batch_size": 64, "n_epochs": 1, "demo_batch_size": 64}


@dataclass
class DuckTransitions:
    obs: np.ndarray
    acts: np.ndarray
    next_obs: np.ndarray
    dones: np.ndarray
    infos: np.ndarray | None = None


@dataclass
class DuckTrajectory:
    obs: np.ndarray
    acts: np.ndarray
    infos: object
    terminal: bool


@pytest.fixture(scope="module")
def demos() -> JointDemos:
    """3 complete expert episodes (100-step time limits: truncated) and one cut short by n_pairs."""
    return JointDemos.record(OnionSortingVecEnv(2, seed=4), OnionSortingExpert(), n_pairs=330, seed=4)


def _objects(values: list) -> np.ndarray:
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


# ---------------------------------------------------------------------- both lanes (duck typed)
def test_transitions_rules_episode_ends_and_truncation(demos):
    assert demos.truncated[demos.dones].all() and demos.n_episodes == 4
    infos = [{"TimeLimit.truncated": True} if t else {} for t in demos.truncated]
    # dones at every episode end, the time limit in the infos: the round trip is exact (masks aside)
    got = joint_demos_from_transitions(DuckTransitions(demos.obs, demos.acts, demos.next_obs, demos.dones, _objects(infos)), demos.agent_layout)
    for field in ("obs", "acts", "next_obs", "dones", "truncated", "episode_index"):
        np.testing.assert_array_equal(getattr(got, field), getattr(demos, field), err_msg=field)
    # without the flag a done is terminal
    got = joint_demos_from_transitions(DuckTransitions(demos.obs, demos.acts, demos.next_obs, demos.dones), demos.agent_layout)
    np.testing.assert_array_equal(got.dones, demos.dones)
    assert not got.truncated.any() and got.terminals.sum() == 4
    # imitation's flatten_trajectories of non-terminal trajectories: no done at all; the ends come from the
    # break between next_obs and the following obs, and they are truncated
    got = joint_demos_from_transitions(
        DuckTransitions(demos.obs, demos.acts, demos.next_obs, np.zeros(len(demos), dtype=bool)), demos.agent_layout
    )
    np.testing.assert_array_equal(got.dones, demos.dones)
    np.testing.assert_array_equal(got.truncated, demos.dones)
    with pytest.raises(ValueError, match="transitions.obs must have shape"):
        joint_demos_from_transitions(DuckTransitions(demos.obs[:, :5], demos.acts, demos.next_obs[:, :5], demos.dones), demos.agent_layout)
    with pytest.raises(ValueError, match="transitions.dones"):
        joint_demos_from_transitions(DuckTransitions(demos.obs, demos.acts, demos.next_obs, demos.dones[:-1]), demos.agent_layout)


def test_trajectories_time_limit_from_the_last_info(demos):
    episode = np.flatnonzero(demos.episode_index == 0)
    obs = np.concatenate([demos.obs[episode], demos.next_obs[episode[-1:]]])
    infos = [{} for _ in episode]
    flagged = DuckTrajectory(obs, demos.acts[episode], infos[:-1] + [{"TimeLimit.truncated": True}], terminal=True)
    terminal = DuckTrajectory(obs, demos.acts[episode], infos, terminal=True)
    got = joint_demos_from_imitation([flagged, terminal], demos.agent_layout)
    assert got.truncated.tolist().count(True) == 1 and got.truncated[len(episode) - 1]
    assert got.terminals[-1]


def test_dec_airl_takes_a_generator_of_trajectories(demos):
    trajs = demos.to_trajectories()
    trainer = DecAIRL(OnionSortingVecEnv(2, seed=0), (t for t in trajs), seed=0, **SMALL)
    assert trainer.demos == demos  # masks travel in the step infos
    with pytest.raises(TypeError, match="trajectories\\[1\\]"):
        DecAIRL(OnionSortingVecEnv(2, seed=0), iter([trajs[0], 3]), seed=0, **SMALL)
    with pytest.raises(TypeError, match="demos must be"):
        DecAIRL(OnionSortingVecEnv(2, seed=0), {"obs": demos.obs}, seed=0, **SMALL)


def test_reward_fn_of_is_the_learned_reward_and_trains_a_fresh_learner(demos):
    trainer = DecAIRL(OnionSortingVecEnv(2, seed=0), demos, seed=0, **SMALL).learn(128)
    g = reward_fn_of(trainer)
    np.testing.assert_allclose(g(demos.obs, demos.acts, demos.next_obs, demos.dones), trainer.reward(demos.obs, demos.acts), rtol=1e-6)
    f = reward_fn_of(trainer, shaped=True)(demos.obs, demos.acts, demos.next_obs, demos.dones, terminated=demos.terminals)
    trainer.reward_net.eval()  # in training mode a forward pass updates the input normalization
    with th.no_grad():
        expected = trainer.reward_net(*reward_net_inputs(trainer.agent_layout, trainer.device, demos.obs, demos.acts, demos.next_obs, demos.terminals)).numpy()
    trainer.reward_net.train()
    np.testing.assert_allclose(f, expected, rtol=1e-5, atol=1e-6)
    assert not np.allclose(f, g(demos.obs, demos.acts, demos.next_obs, demos.dones))
    calls = []

    def recording(obs, acts, next_obs, dones, terminated=None):
        out = g(obs, acts, next_obs, dones, terminated=terminated)
        calls.append((obs.copy(), acts.copy(), out))
        return out

    learner = DecPPO("DecMlpPolicy", OnionSortingVecEnv(2, seed=1), n_steps=32, batch_size=64, n_epochs=1, reward_fn=recording, seed=1)
    learner.learn(128)
    assert len(calls) == 2 and calls[-1][0].shape == (64, demos.agent_layout.global_obs_dim)
    obs, acts, out = calls[-1]
    np.testing.assert_allclose(out, trainer.reward(obs, acts), rtol=1e-6)
    assert not np.allclose(learner.last_rollout_true_rewards, out)  # the env's reward is kept apart, for logging


def test_rollout_info_vec_wrapper_records_each_episode():
    venv = RolloutInfoVecWrapper(OnionSortingVecEnv(2, seed=0, max_steps=5))
    policy = as_imitation_policy(OnionSortingExpert(), venv)
    obs = venv.reset()
    seen, rews, ended = [obs[0]], [], None
    for _ in range(5):
        acts, _ = policy(obs, None, None)
        obs, rew, dones, infos = venv.step(acts)
        rews.append(rew[0])
        if dones[0]:
            ended = infos[0]
            seen.append(infos[0]["terminal_observation"])
            break
        seen.append(obs[0])
    assert ended is not None
    np.testing.assert_array_equal(ended["rollout"]["obs"], np.stack(seen))
    np.testing.assert_allclose(ended["rollout"]["rews"], rews)


def test_compat_reports_the_stack():
    assert compat.OLD_STACK == (compat.SB3_VERSION < (2, 4))
    assert "stable-baselines3" in compat.stack_description()
    env = OnionSortingVecEnv(2, seed=0)
    assert compat.vec_env_has_attr(env, "agent_layout") and not compat.vec_env_has_attr(env, "no_such_attribute")


# ---------------------------------------------------------------------- imitation lane
def test_to_trajectories_are_imitation_types_that_imitation_takes(demos):
    pytest.importorskip("imitation")
    from imitation.algorithms.adversarial.airl import AIRL
    from imitation.data import rollout, types
    from imitation.rewards.reward_nets import BasicShapedRewardNet

    trajs = demos.to_trajectories()
    assert all(isinstance(t, types.TrajectoryWithRew) for t in trajs)
    assert [t.terminal for t in trajs] == [False] * 4
    flat = rollout.flatten_trajectories_with_rew(trajs)
    assert isinstance(flat, types.TransitionsWithRew) and len(flat) == len(demos)
    env = OnionSortingVecEnv(2, seed=0)
    # imitation's AIRL refused the package's own Trajectory ("'Trajectory' object is not subscriptable")
    trainer = AIRL(demonstrations=trajs, demo_batch_size=64, venv=env,
                   gen_algo=DecPPO("DecMlpPolicy", env, n_steps=32, batch_size=64, seed=0),
                   reward_net=BasicShapedRewardNet(env.observation_space, env.action_space), allow_variable_horizon=True)
    batch = next(iter(trainer._demo_data_loader))
    assert batch["obs"].shape == (64, demos.agent_layout.global_obs_dim)


def test_dec_airl_takes_every_imitation_demo_type(demos):
    pytest.importorskip("imitation")
    from imitation.data import rollout, types

    from sb3_decairl.interop.imitation import to_imitation_transitions

    trajs = demos.to_trajectories()
    without_rews = [types.Trajectory(obs=t.obs, acts=t.acts, infos=t.infos, terminal=t.terminal) for t in trajs]
    sources = {
        "TrajectoryWithRew": trajs,
        "Trajectory": without_rews,
        "generator": (t for t in trajs),
        "TransitionsWithRew": to_imitation_transitions(demos),
        "Transitions": rollout.flatten_trajectories(without_rews),
    }
    for name, source in sources.items():
        got = DecAIRL(OnionSortingVecEnv(2, seed=0), source, seed=0, **SMALL).demos
        for field in ("obs", "acts", "next_obs", "dones", "truncated", "episode_index", "action_masks"):
            np.testing.assert_array_equal(getattr(got, field), getattr(demos, field), err_msg=f"{name}: {field}")
        assert (got.rewards is None) == (name in ("Trajectory", "Transitions")), name
    assert isinstance(sources["TransitionsWithRew"], types.TransitionsWithRew)
    assert JointDemos.from_trajectories(trajs, demos.agent_layout) == demos


def test_imitation_rollout_on_the_onion_vec_env():
    pytest.importorskip("imitation")
    from imitation.data import rollout

    from sb3_decairl.interop.imitation import rollout_joint_demos

    venv = OnionSortingVecEnv(3, seed=2)
    expert = OnionSortingExpert()
    with pytest.raises(TypeError, match="Policy must be"):  # the expert is neither an SB3 object nor a callable
        rollout.rollout(expert, venv, rollout.make_sample_until(min_episodes=1), rng=np.random.default_rng(0))
    sample_until = rollout.make_sample_until(min_episodes=3)
    wrapped = RolloutInfoVecWrapper(venv)
    trajs = rollout.rollout(as_imitation_policy(expert, wrapped), wrapped, sample_until, rng=np.random.default_rng(0))  # unwrap=True
    assert len(trajs) >= 3 and all(len(t) == 100 for t in trajs)
    venv.seed(2)
    plain = rollout.rollout(as_imitation_policy(expert, venv), venv, sample_until, rng=np.random.default_rng(0), unwrap=False)
    for a, b in zip(trajs, plain):
        np.testing.assert_array_equal(a.obs, b.obs)
        np.testing.assert_array_equal(a.rews, b.rews)
    recorded = rollout_joint_demos(expert, OnionSortingVecEnv(3, seed=2), venv.agent_layout, min_episodes=3, seed=0)
    assert recorded.truncated[recorded.dones].all()  # the 100-step time limit, read from the kept infos
    np.testing.assert_array_equal(expert.predict(recorded.obs, deterministic=True)[0], recorded.acts)
    # DecAIRL on them: no masks in the infos, so the expert's log pi uses the env's action_mask_rule
    trainer = DecAIRL(OnionSortingVecEnv(2, seed=0), plain, seed=0, **SMALL)
    assert trainer.demos.action_masks is None and trainer._expert_masks is not None


def test_imitation_reward_net_adapter(demos):
    pytest.importorskip("imitation")
    from imitation.rewards.reward_nets import RewardNet
    from imitation.rewards.reward_wrapper import RewardVecEnvWrapper
    from imitation.util import networks

    trainer = DecAIRL(OnionSortingVecEnv(2, seed=0), demos, seed=0, **SMALL).learn(128)
    net = trainer.imitation_reward_net()
    assert isinstance(net, RewardNet) and net.observation_space == trainer.agent_layout.observation_space
    r = net.predict_processed(demos.obs, demos.acts, demos.next_obs, demos.dones)
    assert r.shape == (len(demos),)
    np.testing.assert_allclose(r, trainer.reward(demos.obs, demos.acts), rtol=1e-6)
    # imitation's own preprocessing (one-hot MultiDiscrete actions) gives the same values
    one_hot = th.cat([th.nn.functional.one_hot(th.as_tensor(demos.acts[:, i]), 6) for i in range(2)], dim=1).float()
    with th.no_grad(), networks.evaluating(net):  # in training mode a forward pass updates the input normalization
        via_one_hot = net(th.as_tensor(demos.obs), one_hot, th.as_tensor(demos.next_obs), th.zeros(len(demos)))
    np.testing.assert_allclose(via_one_hot.numpy(), r, rtol=1e-6)
    shaped = trainer.imitation_reward_net(shaped=True).predict_processed(demos.obs, demos.acts, demos.next_obs, demos.terminals)
    np.testing.assert_allclose(shaped, reward_fn_of(trainer, shaped=True)(demos.obs, demos.acts, demos.next_obs, demos.terminals), rtol=1e-5, atol=1e-6)
    # shares the trainer's parameters: a discriminator step changes both
    assert next(net.parameters()) is next(trainer.reward_net.parameters())
    # RewardVecEnvWrapper: each step's reward is g of that step's state and joint action
    venv = RewardVecEnvWrapper(OnionSortingVecEnv(2, seed=5), net.predict_processed)
    obs = venv.reset()
    acts = OnionSortingExpert().predict(obs, deterministic=True)[0]
    _, rew, _, infos = venv.step(acts)
    np.testing.assert_allclose(rew, trainer.reward(obs, acts), rtol=1e-6)
    assert "original_env_rew" in infos[0]
    learner = DecPPO("DecMlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=1).learn(64)
    assert learner.num_timesteps >= 64


def test_imitation_make_vec_env_of_the_registered_id():
    pytest.importorskip("imitation")
    from imitation.data import rollout
    from imitation.data.wrappers import RolloutInfoWrapper
    from imitation.util.util import make_vec_env

    import sb3_decairl  # noqa: F401  (registers the ids)

    venv = make_vec_env("sb3_decairl/OnionSorting-v0", rng=np.random.default_rng(0), n_envs=2,
                        post_wrappers=[lambda env, _: RolloutInfoWrapper(env)])
    trajs = rollout.rollout(as_imitation_policy(OnionSortingExpert(), venv), venv, rollout.make_sample_until(min_episodes=2),
                            rng=np.random.default_rng(0), exclude_infos=False)
    got = joint_demos_from_imitation(trajs, venv.get_attr("agent_layout")[0])
    assert got.n_episodes == len(trajs) and got.truncated[got.dones].all()
    np.testing.assert_array_equal(got.rewards, np.concatenate([t.rews for t in trajs]))


def test_as_imitation_policy_passes_the_env_masks_where_predict_takes_them():
    venv = OnionSortingVecEnv(2, seed=0)
    venv.reset()
    seen = {}

    class Masked:
        def predict(self, obs, state=None, episode_start=None, deterministic=False, **kwargs):
            seen.update(kwargs, deterministic=deterministic)
            return np.zeros((len(obs), 2), dtype=np.int64), None

    acts, _ = as_imitation_policy(Masked(), venv)(venv.reset(), None, None)
    assert acts.shape == (2, 2) and seen["deterministic"] is True
    np.testing.assert_array_equal(seen["action_masks"], venv.action_masks())
    trainer = DecAIRL(venv, JointDemos.record(OnionSortingVecEnv(2, seed=1), OnionSortingExpert(), n_pairs=64, seed=1), seed=0, **SMALL)
    acts, _ = as_imitation_policy(trainer, venv)(venv.reset(), None, None)
    assert np.take_along_axis(venv.action_masks(), acts + np.array([0, 6]), axis=1).all()  # masked: valid actions only
    with pytest.raises(TypeError, match="predict"):
        as_imitation_policy(object())
