"""The robot's perception model on the feeding env: a per-episode offset and per-step noise on what it perceives of
the human (robot observation entries 17-24), off by default; the unperturbed view stays in the robot's info."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet")

from sb3_decairl.envs.feeding import ROBOT_PERCEIVED_HUMAN, FeedingEnv  # noqa: E402

HUMAN_HEAD = slice(14, 21)  # the human's own (true) head position and orientation
ROBOT_HEAD = slice(ROBOT_PERCEIVED_HUMAN.start, ROBOT_PERCEIVED_HUMAN.start + 7)


def _episode_errors(env: FeedingEnv, seed: int, steps: int = 4) -> np.ndarray:
    obs, infos = env.reset(seed=seed)
    errors = [obs["robot"][ROBOT_HEAD] - obs["human"][HUMAN_HEAD]]
    for _ in range(steps):
        obs, *_ = env.step({a: np.zeros(env.action_space(a).shape, dtype=np.float32) for a in env.agents})
        errors.append(obs["robot"][ROBOT_HEAD] - obs["human"][HUMAN_HEAD])
    return np.array(errors)


def test_off_by_default_the_robot_perceives_the_true_head():
    env = FeedingEnv()
    np.testing.assert_allclose(_episode_errors(env, seed=0), 0.0, atol=1e-6)
    _, infos = env.reset(seed=0)
    assert "true_observation" not in infos["robot"]


def test_the_episode_offset_holds_for_an_episode_and_changes_between_episodes():
    env = FeedingEnv(perception_episode_offset=0.1)
    first, second = _episode_errors(env, seed=0), _episode_errors(env, seed=1)
    np.testing.assert_allclose(first - first[0], 0.0, atol=1e-6)  # constant within the episode
    assert np.all(np.abs(first) <= 0.1 + 1e-6) and np.abs(first).max() > 0.01
    assert np.abs(first[0] - second[0]).max() > 1e-3
    np.testing.assert_allclose(_episode_errors(FeedingEnv(perception_episode_offset=0.1), seed=0), first)  # seeded


def test_per_step_noise_and_the_true_view_in_the_info():
    env = FeedingEnv(perception_noise=0.05)
    errors = _episode_errors(env, seed=0, steps=20)
    assert 0.02 < errors.std() < 0.08 and np.abs(errors.mean()) < 0.03
    obs, infos = env.reset(seed=3)
    true = infos["robot"]["true_observation"]
    np.testing.assert_allclose(true[ROBOT_HEAD], obs["human"][HUMAN_HEAD], atol=1e-6)
    outside = np.r_[0:ROBOT_PERCEIVED_HUMAN.start, ROBOT_PERCEIVED_HUMAN.stop:len(true)]
    np.testing.assert_array_equal(true[outside], obs["robot"][outside])  # only the perceived human is perturbed
    assert "true_observation" not in infos["human"]


@pytest.mark.parametrize("kwargs", [{"perception_noise": -0.1}, {"perception_episode_offset": float("nan")}])
def test_bad_sizes_are_refused(kwargs):
    with pytest.raises(ValueError, match="must be a finite number >= 0"):
        FeedingEnv(**kwargs)
