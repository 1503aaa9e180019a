"""ONNX export works after the base install (onnx and onnxscript are dependencies), and names what is missing where
an environment lacks them, before torch's exporter runs."""

from __future__ import annotations

import importlib.util

import pytest

from sb3_decairl import DecPPO
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv


def test_the_exporter_dependencies_are_installed_with_the_package():
    import re
    from importlib.metadata import requires

    base = {re.match(r"[A-Za-z0-9_.-]+", r).group() for r in requires("sb3-decairl") if "extra ==" not in r}
    assert {"onnx", "onnxscript"} <= base


def test_a_missing_exporter_dependency_is_named(tmp_path, monkeypatch):
    robot = DecPPO("DecMlpPolicy", OnionSortingVecEnv(n_envs=1, seed=0), n_steps=8, batch_size=8).agent_policy("robot")
    find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "onnxscript" else find_spec(name, *a))
    with pytest.raises(ImportError, match="ONNX export needs onnxscript"):
        robot.export_onnx(tmp_path / "robot.onnx")
    assert not (tmp_path / "robot.onnx").exists()
