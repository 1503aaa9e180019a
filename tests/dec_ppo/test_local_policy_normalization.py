"""Deployment under VecNormalize: a LocalPolicy (and its ONNX export) acts on raw observations as the joint policy did."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import VecNormalize

from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.dec_ppo import DecPPO
from sb3_decairl.dec_ppo.local_policy import LocalPolicy
from sb3_decairl.envs.feeding import FeedingEnv


@pytest.fixture(scope="module", params=["local", "global"])
def trained(request):
    """A DecPPO trained a few steps under VecNormalize (non-trivial statistics) and raw observations."""
    th.manual_seed(0)
    venv = VecNormalize(make_joint_vec_env(FeedingEnv, n_envs=2, seed=0), clip_obs=3.0)
    model = DecPPO("DecMlpPolicy", venv, n_steps=16, batch_size=32, n_epochs=1, seed=0,
                   policy_kwargs={"net_arch": {"pi": [32], "vf": [16]}, "actor_obs": request.param})
    model.learn(64)
    venv.training = False
    rng = np.random.default_rng(0)
    raw = []
    venv.reset()
    for _ in range(10):
        venv.step(rng.uniform(-1, 1, size=(2, 11)).astype(np.float32))
        raw.append(venv.get_original_obs())
    yield model, venv, np.concatenate(raw).astype(np.float32)
    venv.close()


def _joint_actions(model: DecPPO, venv: VecNormalize, raw: np.ndarray) -> np.ndarray:
    actions, _ = model.predict(venv.normalize_obs(raw), deterministic=True)
    return actions


def _local_input(model: DecPPO, local: LocalPolicy, agent: str, raw: np.ndarray) -> np.ndarray:
    return raw if local.input_is_global else model.agent_layout.local_obs(raw, agent)


def test_local_policy_on_raw_observations_equals_the_joint_policy(trained, tmp_path):
    model, venv, raw = trained
    assert np.abs(venv.normalize_obs(raw)).max() > 1.0  # the statistics are far from the identity
    joint = model.agent_layout.split_actions(_joint_actions(model, venv, raw))
    for i, agent in enumerate(model.agent_layout.agents):
        local = model.agent_policy(agent)
        assert local.normalizes_obs
        actions, _ = local.predict(_local_input(model, local, agent, raw), deterministic=True)
        np.testing.assert_allclose(actions, joint[i], atol=1e-5)
        # without the statistics the same actor acts differently on raw observations
        bare = model.policy.local_policy(agent)
        assert not bare.normalizes_obs
        bare_actions, _ = bare.predict(_local_input(model, bare, agent, raw), deterministic=True)
        assert np.abs(bare_actions - joint[i]).max() > 1e-3
        # the statistics travel with save/load
        local.save(str(tmp_path / f"{agent}.pt"))
        loaded = LocalPolicy.load(str(tmp_path / f"{agent}.pt"))
        again, _ = loaded.predict(_local_input(model, loaded, agent, raw), deterministic=True)
        np.testing.assert_allclose(again, actions, atol=1e-6)


def test_onnx_export_carries_the_normalization(trained, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    model, venv, raw = trained
    joint = model.agent_layout.split_actions(_joint_actions(model, venv, raw))
    for i, agent in enumerate(model.agent_layout.agents):
        local = model.agent_policy(agent)
        path = str(tmp_path / f"{agent}.onnx")
        local.export_onnx(path)
        session = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
        (actions, _) = session.run(None, {"obs": _local_input(model, local, agent, raw)})
        np.testing.assert_allclose(actions, joint[i], atol=1e-5)


def test_set_obs_normalization_checks_its_arguments(trained):
    model, _, _ = trained
    local = model.policy.local_policy("robot")
    with pytest.raises(ValueError, match="shape"):
        local.set_obs_normalization(np.zeros(3), np.ones(3), 10.0)
    with pytest.raises(ValueError, match="clip_obs"):
        local.set_obs_normalization(np.zeros(local.obs_dim), np.ones(local.obs_dim), 0.0)
