"""The package's own model files load without unpickling: a planted payload is refused and never runs.

The payload is an object whose ``__reduce__`` makes unpickling call ``open(marker, "w")``; it is planted in every
member of a saved file where a pickle could hide. Loading must raise a ``ValueError`` that names the file and the
member, and the marker file must never appear.
"""

from __future__ import annotations

import base64
import io
import json
import pickle
import zipfile

import numpy as np
import pytest
import torch as th

from sb3_decairl import registry
from sb3_decairl.dec_airl import DecAIRL
from sb3_decairl.dec_ppo.policies import LocalPolicy
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import record_onion_demos


class Payload:
    """Unpickling this creates ``marker``."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _replace_member(source, target, member: str, content: bytes) -> None:
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for name in old.namelist():
            new.writestr(name, content if name == member else old.read(name))


def _torch_file_with(obj) -> bytes:
    buffer = io.BytesIO()
    th.save(obj, buffer)
    return buffer.getvalue()


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("saved")
    demos = record_onion_demos(n_pairs=300, seed=0)
    trainer = DecAIRL(OnionSortingVecEnv(2, seed=0), demos, seed=0, n_steps=16, batch_size=32,
                      policy_kwargs={"net_arch": {"pi": [8], "vf": [8]}}, reward_hid_sizes=(8,))
    trainer.save(folder / "trainer.zip")
    trainer.agent_policy("robot").save(folder / "robot.pt")
    return folder


def _payloads(marker: str) -> dict[str, bytes]:
    return {
        "raw pickle": pickle.dumps(Payload(marker)),
        "torch file of a payload": _torch_file_with({"policy": Payload(marker)}),
    }


@pytest.mark.parametrize("member", ["dec_airl.json", "generator.pth", "reward_net.pth"])
@pytest.mark.parametrize("how", ["raw pickle", "torch file of a payload"])
def test_dec_airl_load_refuses_a_payload_in_any_member(saved, tmp_path, member, how):
    marker = tmp_path / "marker"
    planted = tmp_path / "planted.zip"
    _replace_member(saved / "trainer.zip", planted, member, _payloads(str(marker))[how])
    with pytest.raises(ValueError) as error:
        DecAIRL.load(planted, env=OnionSortingVecEnv(2, seed=0))
    assert "planted.zip" in str(error.value) and repr(member) in str(error.value)
    assert not marker.exists()


def test_dec_airl_load_refuses_the_pickled_generator_of_the_earlier_format(saved, tmp_path):
    """Format 1 stored SB3's zip as the generator, whose ``data`` SB3 unpickles: refused before it is read."""
    marker = tmp_path / "marker"
    payload = base64.b64encode(pickle.dumps(Payload(str(marker)))).decode()
    gen = io.BytesIO()
    with zipfile.ZipFile(gen, "w") as z:
        z.writestr("data", json.dumps({"policy_class": {":type:": "<class 'type'>", ":serialized:": payload}}))
    planted = tmp_path / "legacy.zip"
    with zipfile.ZipFile(saved / "trainer.zip") as old, zipfile.ZipFile(planted, "w") as new:
        config = json.loads(old.read("dec_airl.json"))
        config["format"] = "sb3_decairl.DecAIRL/1"
        new.writestr("dec_airl.json", json.dumps(config))
        new.writestr("generator.zip", gen.getvalue())
        new.writestr("reward_net.pth", old.read("reward_net.pth"))
    with pytest.raises(ValueError, match="earlier format.*load_legacy_format"):
        DecAIRL.load(planted)
    assert not marker.exists()


def test_dec_airl_json_cannot_name_a_class_to_import(saved, tmp_path):
    """Classes in the JSON are looked up in a fixed table, never imported from the name in the file."""
    planted = tmp_path / "class.zip"
    with zipfile.ZipFile(saved / "trainer.zip") as old:
        config = json.loads(old.read("dec_airl.json"))
    config["generator"]["policy_class"] = {"__class__": "os.system"}
    _replace_member(saved / "trainer.zip", planted, "dec_airl.json", json.dumps(config).encode())
    with pytest.raises(ValueError, match=r"policy_class' must be .*policy classes.*got \{'__class__': 'os.system'\}"):
        DecAIRL.load(planted)


@pytest.mark.parametrize("member", ["local_policy.json", "state_dict.pth"])
@pytest.mark.parametrize("how", ["raw pickle", "torch file of a payload"])
def test_local_policy_load_refuses_a_payload_in_any_member(saved, tmp_path, member, how):
    marker = tmp_path / "marker"
    planted = tmp_path / "planted.pt"
    _replace_member(saved / "robot.pt", planted, member, _payloads(str(marker))[how])
    with pytest.raises(ValueError) as error:
        LocalPolicy.load(planted)
    assert "planted.pt" in str(error.value) and repr(member) in str(error.value)
    assert not marker.exists()


def test_local_policy_load_refuses_a_payload_in_a_file_of_the_earlier_format(tmp_path):
    """The earlier LocalPolicy format (one torch file) is read with weights_only=True: a payload is refused."""
    marker = tmp_path / "marker"
    planted = tmp_path / "old.pt"
    planted.write_bytes(_torch_file_with({"config": {}, "state_dict": Payload(str(marker))}))
    with pytest.raises(ValueError, match="old.pt.*nothing was unpickled"):
        LocalPolicy.load(planted)
    assert not marker.exists()


def test_files_hold_only_json_and_tensors(saved):
    with zipfile.ZipFile(saved / "trainer.zip") as z:
        assert sorted(z.namelist()) == ["dec_airl.json", "generator.pth", "reward_net.pth"]
        config = json.loads(z.read("dec_airl.json"))
        assert config["format"] == "sb3_decairl.DecAIRL/2"
        assert config["generator"]["hyperparameters"]["n_steps"] == 16
        for member in ("generator.pth", "reward_net.pth"):
            th.load(io.BytesIO(z.read(member)), weights_only=True)
    with zipfile.ZipFile(saved / "robot.pt") as z:
        assert sorted(z.namelist()) == ["local_policy.json", "state_dict.pth"]
    loaded = LocalPolicy.load(saved / "robot.pt")
    assert loaded.predict(np.zeros(loaded.obs_dim, dtype=np.float32))[0].shape == ()


@pytest.fixture(scope="module")
def baseline_files(tmp_path_factory):
    """One small saved file of each baseline, with the names of its members."""
    from sb3_decairl.baselines import BC, MAAIRL, CoGAIL, DecGAIL, SuperSuitPPO

    folder = tmp_path_factory.mktemp("baselines")
    demos = record_onion_demos(n_pairs=300, seed=0)
    small = {"n_steps": 16, "batch_size": 32, "n_epochs": 1, "demo_batch_size": 32,
             "policy_kwargs": {"net_arch": {"pi": [8], "vf": [8]}}}
    trainers = {
        "ma_airl": MAAIRL(OnionSortingVecEnv(2, seed=0), demos, seed=0, reward_hid_sizes=(8,), **small),
        "dec_gail": DecGAIL(OnionSortingVecEnv(2, seed=0), demos, seed=0, reward_hid_sizes=(8,), **small),
        "bc": BC(OnionSortingVecEnv(2, seed=0), demos, seed=0, policy_kwargs={"net_arch": {"pi": [8], "vf": [8]}}),
        "co_gail": CoGAIL(OnionSortingVecEnv(2, seed=0), demos, seed=0, bc_epochs=0, **small),
        "supersuit_ppo": SuperSuitPPO("sb3_decairl/OnionSorting-v0", demos, seed=0, n_envs=2, reward_hid_sizes=(8,),
                                      **small),
    }
    files = {}
    for name, trainer in trainers.items():
        trainer.save(folder / f"{name}.zip")
        with zipfile.ZipFile(folder / f"{name}.zip") as z:
            files[name] = (folder / f"{name}.zip", z.namelist())
    return files


@pytest.mark.parametrize("algo", [a.key for a in registry.trainers() if a.key != "dec_airl"])  # DecAIRL's: above
@pytest.mark.parametrize("how", ["raw pickle", "torch file of a payload"])
def test_every_baselines_file_refuses_a_payload_in_any_member(baseline_files, tmp_path, algo, how):
    """Also through ``load_trainer`` (what ``sb3-decairl evaluate`` calls): nothing in a trainer's file is unpickled."""
    from sb3_decairl.algorithms import load_trainer

    path, members = baseline_files[algo]
    assert all(m.endswith((".json", ".pth")) for m in members), members
    for member in members:
        marker = tmp_path / f"marker_{member}"
        planted = tmp_path / f"planted_{member}.zip"
        _replace_member(path, planted, member, _payloads(str(marker))[how])
        with pytest.raises(ValueError) as error:
            load_trainer(planted)
        assert planted.name in str(error.value), str(error.value)
        assert not marker.exists()


def test_a_member_that_expands_past_the_limit_is_refused_before_reading(saved, tmp_path):
    """A zip bomb: a JSON member padded to 300 MiB of spaces compresses to about 1 MB."""
    planted = tmp_path / "bomb.zip"
    with zipfile.ZipFile(saved / "trainer.zip") as old, zipfile.ZipFile(planted, "w", zipfile.ZIP_DEFLATED) as new:
        for name in old.namelist():
            data = old.read(name)
            new.writestr(name, data + b" " * (300 * 2**20) if name == "dec_airl.json" else data)
    assert planted.stat().st_size < 3 * 2**20
    with pytest.raises(ValueError, match="'dec_airl.json' declares .* refused before reading"):
        DecAIRL.load(planted)
