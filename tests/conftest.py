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
