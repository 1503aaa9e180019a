"""The checks of a model file's tensor members (read with ``torch.load(weights_only=True)``), before anything reads
a value of them."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

from sb3_decairl.persistence.specs import _shown

# The tensor members (read with torch.load(weights_only=True), so only tensors and plain containers) are checked here
# too, by archive.read_tensor_member, before anything reads a value of them: every tensor dense, contiguous (no zero
# strides: an expanded view of a few bytes would make every later operation allocate its full size), of the dtype
# the package writes (floats: float32 or float64; the generator's random state: uint8), finite; variances, counts
# and Adam's second moments >= 0; an optimizer's state as the package's Adam writes it. The shapes are the model's
# business: load_state_dict compares them (and archive.load_optimizer_state an optimizer's moments with its
# parameters).

#: the dtypes of the floating tensors of a model file: weights, buffers, statistics, optimizer moments
TENSOR_FLOAT_DTYPES = ("float32", "float64")
#: tensors of another dtype a file holds, by where they are in their member: the generator's torch random state
BYTE_TENSORS = ("['torch_rng_state']",)
#: keys of the state dicts and optimizer states whose tensors are variances, counts or second moments: never below 0
NON_NEGATIVE_TENSORS = ("obs_var", "running_var", "var", "count", "exp_avg_sq", "max_exp_avg_sq")
#: Adam's state of a parameter, as torch writes it
ADAM_STATE_KEYS = ("step", "exp_avg", "exp_avg_sq", "max_exp_avg_sq")
#: flags of Adam's parameter groups and the values the package's Adam has (its defaults): any other value changes
#: what a step does (``maximize`` climbs the loss, ``capturable``/``fused`` need a GPU, ``differentiable`` keeps graphs)
ADAM_FLAGS: dict[str, tuple[Any, ...]] = {
    "amsgrad": (False, True), "maximize": (False,), "foreach": (None, False, True), "capturable": (False,),
    "differentiable": (False,), "fused": (None, False), "decoupled_weight_decay": (False,),
}


def _tensor_problem(tensor: Any, where: str, any_device: bool = False) -> str | None:
    """What is wrong with one tensor of a member, or ``None`` (``any_device``: a tensor about to be saved, on any
    device: ``torch.load`` maps it to the CPU)."""
    import torch as th

    if tensor.layout is not th.strided or getattr(tensor, "is_nested", False) or \
            (tensor.device.type != "cpu" and not (any_device and tensor.device.type != "meta")):
        return f"is a {tensor.layout} tensor on {tensor.device}; a file this package writes holds dense CPU tensors"
    # (an empty tensor's strides mean nothing: torch gives (0, 0) to an empty array of shape (0, d))
    if tensor.numel() > 0 and any(stride == 0 for size, stride in zip(tensor.shape, tensor.stride()) if size > 1):
        return (f"is a view with zero strides {tuple(tensor.stride())} (an expanded tensor of shape "
                f"{tuple(tensor.shape)}); a file this package writes holds contiguous tensors")
    if not tensor.is_contiguous():
        return f"is not contiguous (strides {tuple(tensor.stride())}); a file this package writes holds contiguous tensors"
    dtype = str(tensor.dtype).removeprefix("torch.")
    if where in BYTE_TENSORS:
        if dtype != "uint8" or tensor.dim() != 1:
            return f"must be a 1-d uint8 tensor (a torch random state), got {dtype} of shape {tuple(tensor.shape)}"
        return None
    if dtype not in TENSOR_FLOAT_DTYPES:
        return (f"has dtype {dtype}; the model's floats are {' or '.join(TENSOR_FLOAT_DTYPES)} (refused, not "
                "converted)")
    if not bool(th.isfinite(tensor).all()):
        return "holds non-finite values (NaN or inf); a file this package writes never does"
    # the key's last part: a state dict names a module's buffer "base.obs_norm.running_var"
    name = where[where.rfind("[") + 1:-1].strip("'\"").rsplit(".", 1)[-1] if where.endswith("]") else ""
    if name in NON_NEGATIVE_TENSORS and bool((tensor < 0).any()):
        return f"holds a negative value ({float(tensor.min()):g}) where a variance or count is never below 0"
    return None


#: bounds of Adam's numeric settings in a file: wider than any a user sets through ``optimizer_kwargs`` (SB3's
#: defaults: eps 1e-8 or 1e-5, no weight decay), narrow enough that a step cannot freeze (eps 1e30), shrink the weights
#: to nothing (weight_decay 1e38) or overflow (lr 1e30)
ADAM_EPS_RANGE = (1e-12, 1.0)
ADAM_MAX_WEIGHT_DECAY = 1.0
ADAM_MAX_LR = 10.0


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _adam_problems(state: dict[str, Any], where: str, lr_minimum: float | None) -> Iterator[tuple[str, str]]:
    """(where, what is wrong) for each field of an optimizer state dict that the package's Adam would not write."""
    import torch as th

    groups = state["param_groups"]
    if not isinstance(groups, list) or not groups or not isinstance(state["state"], dict):
        yield where, "must be an optimizer state: a 'state' dict and a non-empty 'param_groups' list"
        return
    owned: set[Any] = set()
    amsgrad_params: dict[Any, bool] = {}
    for g, group in enumerate(groups):
        at = f"{where}['param_groups'][{g}]"
        if not isinstance(group, dict):
            yield at, "must be a dict (an Adam parameter group)"
            continue
        for key in ("params", "lr", "betas", "eps"):
            if key not in group:
                yield f"{at}[{key!r}]", "is missing (Adam's parameter groups have it)"
        params = group.get("params", [])
        if not isinstance(params, list) or not all(isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in params) \
                or len(set(params)) != len(params) or owned & set(params):
            yield f"{at}['params']", "must be a list of distinct parameter indices (ints >= 0)"
        else:
            owned |= set(params)
            amsgrad_params.update({i: group.get("amsgrad") is True for i in params})
        for key, value in group.items():
            field = f"{at}[{key!r}]"
            if key == "lr":
                low = lr_minimum
                if not _number(value) or (low is not None and value < low) or value > ADAM_MAX_LR:
                    yield field, (f"must be a finite number{'' if low is None else f' >= {low:g}'} and <= "
                                  f"{ADAM_MAX_LR:g}, got {_shown(value)}")
            elif key == "eps":
                if not _number(value) or not ADAM_EPS_RANGE[0] <= value <= ADAM_EPS_RANGE[1]:
                    yield field, (f"must be a finite number in [{ADAM_EPS_RANGE[0]:g}, {ADAM_EPS_RANGE[1]:g}], got "
                                  f"{_shown(value)}")
            elif key == "weight_decay":
                if not _number(value) or not 0 <= value <= ADAM_MAX_WEIGHT_DECAY:
                    yield field, f"must be a finite number in [0, {ADAM_MAX_WEIGHT_DECAY:g}], got {_shown(value)}"
            elif key == "betas":
                if not isinstance(value, (list, tuple)) or len(value) != 2 or \
                        not all(_number(b) and 0 <= b < 1 for b in value):
                    yield field, f"must be two finite numbers in [0, 1), got {_shown(value)}"
            elif key in ADAM_FLAGS:
                if not any(value is allowed for allowed in ADAM_FLAGS[key]):
                    yield field, f"must be one of {list(ADAM_FLAGS[key])} (Adam as this package builds it), got {_shown(value)}"
            elif key != "params" and value is not None and value is not False:
                yield field, f"is not a setting of the package's Adam (got {_shown(value)})"
    for index, entry in state["state"].items():
        at = f"{where}['state'][{index!r}]"
        if index not in owned:
            yield at, "is the state of a parameter no parameter group has"
            continue
        if not isinstance(entry, dict) or any(key not in entry for key in ("step", "exp_avg", "exp_avg_sq")) \
                or any(key not in ADAM_STATE_KEYS for key in entry):
            yield at, f"must be Adam's state of a parameter: the keys {list(ADAM_STATE_KEYS[:3])} (and max_exp_avg_sq)"
            continue
        step = entry["step"]
        if isinstance(step, th.Tensor):
            step = float(step) if step.numel() == 1 and step.dtype.is_floating_point else None
        if not _number(step) or step < 0:
            yield f"{at}['step']", f"must be a finite number >= 0, got {_shown(entry['step'])}"
        if amsgrad_params.get(index, False) and "max_exp_avg_sq" not in entry:
            yield at, "has no max_exp_avg_sq, which Adam with amsgrad=True reads at its next step"
            continue
        moments = [entry[key] for key in ("exp_avg", "exp_avg_sq", "max_exp_avg_sq") if key in entry]
        if not all(isinstance(m, th.Tensor) for m in moments) or len({tuple(m.shape) for m in moments}) != 1:
            yield at, "must hold moments exp_avg and exp_avg_sq: tensors of one shape"


#: where a generator's optimizer state is in its member: SB3 sets its learning rate from the generator's schedule
#: (checked by the JSON schema) before every update, so the one saved is only required to be finite. It can be below
#: 0: a linear schedule evaluated once training ran past its planned total (the committed ``feeding_co_gail.zip``
#: holds -1.2e-06); the discriminators' optimizers, whose saved rate is the one they step with, need it >= 0
GENERATOR_OPTIMIZER = "['policy.optimizer']"


def check_model_tensors(content: Any, path: str, member: str, any_device: bool = False) -> None:
    """Refuse a tensor member whose tensors or optimizer states are not what the package writes (see the comment
    above :data:`TENSOR_FLOAT_DTYPES`), naming the file, the member and where in it; called by
    :func:`~sb3_decairl.persistence.archive.read_tensor_member` before anything reads a value of the member.

    :param content: what ``torch.load(weights_only=True)`` read
    :param path: the file, for the messages
    :param member: the member, for the messages
    :param any_device: tensors on any device pass (the tensors ``save`` is about to write)
    :raises ValueError: naming ``path``, ``member`` and the key path of the first problem
    """
    import torch as th

    todo: list[tuple[Any, str]] = [(content, "")]
    while todo:
        value, where = todo.pop()
        problem: tuple[str, str] | None = None
        if isinstance(value, th.Tensor):
            what = _tensor_problem(value, where, any_device)
            problem = None if what is None else (where, what)
        elif isinstance(value, dict):
            if set(value) == {"state", "param_groups"}:
                lr_minimum = None if where == GENERATOR_OPTIMIZER else 0.0
                problem = next(_adam_problems(value, where, lr_minimum), None)
            todo.extend((item, f"{where}[{key!r}]") for key, item in reversed(list(value.items())))
        elif isinstance(value, (list, tuple)):
            todo.extend((item, f"{where}[{i}]") for i, item in reversed(list(enumerate(value))))
        elif isinstance(value, float) and not math.isfinite(value):
            problem = (where, f"is {value}; a file this package writes holds finite numbers")
        if problem is not None:
            at, what = problem
            raise ValueError(f"{path!r}: member {member!r}: {at or 'its tensor'} {what}")


def check_state_dicts(content: Any, path: str, member: str, keys: tuple[str, ...], exact: bool = False) -> None:
    """Refuse a tensor member that is not a dict holding ``keys`` (``exact``: those keys only), each a module's state
    dict (names -> tensors) or, for a key ending in ``optimizer``, an optimizer's state dict (``state`` and
    ``param_groups``), naming the file, the member and the key; so that a member of another shape is refused here,
    not by whatever first reads it (with a message naming neither).

    :param content: the member as :func:`~sb3_decairl.persistence.archive.read_tensor_member` read it
    :param path: the file, for the messages
    :param member: the member, for the messages
    :param keys: the keys ``save`` writes
    :param exact: refuse other keys too
    """
    import torch as th

    found = sorted(map(str, content)) if isinstance(content, dict) else type(content).__name__
    if not isinstance(content, dict) or any(key not in content for key in keys) or (exact and set(content) != set(keys)):
        raise ValueError(f"{path!r}: member {member!r} must be a dict with the keys {list(keys)}"
                         f"{' only' if exact else ''} (as save writes it), got {found}")
    for key in keys:
        value = content[key]
        if key.endswith("optimizer"):
            if not isinstance(value, dict) or set(value) != {"state", "param_groups"}:
                raise ValueError(f"{path!r}: member {member!r}: [{key!r}] must be an optimizer's state dict (the keys "
                                 f"'state' and 'param_groups'), got "
                                 f"{sorted(map(str, value)) if isinstance(value, dict) else type(value).__name__}")
        elif not isinstance(value, dict) or not all(isinstance(k, str) and isinstance(t, th.Tensor)
                                                    for k, t in value.items()):
            raise ValueError(f"{path!r}: member {member!r}: [{key!r}] must be a module's state dict (names -> "
                             f"tensors), got {type(value).__name__}")
