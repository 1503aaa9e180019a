"""Every size a model file gives has an upper bound (``sb3_decairl.common.limits``), checked before anything is
allocated: a hand-edited count, width, length or product that would take gigabytes or hours (env copies, rollout
steps, batches, observation and action widths, layers and their weights, agents, members of the zip) is a ValueError
naming the file and the field, within a second, never a MemoryError, a RuntimeError from torch's allocator or a hang;
the trainers' constructors refuse floats for ``n_steps`` / ``batch_size`` and rollouts beyond the bound."""

from __future__ import annotations

import copy
import io
import json
import re
import struct
import time
import zipfile

import pytest
import torch as th

from sb3_decairl import DecAIRL
from sb3_decairl.algorithms import load_trainer
from sb3_decairl.common import limits
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.dec_ppo import DecPPO, LocalPolicy
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from time_limits import time_limit

#: seconds a refusal may take (the hostile files used to hang, or to allocate for minutes)
SECONDS = 10


def _members(path):
    with zipfile.ZipFile(path) as archive:
        return {info.filename: archive.read(info) for info in archive.infolist()}


def _json_member(members):
    return next(n for n in members if n.endswith(".json"))


def _edited(path, target, field, value):
    """A copy of the file at ``path`` with the dotted ``field`` of its JSON member set to ``value``."""
    members = _members(path)
    member = _json_member(members)
    config = json.loads(members[member])
    *parents, last = field.split(".")
    node = config
    for key in parents:
        node = node[int(key)] if isinstance(node, list) else node[key]
    node[int(last) if isinstance(node, list) else last] = copy.deepcopy(value)
    members[member] = json.dumps(config).encode()
    with zipfile.ZipFile(target, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return target, member


def _load(kind, path):
    return LocalPolicy.load(path) if kind == "local_policy" else load_trainer(path)


# kind, field, hostile value, words of the message (the hostile tester's cases and their neighbours)
HUGE = [
    ("dec_airl", "generator.n_envs", 10**9, "must be an int in [1, 1048576]"),
    ("dec_airl", "generator.hyperparameters.n_steps", 10**9, "must be an int in [1, 1048576]"),
    ("dec_airl", "generator.hyperparameters.batch_size", 10**9, "must be an int in [1, 4194304]"),
    ("dec_airl", "generator.hyperparameters.policy_kwargs.net_arch", [16384, 16384], "weights and biases, more than"),
    ("dec_airl", "generator.hyperparameters.policy_kwargs.net_arch", [64] * 100_000, "a list of at most 64 ints"),
    ("dec_airl", "generator.hyperparameters.policy_kwargs.net_arch", {"pi": [64], "vf": [16384, 16384]}, "more than"),
    ("dec_airl", "generator.observation_space.shape", [10**9], "generator.observation_space"),
    ("dec_airl", "generator.action_space.nvec", [10**9, 6], "generator.action_space"),
    ("dec_airl", "demo_batch_size", 10**12, "must be an int in [1, 4194304]"),
    ("dec_airl", "bc_batch_size", 10**12, "must be an int in [1, 4194304]"),
    ("dec_airl", "reward_net.hid_sizes", [16384, 16384], "a reward net of"),
    ("dec_airl", "reward_net.hid_sizes", [8] * 1000, "a list of 0 to 64 entries"),
    ("dec_airl", "reward_net.potential_hid_sizes", [16384, 16384], "a reward net of"),
    ("dec_airl", "layout.action_spaces.0.n", 10**9, "a joint action of width"),
    ("dec_airl", "layout.agents", [f"a{i}" for i in range(2000)], "at most 1024 agents"),
    ("ma_airl", "reward_net.hid_sizes", [8192, 8192], "2 reward nets of"),
    ("dec_gail", "reward_net.hid_sizes", [16384, 16384], "a reward net of"),
    ("bc", "generator.n_envs", 10**9, "must be an int in [1, 1048576]"),
    ("co_gail", "latent.code_size", 10**9, "must be an int in [1, 1048576]"),
    ("co_gail", "discriminator.hid_sizes", [16384, 16384], "a reward net of"),
    ("supersuit_ppo", "n_envs", 10**7, "must be an int in [1, 1024]"),
    ("supersuit_ppo", "reward_hid_sizes", [16384, 16384], "a reward net of"),
    ("supersuit_ppo", "ppo.hyperparameters.policy_kwargs.net_arch", [16384, 16384], "a policy"),
    ("local_policy", "config.input_dim", 10**9, "must be an int in [1, 1048576]"),
    ("local_policy", "config.action_space", {"n": 10**9}, "config.action_space"),
    ("local_policy", "config.action_space", {"low": [0.0] * 2_000_000, "high": [1.0] * 2_000_000}, "config.action_space"),
    ("local_policy", "config.pi_arch", [16384, 16384], "an actor of"),
    ("local_policy", "config.pi_arch", [64] * 100_000, "a list of 0 to 64 entries"),
    ("local_policy", "config.agent_id", [0, 10**9], "config.agent_id"),
]


@pytest.mark.parametrize("kind, field, value, words", HUGE, ids=[f"{k}:{f}={str(v)[:20]}" for k, f, v, _ in HUGE])
def test_a_huge_size_in_a_file_is_refused_before_anything_is_allocated(kind, field, value, words, saved, tmp_path):
    path, member = _edited(saved[kind], tmp_path / "m.zip", field, value)
    named = field.rsplit(".", 1)[0] if field.endswith((".nvec", ".shape")) else field
    named = "layout.action_spaces" if named.startswith("layout.action_spaces") else named
    with time_limit(SECONDS), pytest.raises(ValueError) as info:
        _load(kind, path)
    message = str(info.value)
    assert message.startswith(f"{str(path)!r}: member {member!r}: field "), message
    assert f"'{named}" in message and words in message, message


def test_a_rollout_of_bounded_factors_is_bounded_as_a_product(saved, tmp_path):
    path, _ = _edited(saved["dec_airl"], tmp_path / "a.zip", "generator.n_envs", 10**5)
    path, _ = _edited(path, tmp_path / "m.zip", "generator.hyperparameters.n_steps", 10**5)
    with time_limit(SECONDS), pytest.raises(ValueError, match=r"field 'generator.hyperparameters.n_steps' times n_envs "
                                                       r"\(100000\) makes rollouts of 10000000000 rows"):
        load_trainer(path)


def test_the_package_writes_files_far_inside_the_limits(saved):
    for kind, path in saved.items():
        assert _load(kind, path) is not None
    assert limits.mlp_parameters(13, [64, 64], 6) == (13 + 1) * 64 + (64 + 1) * 64 + (64 + 1) * 6
    assert limits.mlp_parameters(4, [], 0) == 0


def _many_members(path, n):
    with zipfile.ZipFile(path, "w") as archive:
        for i in range(n):
            archive.writestr(f"m{i}", b"")
    return path


@pytest.mark.parametrize("load", [load_trainer, DecAIRL.load, LocalPolicy.load])
def test_a_zip_of_100000_members_is_refused_at_once(load, tmp_path):
    path = _many_members(tmp_path / "many.zip", 100_000)
    started = time.perf_counter()
    with time_limit(SECONDS), pytest.raises(ValueError, match=r"declares 100000 members, more than the 256") as info:
        load(path)
    assert str(path) in str(info.value) and time.perf_counter() - started < 2


def test_a_zip_that_understates_its_members_is_counted_as_it_is_read(saved, tmp_path):
    """The end record's count can lie (zipfile reads the directory whatever it says): the entries read are counted."""
    path = _many_members(tmp_path / "many.zip", 300)
    data = bytearray(path.read_bytes())
    end = data.rfind(b"PK\x05\x06")
    struct.pack_into("<HH", data, end + 8, 1, 1)  # entries on this disk, entries in all
    path.write_bytes(bytes(data))
    with time_limit(SECONDS), pytest.raises(ValueError, match=r"holds 300 members, more than the 256"):
        DecAIRL.load(path)


@pytest.mark.filterwarnings("ignore:Duplicate name")
def test_duplicate_members_are_named(saved, tmp_path):
    members = _members(saved["dec_airl"])
    path = tmp_path / "m.zip"
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
        for i in range(100):
            archive.writestr(f"x{i}", b"")
            archive.writestr(f"x{i}", b"")
    with time_limit(SECONDS), pytest.raises(ValueError, match=r"has the members \['x0', 'x1', 'x10', .* more than once"):
        DecAIRL.load(path)


def test_an_agent_layout_description_is_bounded():
    one = {"low": [0.0], "high": [1.0]}
    with pytest.raises(ValueError, match="names 2000 agents, more than 1024"):
        AgentLayout.from_dict({"agents": [f"a{i}" for i in range(2000)], "obs_spaces": [one] * 2000,
                               "action_spaces": [{"n": 2}] * 2000})
    with pytest.raises(ValueError, match=r"action_spaces'\]\[0\]\['n'\] must be an integer <= 1048576"):
        AgentLayout.from_dict({"agents": ["a"], "obs_spaces": [one], "action_spaces": [{"n": 10**9}]})
    with pytest.raises(ValueError, match="has 2000000 entries, more than the 1048576"):
        AgentLayout.from_dict({"agents": ["a"], "obs_spaces": [{"low": [0.0] * 2_000_000, "high": [1.0]}],
                               "action_spaces": [{"n": 2}]})
    wide = {"low": [0.0] * 600_000, "high": [1.0] * 600_000}
    with pytest.raises(ValueError, match="a global observation of 1200000 numbers, more than 1048576"):
        AgentLayout.from_dict({"agents": ["a", "b"], "obs_spaces": [wide, wide], "action_spaces": [{"n": 2}] * 2})


@pytest.mark.parametrize("kwargs", [{"n_steps": 16.0}, {"batch_size": 16.0}, {"batch_size": 16.7}, {"n_steps": "16"},
                                    {"batch_size": True}])
def test_dec_airl_refuses_a_float_rollout_or_batch(kwargs, onion_demos):
    given = {"n_steps": 16, "batch_size": 16, **kwargs}
    name = next(iter(kwargs))
    with pytest.raises((TypeError, ValueError), match=name):
        DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), onion_demos(200), **given)


@pytest.mark.parametrize("kwargs, words", [
    ({"n_steps": 10**9}, "n_steps must be an integer <= 1048576"),
    ({"batch_size": 10**9}, "batch_size must be an integer <= 4194304"),
    ({"n_steps": 2**20}, "n_steps * n_envs must be <= 4194304"),  # 8 envs
])
def test_dec_ppo_bounds_its_rollout_and_batch(kwargs, words):
    with pytest.raises(ValueError, match=words.replace("*", r"\*")):
        DecPPO("DecMlpPolicy", OnionSortingVecEnv(n_envs=8, seed=0), **kwargs)


@pytest.mark.parametrize("name", ["demo_batch_size", "bc_batch_size"])
def test_dec_airl_bounds_its_demonstration_batches(name, onion_demos):
    """A huge demonstration batch is refused when the trainer is built, not at the first draw (a MemoryError)."""
    with pytest.raises(ValueError, match=name):
        DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), onion_demos(200), **{name: limits.MAX_BATCH_SIZE + 1})
    trainer = DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), onion_demos(200), **{name: limits.MAX_BATCH_SIZE})
    assert getattr(trainer, name) == limits.MAX_BATCH_SIZE


@pytest.mark.parametrize("kind", ["dec_airl", "ma_airl", "dec_gail", "bc", "co_gail"])
@pytest.mark.parametrize("entry", ["policy", "policy.optimizer"])
def test_a_generator_member_whose_networks_are_not_state_dicts_is_refused_naming_the_key(kind, entry, saved, tmp_path):
    members = _members(saved[kind])
    tensors = th.load(io.BytesIO(members["generator.pth"]), weights_only=True)
    tensors[entry] = [1, 2]
    buffer = io.BytesIO()
    th.save(tensors, buffer)
    members["generator.pth"] = buffer.getvalue()
    target = tmp_path / "m.zip"
    with zipfile.ZipFile(target, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    with pytest.raises(ValueError, match=rf"member 'generator.pth': \['{re.escape(entry)}'\] must be an? "):
        load_trainer(target)
