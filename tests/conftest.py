"""Shared test settings and fixtures: one torch thread (small nets, 2-core CI), the onion line's expert demonstrations."""

import torch

torch.set_num_threads(1)


import copy  # noqa: E402

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def onion_demos():
    """``onion_demos(n)``: ``n`` expert pairs of the onion line (seed 0), recorded once per session; each call returns
    a copy, so a test that changes its demonstrations cannot change another's."""
    from sb3_decairl.tasks import record_onion_demos

    recorded = {}

    def get(n_pairs: int):
        if n_pairs not in recorded:
            recorded[n_pairs] = record_onion_demos(n_pairs=n_pairs, seed=0)
        return copy.deepcopy(recorded[n_pairs])

    return get


@pytest.fixture(scope="module")
def saved(onion_demos, tmp_path_factory):
    """One tiny saved file of every registered trainer and one LocalPolicy, ``kind -> path`` (written once per test
    module, so a test that edits a copy cannot change another module's files)."""
    from sb3_decairl.algorithms import ALGORITHMS, algorithm_class
    from sb3_decairl.envs import OnionSortingVecEnv

    demos = onion_demos(300)
    folder = tmp_path_factory.mktemp("saved")
    paths = {}
    for algo in sorted(ALGORITHMS):
        env = "sb3_decairl/OnionSorting-v0" if algo == "supersuit_ppo" else OnionSortingVecEnv(n_envs=2, seed=0)
        trainer = algorithm_class(algo)(env, demos, seed=0, n_steps=16, batch_size=16)
        trainer.save(folder / f"{algo}.zip")
        paths[algo] = folder / f"{algo}.zip"
        if algo == "dec_airl":
            trainer.agent_policy("robot").save(folder / "local_policy.zip")
            paths["local_policy"] = folder / "local_policy.zip"
    return paths
