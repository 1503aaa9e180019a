"""Hypothesis over every field of a trainer's JSON member: a hand-edited value (another type, a huge or negative
number, a missing field) either loads or is refused with a ValueError naming the file, never another exception; and
over what decides the memory a load takes and what the tensors hold: sizes beyond their bounds and products of
bounded sizes (env copies, rollout steps, batches, spaces, layers and widths), tensors of another dtype, layout or
stride, optimizer states with values the package's Adam never writes. Those are refused with a ValueError naming
the file (and the member), in seconds: never a MemoryError, a RuntimeError, a hang or a silent load."""

from __future__ import annotations

import io
import json
import math
import zipfile

import pytest
import torch as th
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.common import limits
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import record_onion_demos
from time_limits import time_limit

#: examples of the default run, and of the full run behind the ``slow`` marker (``python -m pytest -m slow``)
EXAMPLES, FULL_EXAMPLES = 25, 300


def _paths(value, prefix=()):
    """Every (path, value) of a JSON tree."""
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _paths(item, (*prefix, key))
    elif isinstance(value, list) and len(value) <= 8:
        for i, item in enumerate(value):
            yield from _paths(item, (*prefix, i))
    yield prefix, value


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    from sb3_decairl import DecAIRL

    folder = tmp_path_factory.mktemp("fuzz_model")
    demos = record_onion_demos(n_pairs=300, seed=0)
    path = folder / "m.zip"
    DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=16, batch_size=16).learn(32).save(path)
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    config = json.loads(members["dec_airl.json"])
    leaves = [p for p, _ in _paths(config) if p and not (len(p) > 1 and p[0] == "random_state")]
    return {"folder": folder, "members": members, "config": config, "leaves": leaves}


REPLACEMENTS = st.one_of(st.none(), st.booleans(), st.integers(-(10**30), 10**30), st.floats(allow_nan=True),
                         st.text(max_size=5), st.lists(st.integers(-3, 3), max_size=3), st.just({}), st.just("DELETE"))


def _fuzz(max_examples):
    return settings(max_examples=max_examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


@_fuzz(EXAMPLES)
@given(data=st.data(), replacement=REPLACEMENTS)
def test_a_hand_edited_field_loads_or_is_a_value_error(saved, data, replacement):
    _edit_and_load(saved, data, replacement)


@pytest.mark.slow
@_fuzz(FULL_EXAMPLES)
@given(data=st.data(), replacement=REPLACEMENTS)
def test_a_hand_edited_field_loads_or_is_a_value_error_full_budget(saved, data, replacement):
    _edit_and_load(saved, data, replacement)


def _edit_and_load(saved, data, replacement):
    path_in_config = data.draw(st.sampled_from(saved["leaves"]))
    config = json.loads(json.dumps(saved["config"]))
    parent = config
    for key in path_in_config[:-1]:
        parent = parent[key]
    if replacement == "DELETE" and isinstance(parent, dict):
        del parent[path_in_config[-1]]
    else:
        parent[path_in_config[-1]] = replacement
    target = saved["folder"] / "edited.zip"
    with zipfile.ZipFile(target, "w") as archive:
        for name, content in saved["members"].items():
            archive.writestr(name, json.dumps(config) if name == "dec_airl.json" else content)
    try:
        load_trainer(target)
    except ValueError as error:
        assert str(target) in str(error), error


# ---------------------------------------------------------------------- sizes, tensors, optimizer states
#: examples of the default run and of the full run behind the ``slow`` marker, for each test below
HOSTILE_EXAMPLES, HOSTILE_FULL_EXAMPLES = 15, 200
#: seconds one hostile case may take (the files the hostile tester found hung or allocated for minutes)
CASE_SECONDS = 10


def _write(saved, config, tensor_edits=None):
    """The saved file with ``config`` as its JSON member and ``tensor_edits`` (member -> content) replacing members."""
    target = saved["folder"] / "hostile.zip"
    with zipfile.ZipFile(target, "w") as archive:
        for name, content in saved["members"].items():
            if name == "dec_airl.json":
                content = json.dumps(config)
            elif tensor_edits and name in tensor_edits:
                content = tensor_edits[name]
            archive.writestr(name, content)
    return target


def _refused(target, member=None):
    """Load ``target``: it must be a ValueError naming the file (and ``member``), within :data:`CASE_SECONDS`."""
    with time_limit(CASE_SECONDS), pytest.raises(ValueError) as info:
        load_trainer(target)
    assert str(target) in str(info.value), info.value
    assert member is None or repr(member) in str(info.value), info.value


# sizes: one above its bound, or a product of sizes within their bounds that is beyond its own
_WIDE = st.lists(st.integers(8192, limits.MAX_HIDDEN_SIZE), min_size=2, max_size=4)
_MANY_LAYERS = st.integers(limits.MAX_HIDDEN_LAYERS + 1, 5000).map(lambda n: [8] * n)
SIZES = st.one_of(
    st.tuples(st.just("generator.n_envs"), st.integers(limits.MAX_ENV_ENTRIES + 1, 10**15)),
    st.tuples(st.just("generator.hyperparameters.n_steps"), st.integers(limits.MAX_N_STEPS + 1, 10**15)),
    st.tuples(st.just("generator.hyperparameters.batch_size"), st.integers(limits.MAX_BATCH_SIZE + 1, 10**15)),
    st.tuples(st.just("demo_batch_size"), st.integers(limits.MAX_BATCH_SIZE + 1, 10**15)),
    st.tuples(st.just("bc_batch_size"), st.integers(limits.MAX_BATCH_SIZE + 1, 10**15)),
    st.tuples(st.just("rollout"), st.tuples(st.integers(2**11, limits.MAX_ENV_ENTRIES),
                                            st.integers(2**11, limits.MAX_N_STEPS))),
    st.tuples(st.just("generator.hyperparameters.policy_kwargs.net_arch"), st.one_of(_WIDE, _MANY_LAYERS)),
    st.tuples(st.just("reward_net.hid_sizes"), st.one_of(_WIDE, _MANY_LAYERS)),
    st.tuples(st.just("reward_net.potential_hid_sizes"), _WIDE),
    st.tuples(st.just("generator.observation_space.shape"), st.lists(st.integers(2**10, 2**40), min_size=2, max_size=4)),
    st.tuples(st.just("generator.action_space.nvec"), st.lists(st.integers(1, 10**12), min_size=2, max_size=3)
              .filter(lambda v: sum(v) > limits.MAX_ACTIONS)),
    st.tuples(st.just("layout.action_spaces.n"), st.integers(limits.MAX_ACTIONS + 1, 10**15)),
    st.tuples(st.just("layout.agents"), st.integers(limits.MAX_AGENTS + 1, 5000)),
)


def _with_size(config, field, value):
    config = json.loads(json.dumps(config))
    if field == "rollout":
        config["generator"]["n_envs"], config["generator"]["hyperparameters"]["n_steps"] = value
    elif field == "layout.action_spaces.n":
        config["layout"]["action_spaces"][0]["n"] = value
    elif field == "layout.agents":
        layout = config["layout"]
        layout["agents"] = [f"a{i}" for i in range(value)]
        layout["obs_spaces"] = [layout["obs_spaces"][0]] * value
        layout["action_spaces"] = [layout["action_spaces"][0]] * value
    else:
        *parents, last = field.split(".")
        node = config
        for key in parents:
            node = node[key]
        node[last] = value
    return config


def _check_size(saved, size):
    field, value = size
    if field == "rollout" and value[0] * value[1] <= limits.MAX_ROLLOUT_STEPS:
        return  # within the bound (the strategy draws few of them): nothing to refuse
    _refused(_write(saved, _with_size(saved["config"], field, value)), "dec_airl.json")


@_fuzz(HOSTILE_EXAMPLES)
@given(size=SIZES)
def test_a_size_beyond_its_bound_is_a_value_error(saved, size):
    _check_size(saved, size)


@pytest.mark.slow
@_fuzz(HOSTILE_FULL_EXAMPLES)
@given(size=SIZES)
def test_a_size_beyond_its_bound_is_a_value_error_full_budget(saved, size):
    _check_size(saved, size)


# tensors: another dtype, layout or strides, or values that are not finite
TENSOR_DTYPES = (th.complex64, th.complex128, th.float16, th.bfloat16, th.int8, th.int16, th.int32, th.int64,
                 th.uint8, th.bool)
TENSOR_EDITS = st.one_of(
    st.tuples(st.just("dtype"), st.sampled_from(TENSOR_DTYPES)),
    st.tuples(st.just("expand"), st.integers(2, 10**6)),
    st.tuples(st.just("transpose"), st.none()),
    st.tuples(st.just("step_slice"), st.integers(2, 3)),
    st.tuples(st.just("sparse"), st.none()),
    st.tuples(st.just("value"), st.sampled_from([float("nan"), float("inf"), -float("inf")])),
)


def _tensor_paths(saved):
    """(member, key path) of every tensor of at least 2 dimensions (weights, optimizer moments) in the members."""
    if "tensor_paths" not in saved:
        paths = []
        for member, data in saved["members"].items():
            if member.endswith(".pth"):
                content = th.load(io.BytesIO(data), weights_only=True)
                paths += [(member, p) for p, v in _tensor_items(content) if v.dim() == 2 and v.shape[0] > 1 < v.shape[1]]
        saved["tensor_paths"] = paths
    return saved["tensor_paths"]


def _tensor_items(value, prefix=()):
    if isinstance(value, th.Tensor):
        yield prefix, value
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _tensor_items(item, (*prefix, key))


def _edited_tensor(tensor, how, arg):
    if how == "dtype":
        return tensor.to(arg)
    if how == "expand":
        return tensor[:1, :1].expand(arg, arg)
    if how == "transpose":
        return tensor.t()
    if how == "step_slice":
        return tensor[::arg]
    if how == "sparse":
        return tensor.to_sparse()
    out = tensor.clone()
    out[0, 0] = arg
    return out


def _check_tensor(saved, data, edit):
    member, path = data.draw(st.sampled_from(_tensor_paths(saved)))
    content = th.load(io.BytesIO(saved["members"][member]), weights_only=True)
    node = content
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = _edited_tensor(node[path[-1]], *edit)
    buffer = io.BytesIO()
    th.save(content, buffer)
    _refused(_write(saved, saved["config"], {member: buffer.getvalue()}), member)


@_fuzz(HOSTILE_EXAMPLES)
@given(data=st.data(), edit=TENSOR_EDITS)
def test_a_tensor_of_another_dtype_layout_or_stride_is_a_value_error(saved, data, edit):
    _check_tensor(saved, data, edit)


@pytest.mark.slow
@_fuzz(HOSTILE_FULL_EXAMPLES)
@given(data=st.data(), edit=TENSOR_EDITS)
def test_a_tensor_of_another_dtype_layout_or_stride_is_a_value_error_full_budget(saved, data, edit):
    _check_tensor(saved, data, edit)


# optimizer states: each setting and each state entry replaced by a drawn value; the oracle says which are Adam's
_NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10), st.booleans(), st.none())
OPTIMIZER_EDITS = st.one_of(
    st.tuples(st.sampled_from(["lr", "eps", "weight_decay"]), _NUMBERS),
    st.tuples(st.just("betas"), st.one_of(st.tuples(_NUMBERS, _NUMBERS), _NUMBERS)),
    st.tuples(st.sampled_from(["maximize", "amsgrad", "capturable", "differentiable", "fused", "foreach"]), _NUMBERS),
    st.tuples(st.just("step"), st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(th.tensor), _NUMBERS)),
    st.tuples(st.just("exp_avg_sq_min"), st.floats(allow_nan=True, allow_infinity=True, width=32)),
)


def _number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _valid(key, value, generator):
    """Whether the package's Adam could have written ``value`` for ``key`` (the oracle)."""
    if key == "lr":
        return _number(value) and (generator or value >= 0) and value <= 10
    if key == "eps":
        return _number(value) and 1e-12 <= value <= 1
    if key == "weight_decay":
        return _number(value) and 0 <= value <= 1
    if key == "betas":
        return isinstance(value, tuple) and len(value) == 2 and all(_number(b) and 0 <= b < 1 for b in value)
    if key in ("maximize", "capturable", "differentiable"):
        return value is False
    if key == "amsgrad":  # True needs max_exp_avg_sq in every state: a state this file's optimizer never had
        return value is False
    if key == "fused":
        return value is None or value is False
    if key == "foreach":
        return value is None or isinstance(value, bool)
    if key == "step":
        number = float(value) if isinstance(value, th.Tensor) else value
        return _number(number) and number >= 0
    return math.isfinite(value) and value >= 0  # exp_avg_sq_min: the smallest second moment


def _check_optimizer(saved, data, edit):
    member, name = data.draw(st.sampled_from([("generator.pth", "policy.optimizer"), ("reward_net.pth", "disc_optimizer")]))
    key, value = edit
    content = th.load(io.BytesIO(saved["members"][member]), weights_only=True)
    state = content[name]
    entry = next(iter(state["state"].values()))
    if key == "step":
        entry["step"] = value
    elif key == "exp_avg_sq_min":
        entry["exp_avg_sq"] = entry["exp_avg_sq"].clone()
        entry["exp_avg_sq"].view(-1)[0] = value
    else:
        state["param_groups"][0][key] = value
    buffer = io.BytesIO()
    th.save(content, buffer)
    target = _write(saved, saved["config"], {member: buffer.getvalue()})
    if _valid(key, value, name == "policy.optimizer"):
        with time_limit(CASE_SECONDS):
            load_trainer(target)
    else:
        _refused(target, member)


@_fuzz(HOSTILE_EXAMPLES)
@given(data=st.data(), edit=OPTIMIZER_EDITS)
def test_an_optimizer_state_the_package_never_writes_is_a_value_error(saved, data, edit):
    _check_optimizer(saved, data, edit)


@pytest.mark.slow
@_fuzz(HOSTILE_FULL_EXAMPLES)
@given(data=st.data(), edit=OPTIMIZER_EDITS)
def test_an_optimizer_state_the_package_never_writes_is_a_value_error_full_budget(saved, data, edit):
    _check_optimizer(saved, data, edit)
