"""Model files name the package's classes by stable names (``sb3_decairl.<ClassName>``) with an alias table for
earlier names, so a module can move without breaking saved models; every committed model loads."""

from __future__ import annotations

import pathlib

import numpy as np
import pytest

import sb3_decairl.baselines  # noqa: F401  (registers the baselines' classes, as loading their files does)
from sb3_decairl.algorithms import load_trainer
from sb3_decairl.persistence.classes import CLASS_NAME_ALIASES, register_model_class
from sb3_decairl.persistence.values import value_from_json, value_to_json
from sb3_decairl.dec_ppo.buffers import DecRolloutBuffer
from sb3_decairl.dec_ppo.policies import DecActorCriticPolicy

RESULTS = pathlib.Path(__file__).resolve().parents[2] / "benchmarks" / "results"
COMMITTED = sorted(p.name for p in RESULTS.glob("*.zip") if p.name != "feeding_expert.zip")  # that one is SB3's


def test_files_name_classes_by_stable_names_and_read_the_earlier_ones():
    assert value_to_json(DecActorCriticPolicy, "policy_class") == {"__class__": "sb3_decairl.DecActorCriticPolicy"}
    assert value_to_json(DecRolloutBuffer, "rollout_buffer_class") == {"__class__": "sb3_decairl.DecRolloutBuffer"}
    for old, stable in CLASS_NAME_ALIASES.items():
        assert value_from_json({"__class__": old}, "x") is value_from_json({"__class__": stable}, "x")
    with pytest.raises(ValueError, match="unknown class"):
        value_from_json({"__class__": "os.system"}, "policy_class")


def test_a_moved_class_keeps_its_name_and_a_clash_is_refused():
    moved = type("DecActorCriticPolicy", (), {"__module__": "sb3_decairl.somewhere_else"})
    with pytest.raises(ValueError, match="two model classes"):
        register_model_class(moved)
    assert value_from_json({"__class__": "sb3_decairl.DecActorCriticPolicy"}, "x") is DecActorCriticPolicy


@pytest.mark.parametrize("name", COMMITTED)
def test_every_committed_model_loads_and_acts(name):
    pytest.importorskip("pybullet")
    trainer = load_trainer(RESULTS / name)
    obs = np.zeros((3, trainer.agent_layout.global_obs_dim), dtype=np.float32)
    actions, _ = trainer.predict(obs, deterministic=True)
    assert actions.shape == (3, trainer.agent_layout.joint_action_dim) and np.all(np.isfinite(actions))  # Box and Discrete teams
