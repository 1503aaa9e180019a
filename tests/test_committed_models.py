"""Every model committed in ``benchmarks/results/`` loads through the public loaders: the trainers' files through
``load_trainer`` (no pickle), DecPPO's SB3 zip through ``DecPPO.load_sb3_zip`` only (``DecPPO.load`` refuses it, naming
that method)."""

from __future__ import annotations

import pathlib

import pytest

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.dec_ppo import DecPPO

RESULTS = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "results"
#: DecPPO's files in SB3's pickled format (written by DecPPO.save up to 0.1.0)
SB3_ZIPS = ("feeding_expert.zip",)
COMMITTED = sorted(p.name for p in RESULTS.glob("*.zip"))


def test_there_are_committed_models():
    assert len(COMMITTED) >= 20 and set(SB3_ZIPS) <= set(COMMITTED)


# every file, the largest (feeding_ma_airl.zip, 6.9 MB) too: each loads in about 0.1 s (prediction only, no env)
@pytest.mark.parametrize("name", [n for n in COMMITTED if n not in SB3_ZIPS])
def test_a_committed_trainer_file_loads(name):
    model = load_trainer(RESULTS / name)
    assert model.num_timesteps >= 0 and model.policy is not None


@pytest.mark.parametrize("name", SB3_ZIPS)
def test_a_committed_sb3_zip_loads_only_through_the_explicit_method(name):
    with pytest.raises(ValueError, match=r"SB3's pickled format .*never unpickles.*DecPPO\.load_sb3_zip"):
        DecPPO.load(RESULTS / name)
    assert DecPPO.load_sb3_zip(RESULTS / name).num_timesteps > 0  # committed by the project: trusted
