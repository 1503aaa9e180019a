"""A tampered model file is refused with a ValueError naming the file and the member, for every trainer and
LocalPolicy: non-finite or wrong-shaped tensors, duplicate members, JSON nested too deeply or with huge integers."""

from __future__ import annotations

import io
import json
import zipfile

import pytest
import torch as th

from sb3_decairl import DecAIRL
from sb3_decairl.algorithms import ALGORITHMS, algorithm_class, load_trainer
from sb3_decairl.dec_ppo import LocalPolicy
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

ONION = "sb3_decairl/OnionSorting-v0"


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(300)


def _members(path):
    with zipfile.ZipFile(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist()}


def _rewrite(path, members, extra=()):
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in list(members.items()) + list(extra):
            archive.writestr(name, data)


def _tensor_members(members):
    return [n for n in members if n.endswith(".pth")]


def _saved(algo, demos, tmp_path):
    env = ONION if algo == "supersuit_ppo" else OnionSortingVecEnv(n_envs=2, seed=0)
    path = tmp_path / f"{algo}.zip"
    algorithm_class(algo)(env, demos, seed=0, n_steps=16, batch_size=16).save(path)
    return path


def _edit_first_weight(data, edit):
    content = th.load(io.BytesIO(data), weights_only=True)
    state = next(v for v in content.values() if isinstance(v, dict) and any(isinstance(t, th.Tensor) for t in v.values()))
    key = next(k for k, t in state.items() if isinstance(t, th.Tensor) and t.is_floating_point() and t.dim() == 2)
    state[key] = edit(state[key])
    buffer = io.BytesIO()
    th.save(content, buffer)
    return buffer.getvalue()


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
@pytest.mark.parametrize("tamper", ["nan", "shape", "duplicate"])
def test_tampered_tensors_and_members_are_value_errors_naming_the_member(algo, tamper, demos, tmp_path):
    path = _saved(algo, demos, tmp_path)
    members = _members(path)
    member = _tensor_members(members)[0]
    if tamper == "duplicate":
        _rewrite(path, members, extra=[(member, members[member])])
        match = "more than once"
    else:
        edit = (lambda t: t * float("nan")) if tamper == "nan" else (lambda t: t[:, :-1].clone())
        members[member] = _edit_first_weight(members[member], edit)
        _rewrite(path, members)
        match = "non-finite" if tamper == "nan" else "do not fit"
    with pytest.raises(ValueError, match=match) as info:
        load_trainer(path)
    assert str(path) in str(info.value) and (tamper == "duplicate" or member in str(info.value))


@pytest.mark.parametrize("payload", ["[" * 100_000 + "]" * 100_000, '{"format": ' + "9" * 5000 + "}"])
def test_hostile_json_is_a_value_error(payload, demos, tmp_path):
    path = _saved("dec_airl", demos, tmp_path)
    members = _members(path)
    members["dec_airl.json"] = payload.encode()
    _rewrite(path, members)
    with pytest.raises(ValueError, match="dec_airl.json"):
        DecAIRL.load(path)


def test_local_policy_tensors_are_checked(demos, tmp_path):
    robot = DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16).agent_policy("robot")
    robot.save(tmp_path / "robot.zip")
    members = _members(tmp_path / "robot.zip")
    state = th.load(io.BytesIO(members["state_dict.pth"]), weights_only=True)
    key = next(k for k, t in state.items() if t.dim() == 2)
    for edited, match in ((state[key] * float("inf"), "non-finite"), (state[key][:-1].clone(), "do not fit")):
        buffer = io.BytesIO()
        th.save({**state, key: edited}, buffer)
        _rewrite(tmp_path / "robot.zip", {**members, "state_dict.pth": buffer.getvalue()})
        with pytest.raises(ValueError, match=match):
            LocalPolicy.load(tmp_path / "robot.zip")


@pytest.mark.parametrize("env_id", ["this:Zen-v0", "NoSuchEnv-v9", 3])
def test_an_env_id_from_a_file_must_be_registered(env_id, demos, tmp_path):
    path = _saved("supersuit_ppo", demos, tmp_path)
    members = _members(path)
    config = json.loads(members["supersuit_ppo.json"])
    config["env_id"] = env_id
    members["supersuit_ppo.json"] = json.dumps(config).encode()
    _rewrite(path, members)
    with pytest.raises(ValueError, match="not a registered gymnasium id"):
        load_trainer(path)
