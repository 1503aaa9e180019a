"""Tests of the pybullet feeding domain: API conformance, contacts, food, seeding, rendering, expert."""

import copy

import gymnasium
import numpy as np
import pybullet as p
import pytest
from pettingzoo.test import parallel_api_test
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_decairl  # noqa: F401  (registers the gymnasium ids)
from sb3_decairl.common.compat import gymnasium_check_env_kwargs
from sb3_decairl.common.joint_env import JointEnv
from sb3_decairl.envs.feeding import scene as fs
from sb3_decairl.envs.feeding import ROBOT_PERCEIVED_HUMAN, FeedingEnv, make_joint_feeding_env
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

ZERO = {"robot": np.zeros(7, dtype=np.float32), "human": np.zeros(4, dtype=np.float32)}


@pytest.fixture
def env():
    feeding = FeedingEnv()
    yield feeding
    feeding.close()


def _approach_yaw(env: FeedingEnv) -> float:
    d = env.mouth_position()[:2] - np.array(fs.ROBOT_BASE_POS[:2])
    return float(np.arctan2(d[1], d[0]))


def _stage(env: FeedingEnv, pos: np.ndarray, yaw: float, steps: int = 3) -> list[dict]:
    """Reset, put the head upright, teleport the spoon to ``pos`` and hold still for ``steps`` steps."""
    env.reset(seed=0)
    env.set_human_joint_angles(np.zeros(4))
    env.place_spoon(pos, np.array(p.getQuaternionFromEuler((0.0, 0.0, yaw))))
    return [env.step(ZERO)[4]["robot"] for _ in range(steps)]


def _random_run(env: FeedingEnv, seed: int, n_steps: int = 40) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(7)
    all_obs, rewards = [np.concatenate([obs["robot"], obs["human"]])], []
    for _ in range(n_steps):
        actions = {"robot": rng.uniform(-1, 1, 7).astype(np.float32), "human": rng.uniform(-1, 1, 4).astype(np.float32)}
        obs, rew, _, _, _ = env.step(actions)
        all_obs.append(np.concatenate([obs["robot"], obs["human"]]))
        rewards.append(rew["robot"])
    return np.array(all_obs), np.array(rewards)


def test_parallel_api():
    env = FeedingEnv(max_steps=25)
    parallel_api_test(env, num_cycles=30)
    env.close()


class _FreshInfoJointEnv(JointEnv):
    """``JointEnv`` hands out the same ``info["agents"]`` dict on every call, which gymnasium's checker
    rejects; this copy isolates the check of the feeding env itself."""

    def reset(self, **kwargs):
        obs, info = super().reset(**kwargs)
        return obs, copy.deepcopy(info)

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated, truncated, copy.deepcopy(info)


def test_gymnasium_and_sb3_check_env():
    env = gymnasium.make("sb3_decairl/Feeding-v0")
    joint = env.unwrapped
    assert isinstance(joint, JointEnv) and isinstance(joint.parallel_env, FeedingEnv)
    assert joint.observation_space.shape == (48,) and joint.action_space.shape == (11,)
    sb3_check_env(joint, warn=True)
    env.close()
    checked = _FreshInfoJointEnv(FeedingEnv())
    gymnasium.utils.env_checker.check_env(checked, **gymnasium_check_env_kwargs(skip_close_check=True))
    checked.close()


def test_spaces_and_observation_sizes(env):
    obs, infos = env.reset(seed=1)
    assert env.observation_space("robot").shape == (25,)
    assert env.observation_space("human").shape == (23,)
    assert env.action_space("robot").shape == (7,) and env.action_space("human").shape == (4,)
    for agent in env.possible_agents:
        assert obs[agent].dtype == np.float32
        assert env.observation_space(agent).contains(obs[agent])
        assert np.all(np.isfinite(env.observation_space(agent).low))
    assert set(infos["robot"]) >= {"mouth_contact", "adverse_contact", "adverse", "mouth_force", "adverse_force",
                                   "food_eaten", "food_spilled", "food_hit_body", "reward_terms"}
    with pytest.raises(ValueError, match="robot"):
        env.step({"robot": np.zeros(6), "human": np.zeros(4)})


def test_head_start_within_limits(env):
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        head = obs["human"][10:14]
        assert np.all(head >= env.scene.human_low - 1e-3) and np.all(head <= env.scene.human_high + 1e-3)
        assert np.all(np.abs(head[1:]) <= np.deg2rad(30) + 1e-3)


def test_spoon_at_mouth_is_mouth_contact(env):
    yaw = _approach_yaw(env)
    inward = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    infos = _stage(env, env.mouth_position() + 0.01 * inward, yaw)
    assert all(i["mouth_contact"] and i["mouth_force"] > 0 for i in infos)
    assert not any(i["adverse"] or i["adverse_contact"] for i in infos)
    assert infos[-1]["food_eaten"] >= 6


def test_spoon_at_cheek_is_adverse(env):
    infos = _stage(env, np.array([0.03, 0.105, 1.15]), _approach_yaw(env))
    assert all(i["adverse"] and i["adverse_contact"] and i["adverse_force"] > 0 for i in infos)
    assert not any(i["mouth_contact"] for i in infos)


def test_spoon_at_chest_is_adverse(env):
    infos = _stage(env, np.array([0.12, 0.0, 0.85]), np.pi)
    assert all(i["adverse"] and i["adverse_force"] > 0 for i in infos)
    assert not any(i["mouth_contact"] for i in infos)
    assert infos[-1]["reward_terms"]["force"] < 0


def test_food_stays_in_still_spoon(env):
    env.reset(seed=2)
    for _ in range(50):
        _, _, _, _, infos = env.step(ZERO)
    info = infos["robot"]
    assert info["food_spilled"] == 0 and info["food_hit_body"] == 0 and info["food_eaten"] == 0
    assert np.all(env.food_status == 0)
    assert not info["adverse"] and not info["mouth_contact"]


def test_seeded_runs_repeat_exactly(env):
    first = _random_run(env, seed=3)
    _random_run(env, seed=4)
    again = _random_run(env, seed=3)
    other = FeedingEnv()
    fresh = _random_run(other, seed=3)
    other.close()
    for run in (again, fresh):
        np.testing.assert_array_equal(first[0], run[0])
        np.testing.assert_array_equal(first[1], run[1])
    assert not np.array_equal(first[0][0], _random_run(env, seed=5, n_steps=0)[0][0])


def test_render_rgb_array():
    env = FeedingEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    assert frame.std() > 0
    env.close()


@pytest.mark.parametrize("unwrapped", [True, False])
def test_gymnasium_check_env_passes_without_a_display(monkeypatch, unwrapped):
    """check_env tries every declared render mode: a headless machine must not declare "human"."""
    import gymnasium.utils.env_checker

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr("sb3_decairl.envs.feeding.env.os.name", "posix")
    monkeypatch.setattr("sb3_decairl.envs.feeding.env.sys.platform", "linux")
    env = gymnasium.make("sb3_decairl/Feeding-v0")
    assert env.metadata["render_modes"] == ["rgb_array"]
    gymnasium.utils.env_checker.check_env(env.unwrapped if unwrapped else env)
    env.close()


def test_human_render_mode_is_declared_with_a_display(monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    env = FeedingEnv()  # DIRECT: nothing opens
    assert env.metadata["render_modes"] == ["rgb_array", "human"]
    assert FeedingEnv.metadata["render_modes"] == ["rgb_array", "human"]  # the class keeps both
    env.close()


def test_human_render_needs_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="display"):
        FeedingEnv(render_mode="human")


def test_truncation_at_200_steps(env):
    env.reset(seed=5)
    for step in range(200):
        _, rew, term, trunc, _ = env.step(ZERO)
        if step < 199:
            assert not term["robot"] and not trunc["robot"]
    assert trunc == {"robot": True, "human": True} and term == {"robot": False, "human": False}
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step(ZERO)


def test_termination_when_all_food_eaten(env):
    env.reset(seed=6)
    yaw = _approach_yaw(env)
    env.place_spoon(env.mouth_position(), np.array(p.getQuaternionFromEuler((0.0, 0.0, yaw))), carry_food=True)
    _, rew, term, trunc, infos = env.step(ZERO)
    assert term == {"robot": True, "human": True} and not trunc["robot"]
    assert infos["human"]["food_eaten"] == fs.N_FOOD
    assert infos["robot"]["reward_terms"]["food"] == pytest.approx(20.0 * fs.N_FOOD)
    assert rew["robot"] > 100
    assert env.agents == []


def test_perception_offset_changes_only_robot_view_of_human():
    plain, offset = FeedingEnv(), FeedingEnv(perception_offset=0.1)
    rng = np.random.default_rng(0)
    a = plain.reset(seed=8)[0]
    b = offset.reset(seed=8)[0]
    for _ in range(5):
        actions = {"robot": rng.uniform(-1, 1, 7).astype(np.float32), "human": rng.uniform(-1, 1, 4).astype(np.float32)}
        a, ra, *_ = plain.step(actions)
        b, rb, *_ = offset.step(actions)
        assert ra == rb
        np.testing.assert_array_equal(a["human"], b["human"])
        diff = b["robot"] - a["robot"]
        np.testing.assert_allclose(diff[ROBOT_PERCEIVED_HUMAN], 0.1, atol=1e-5)
        mask = np.ones(25, dtype=bool)
        mask[ROBOT_PERCEIVED_HUMAN] = False
        np.testing.assert_array_equal(diff[mask], 0.0)
    plain.close()
    offset.close()


def test_scripted_expert_feeds_and_finishes_early():
    env = make_joint_feeding_env()
    expert = FeedingScriptedExpert(env)
    obs, _ = env.reset(seed=0)
    batched, state = expert.predict(obs[None])
    assert batched.shape == (1, 11) and batched.dtype == np.float32 and state is None
    steps, adverse, done = 0, 0, False
    while not done:
        action, _ = expert.predict(obs)
        assert action.shape == (11,) and np.all(np.abs(action) <= 1.0)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        adverse += info["agents"]["robot"]["adverse"]
        done = terminated or truncated
    assert terminated and steps < 200
    assert info["agents"]["robot"]["food_eaten"] == fs.N_FOOD
    assert adverse <= 5
    with pytest.raises(ValueError, match="batch"):
        expert.predict(np.zeros((2, 48)))
    with pytest.raises(TypeError):
        FeedingScriptedExpert(object())
    env.close()


def test_envs_in_one_process_are_independent():
    a, b = FeedingEnv(), FeedingEnv()
    assert a.client != b.client
    a.reset(seed=0)
    b.reset(seed=1)
    before = b.spoon_pose()[0]
    for _ in range(5):
        a.step({"robot": np.ones(7, dtype=np.float32), "human": np.ones(4, dtype=np.float32)})
    np.testing.assert_array_equal(before, b.spoon_pose()[0])
    a.close()
    b.close()
    a.close()


def test_the_close_camera_shows_the_head_and_spoon():
    from sb3_decairl.envs.feeding import FeedingEnv

    scene = FeedingEnv(render_mode="rgb_array", render_width=96, render_height=72)
    close = FeedingEnv(render_mode="rgb_array", render_camera="close", render_width=96, render_height=72)
    scene.reset(seed=0)
    close.reset(seed=0)
    a, b = scene.render(), close.render()
    assert b.shape == (72, 96, 3) and b.std() > 5 and np.abs(a.astype(int) - b.astype(int)).mean() > 5
    with pytest.raises(ValueError, match="render_camera must be one of"):
        FeedingEnv(render_camera="top")
