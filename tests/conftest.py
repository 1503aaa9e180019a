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


@pytest.fixture(scope="session")
def benchmark_script():
    """``benchmark_script(name)``: the module of ``benchmarks/<name>.py``, imported from its file (``benchmarks/`` is
    a folder of scripts, not a package); each call imports it afresh."""
    import importlib.util
    import pathlib

    folder = pathlib.Path(__file__).resolve().parents[1] / "benchmarks"

    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, folder / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load
