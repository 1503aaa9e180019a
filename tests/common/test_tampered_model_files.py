"""A tampered model file is refused with a ValueError naming the file and the member, for every trainer and
LocalPolicy: non-finite or wrong-shaped tensors, duplicate members, JSON nested too deeply or with huge integers;
tensors of another dtype (complex, int8, bool, float16), layout (sparse, not contiguous, zero strides), optimizer
states the package's Adam never writes (eps NaN or 0, maximize, betas outside [0, 1), a negative lr, step or
exp_avg_sq, moments of another shape than their parameter), negative variances and counts."""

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


# ---------------------------------------------------------------------- tensors and optimizer state in the schema
def _edit_member(data, edit):
    """The torch file ``data`` with ``edit(content)`` applied to its loaded content."""
    content = th.load(io.BytesIO(data), weights_only=True)
    edit(content)
    buffer = io.BytesIO()
    th.save(content, buffer)
    return buffer.getvalue()


def _weight_key(state):
    return next(k for k, t in state.items() if isinstance(t, th.Tensor) and t.dim() == 2)


def _set_weight(name, make):
    """An edit of the first 2-d weight of the member's state dict ``name``."""
    def edit(content):
        key = _weight_key(content[name])
        content[name][key] = make(content[name][key])
    return edit


def _set_group(name, key, value):
    def edit(content):
        content[name]["param_groups"][0][key] = value
    return edit


def _set_state(name, key, make):
    def edit(content):
        entry = next(iter(content[name]["state"].values()))
        entry[key] = make(entry[key])
    return edit


def _complex_nan(t):
    out = t.to(th.complex64).clone()
    out[0, 0] = complex(float("nan"), 0.0)
    return out


# member, edit, words of the message: every case the hostile tester found, and their neighbours
TENSOR_CASES = {
    "complex64 weight holding NaN": ("reward_net.pth", _set_weight("reward_net", _complex_nan), "has dtype complex64"),
    "int8 weight": ("reward_net.pth", _set_weight("reward_net", lambda t: t.to(th.int8)), "has dtype int8"),
    "bool weight": ("generator.pth", _set_weight("policy", lambda t: t > 0), "has dtype bool"),
    "float16 weight": ("generator.pth", _set_weight("policy", lambda t: t.half()), "has dtype float16"),
    "stride-0 expanded weight": ("reward_net.pth", _set_weight("reward_net", lambda t: t[:1, :1].expand(10**5, 10**5)),
                                 "is a view with zero strides"),
    "transposed weight": ("reward_net.pth", _set_weight("reward_net", lambda t: t.t()), "is not contiguous"),
    "sparse weight": ("reward_net.pth", _set_weight("reward_net", lambda t: t.to_sparse()), "sparse"),
    "negative running_var": ("reward_net.pth", lambda c: c["reward_net"]["base.obs_norm.running_var"].fill_(-1.0),
                             "holds a negative value (-1)"),
    "negative count": ("reward_net.pth", lambda c: c["reward_net"]["base.obs_norm.count"].fill_(-5.0), "negative value"),
    "eps nan": ("reward_net.pth", _set_group("disc_optimizer", "eps", float("nan")), "['eps'] must be a finite number in [1e-12, 1]"),
    "eps 0": ("generator.pth", _set_group("policy.optimizer", "eps", 0.0), "['eps'] must be a finite number in [1e-12, 1]"),
    "maximize": ("reward_net.pth", _set_group("disc_optimizer", "maximize", True), "['maximize'] must be one of [False]"),
    "differentiable": ("generator.pth", _set_group("policy.optimizer", "differentiable", True), "['differentiable']"),
    "beta 1": ("reward_net.pth", _set_group("disc_optimizer", "betas", (0.9, 1.0)), "two finite numbers in [0, 1)"),
    "lr negative": ("reward_net.pth", _set_group("disc_optimizer", "lr", -1e-3), "['lr'] must be a finite number >= 0 and <= 10"),
    "lr inf": ("generator.pth", _set_group("policy.optimizer", "lr", float("inf")), "['lr'] must be a finite number"),
    "lr nan": ("reward_net.pth", _set_group("disc_optimizer", "lr", float("nan")), "['lr'] must be a finite number >= 0 and <= 10"),
    "weight decay negative": ("reward_net.pth", _set_group("disc_optimizer", "weight_decay", -1.0), "['weight_decay']"),
    "unknown setting": ("reward_net.pth", _set_group("disc_optimizer", "nesterov", True), "is not a setting"),
    "exp_avg_sq negative": ("generator.pth", _set_state("policy.optimizer", "exp_avg_sq", lambda t: t - 1.0),
                            "['exp_avg_sq'] holds a negative value"),
    "exp_avg nan": ("reward_net.pth", _set_state("disc_optimizer", "exp_avg", lambda t: t * float("nan")), "non-finite"),
    "step negative": ("reward_net.pth", _set_state("disc_optimizer", "step", lambda t: t - 10**6),
                      "['step'] must be a finite number >= 0"),
    "step nan": ("generator.pth", _set_state("policy.optimizer", "step", lambda t: t * float("nan")), "['step']"),
    "moments of two shapes": ("reward_net.pth", _set_state("disc_optimizer", "exp_avg", lambda t: t.reshape(-1)[:1].clone()),
                              "tensors of one shape"),
    "random state of floats": ("generator.pth", lambda c: c.update(torch_rng_state=c["torch_rng_state"].float()),
                               "must be a 1-d uint8 tensor"),
}


def _learned(algo, demos, tmp_path):
    """A saved trainer after one round (its optimizers have a state)."""
    env = ONION if algo == "supersuit_ppo" else OnionSortingVecEnv(n_envs=2, seed=0)
    path = tmp_path / f"{algo}.zip"
    algorithm_class(algo)(env, demos, seed=0, n_steps=16, batch_size=16, n_epochs=1).learn(32).save(path)
    return path


@pytest.mark.parametrize("case", sorted(TENSOR_CASES))
def test_tensors_and_optimizer_states_outside_the_schema_are_refused(case, demos, tmp_path):
    path = _learned("dec_airl", demos, tmp_path)
    members = _members(path)
    member, edit, words = TENSOR_CASES[case]
    members[member] = _edit_member(members[member], edit)
    _rewrite(path, members)
    with pytest.raises(ValueError) as info:
        load_trainer(path)
    message = str(info.value)
    assert message.startswith(f"{str(path)!r}: member {member!r}: ") and words in message, message


@pytest.mark.parametrize("key", ["exp_avg", "exp_avg_sq"])
def test_optimizer_moments_of_another_shape_than_their_parameter_are_refused(key, demos, tmp_path):
    """torch's load_state_dict compares only the number of parameters; a moment of another shape failed (or
    broadcast) at the first update."""
    for algo, member, name in (("dec_airl", "reward_net.pth", "disc_optimizer"),
                               ("dec_airl", "generator.pth", "policy.optimizer"),
                               ("co_gail", "tensors.pth", "disc_optimizer"),
                               ("supersuit_ppo", "reward_net.pth", "disc_optimizer")):
        path = _learned(algo, demos, tmp_path)
        members = _members(path)

        def edit(content):
            entry = content[name]["state"][0]
            entry["exp_avg"], entry["exp_avg_sq"] = th.zeros(7), th.zeros(7)

        members[member] = _edit_member(members[member], edit)
        _rewrite(path, members)
        with pytest.raises(ValueError, match=r"do not fit .*has exp_avg of shape \(7,\)") as info:
            load_trainer(path)
        assert str(path) in str(info.value)


def test_a_local_policy_with_a_negative_obs_var_is_refused(demos, tmp_path):
    robot = DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16).agent_policy("robot")
    robot.set_obs_normalization(th.zeros(robot.obs_dim).numpy(), th.ones(robot.obs_dim).numpy(), clip_obs=10.0)
    robot.save(tmp_path / "robot.zip")
    assert LocalPolicy.load(tmp_path / "robot.zip").normalizes_obs
    members = _members(tmp_path / "robot.zip")
    members["state_dict.pth"] = _edit_member(members["state_dict.pth"], lambda c: c["obs_var"].__setitem__(0, -1.0))
    _rewrite(tmp_path / "robot.zip", members)
    with pytest.raises(ValueError, match=r"member 'state_dict.pth': \['obs_var'\] holds a negative value"):
        LocalPolicy.load(tmp_path / "robot.zip")


def test_a_co_gail_return_normalizer_with_a_negative_variance_is_refused(demos, tmp_path):
    path = _saved("co_gail", demos, tmp_path)
    members = _members(path)
    members["tensors.pth"] = _edit_member(members["tensors.pth"], lambda c: c["return_normalizer"]["var"].fill_(-1.0))
    _rewrite(path, members)
    with pytest.raises(ValueError, match=r"\['return_normalizer'\]\['var'\] holds a negative value"):
        load_trainer(path)


def test_a_tensor_member_of_too_many_records_is_refused_before_torch_reads_it(demos, tmp_path):
    path = _saved("dec_airl", demos, tmp_path)
    members = _members(path)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as inner:
        for i in range(70_000):
            inner.writestr(f"archive/data/{i}", b"")
    members["reward_net.pth"] = buffer.getvalue()
    _rewrite(path, members)
    with pytest.raises(ValueError, match=r"member 'reward_net.pth' declares 70000 records, more than the 65536"):
        load_trainer(path)


def test_the_earlier_local_policy_format_is_checked_by_the_same_schema(demos, tmp_path):
    """One torch file ``{"config", "state_dict"}`` (read with weights_only=True): its config and tensors get the checks
    of the current format's members."""
    robot = DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16).agent_policy("robot")
    state = {k: v.detach().clone() for k, v in robot.state_dict().items()}
    th.save({"config": robot.config, "state_dict": state}, tmp_path / "robot.pt")
    assert LocalPolicy.load(tmp_path / "robot.pt").agent == "robot"
    th.save({"config": {**robot.config, "input_dim": 10**9}, "state_dict": state}, tmp_path / "huge.pt")
    with pytest.raises(ValueError, match=r"field 'config.input_dim' must be an int in \[1, 1048576\]"):
        LocalPolicy.load(tmp_path / "huge.pt")
    key = _weight_key(state)
    th.save({"config": robot.config, "state_dict": {**state, key: state[key].to(th.int8)}}, tmp_path / "int8.pt")
    with pytest.raises(ValueError, match="has dtype int8"):
        LocalPolicy.load(tmp_path / "int8.pt")
    for name, tampered in (("shape", {**state, key: th.zeros(7, *state[key].shape[1:])}),
                           ("missing", {k: v for k, v in state.items() if k != key})):
        th.save({"config": robot.config, "state_dict": tampered}, tmp_path / f"{name}.pt")
        with pytest.raises(ValueError, match=r"the tensors of member\(s\) \['state_dict'\] do not fit the model"):
            LocalPolicy.load(tmp_path / f"{name}.pt")
