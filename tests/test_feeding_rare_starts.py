"""benchmarks/feeding_rare_starts.py: swing starts are found from the expert's first robot action, in the
demonstrations and among env seeds, and the episodes of a list of seeds are those ``run_episodes`` gives for the same seeds."""

import numpy as np
import pytest

pytest.importorskip("pybullet")

from benchmarks import feeding_rare_starts  # noqa: E402
from benchmarks.feeding_failures import run_episodes, run_seeded_episodes  # noqa: E402
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert  # noqa: E402


class _Demos:
    def __init__(self, first_joint0: list[float], lengths: list[int]) -> None:
        self.episode_index = np.repeat(np.arange(len(lengths)), lengths)
        self.acts = np.zeros((len(self.episode_index), 11), dtype=np.float32)
        starts = np.r_[0, np.cumsum(lengths)[:-1]]
        self.acts[starts, 0] = first_joint0
        self.acts[starts + 1, 0] = -1.0  # a later step at -1 does not make a swing start


def test_swing_rows_are_the_rows_of_episodes_whose_first_robot_action_swings():
    demos = _Demos([0.1, -1.0, -0.89, -0.9], [3, 2, 4, 2])
    rows = feeding_rare_starts.swing_episode_rows(demos)
    assert rows.tolist() == [False] * 3 + [True] * 2 + [False] * 4 + [True] * 2


def test_one_episode_per_listed_seed_in_order_is_what_run_episodes_gives():
    """(An episode's result also depends slightly on the episodes before it in the same env, so the lists compared
    run the same seeds in the same order.)"""
    expert = lambda venv: FeedingScriptedExpert(venv.envs)  # noqa: E731
    listed = run_seeded_episodes(expert, [1001, 1002], 0.1)
    consecutive = run_episodes(expert, 2, 1001, 0.1)
    assert listed["rewards"] == consecutive["rewards"]
    assert listed["start_pose"] == consecutive["start_pose"]
    assert listed["n_episodes"] == 2
    assert run_seeded_episodes(expert, [1002], 0.1)["start_pose"] == [consecutive["start_pose"][1]]


def test_the_table1_swing_starts_are_found_among_the_env_seeds():
    seeds = feeding_rare_starts.swing_seeds(1030, 20)
    assert 1036 in seeds and 1048 in seeds
    assert all(1030 <= s < 1050 for s in seeds)
