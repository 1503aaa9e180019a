"""What the JSON member of each model file the package writes may hold: one schema per file format, checked when the
member is read, before anything is built from it.

:func:`~sb3_decairl.common.model_io.read_json_member` (hence every trainer's ``load`` through
:func:`~sb3_decairl.common.model_io.read_model_file`, and ``LocalPolicy.load``) calls :func:`check_model_config`
on each settings object whose ``format`` names one of :data:`SCHEMAS` (which format each algorithm writes, and
with which schema, is the algorithm registry's, :mod:`sb3_decairl.registry`, which registers them here with
:func:`register_schema`: this module imports nothing above ``common/``). Every field gets its type and range checked
(``num_timesteps`` an int >= 0, ``bc_done`` a real bool, a learning rate a finite number >= 0, a seed an int or
null, hidden sizes lists of positive ints, activations and ``gen_reward`` from the short lists the package
writes, classes only from the table of :func:`~sb3_decairl.common.model_io.allowed_class_names`), and top-level
keys the format never holds are refused. A failure is a ``ValueError`` naming the file, the member and the field::

    'm.zip': member 'dec_airl.json': field 'generator.counters.num_timesteps' must be an int >= 0, got -1000

Fields that files of earlier versions lack and the loaders default (``config.get("x", default)``) are optional.
Parts that a reader of their own already checks field by field (the agent layout: ``AgentLayout.from_dict``; the
random states: numpy's and Python's ``setstate``) are only required to have the right shape here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

from sb3_decairl.common.bc_row_weights import BC_STATE_WEIGHTS
from sb3_decairl.common.limits import (
    MAX_ACTIONS,
    MAX_AGENTS,
    MAX_BATCH_SIZE,
    MAX_ENV_ENTRIES,
    MAX_ENVS,
    MAX_HIDDEN_LAYERS,
    MAX_HIDDEN_SIZE,
    MAX_N_STEPS,
    MAX_NET_PARAMETERS,
    MAX_OBS_DIM,
    MAX_ROLLOUT_STEPS,
    MAX_ROLLOUT_VALUES,
    MAX_SPACE_DIMS,
    mlp_parameters,
)

#: activation names the reward nets and discriminators write (``reward_nets.activation_name``)
REWARD_NET_ACTIVATIONS = ("relu", "tanh", "elu", "leaky_relu", "silu")
#: generator rewards DecAIRL and SuperSuitPPO write (``dec_airl.airl.GEN_REWARDS``)
GEN_REWARDS = ("airl", "softplus", "shaped")
#: what a DecActorCriticPolicy's actors read (``dec_ppo.policies.ACTOR_OBS_CHOICES``)
ACTOR_OBS = ("local", "global")
#: seeds as numpy and SB3's ``set_random_seed`` take them
MAX_SEED = 2**32 - 1
# The nets are built (and their weights initialised) and the rollout buffer allocated before the tensors are compared
# with them, so every size that decides how much memory they take has an upper bound here, from
# :mod:`sb3_decairl.common.limits` (MAX_HIDDEN_SIZE, the widest hidden layer, is imported from there and kept
# under its name here): a hand-edited width of 10**6 or n_envs of 10**9 is refused before anything is allocated.


class _Invalid(Exception):
    """A field that does not have its schema's type or range (turned into the ``ValueError`` naming the file)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(field, message)
        self.field = field
        self.message = message


def _shown(value: Any) -> str:
    """``value`` for a message, cut short (a hand-edited file can hold a huge list where a number belongs)."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _join(field: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{field}[{key}]"
    return f"{field}.{key}" if field else key


class Spec:
    """A field's type and range: :meth:`check` raises :class:`_Invalid` naming the field when ``value`` breaks it.

    :param expected: what the field must be, as the message says it (``"an int >= 0"``)
    """

    expected = "a value"

    def check(self, value: Any, field: str) -> None:
        """Refuse ``value`` unless it fits.

        :param value: the JSON value
        :param field: its dotted name in the member
        """
        if not self.accepts(value):
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` fits (specs with fields of their own override :meth:`check` instead)."""
        return True


def _range_text(minimum: float | None, maximum: float | None, strict: bool = False) -> str:
    def shown(bound: float) -> str:
        return str(bound) if isinstance(bound, int) else f"{bound:g}"

    if minimum is not None and maximum is not None:
        return f" in {'(' if strict else '['}{shown(minimum)}, {shown(maximum)}]"
    if minimum is not None:
        return f" {'>' if strict else '>='} {shown(minimum)}"
    if maximum is not None:
        return f" <= {shown(maximum)}"
    return ""


class Int(Spec):
    """An int (not a bool, not ``6.0``) in ``[minimum, maximum]``.

    :param minimum: the smallest value (``None``: no bound)
    :param maximum: the largest value (``None``: no bound)
    """

    def __init__(self, minimum: int | None = None, maximum: int | None = None) -> None:
        self.minimum, self.maximum = minimum, maximum
        self.expected = "an int" + _range_text(minimum, maximum)

    def accepts(self, value: Any) -> bool:
        return (isinstance(value, int) and not isinstance(value, bool)
                and (self.minimum is None or value >= self.minimum) and (self.maximum is None or value <= self.maximum))


class Real(Spec):
    """A finite number (an int or a float, not a bool) in ``[minimum, maximum]``.

    :param minimum: the smallest value (``None``: no bound)
    :param maximum: the largest value (``None``: no bound)
    :param strict: the minimum itself is refused (``> minimum``)
    :param allow_inf: ``+inf`` (written as ``{"__float__": "inf"}``) is accepted too, where it means "no limit"
    """

    def __init__(self, minimum: float | None = None, maximum: float | None = None, strict: bool = False,
                 allow_inf: bool = False) -> None:
        self.minimum, self.maximum, self.strict, self.allow_inf = minimum, maximum, strict, allow_inf
        self.expected = "a finite number" + _range_text(minimum, maximum, strict) + (" or inf" if allow_inf else "")

    def accepts(self, value: Any) -> bool:
        if self.allow_inf and value == {"__float__": "inf"}:
            return True
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        try:
            number = float(value)
        except OverflowError:  # an int too large for a float
            return False
        if not math.isfinite(number):
            return False
        if self.minimum is not None and (number <= self.minimum if self.strict else number < self.minimum):
            return False
        return self.maximum is None or number <= self.maximum


class Bool(Spec):
    """``true`` or ``false`` (the string ``"no"`` or the number ``0`` are refused, not read as truth values)."""

    expected = "true or false"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, bool)


class Text(Spec):
    """A non-empty string, one of ``choices`` when given.

    :param choices: the allowed strings (``None``: any non-empty string)
    """

    def __init__(self, choices: Sequence[str] | None = None) -> None:
        self.choices = None if choices is None else tuple(choices)
        self.expected = "a non-empty string" if choices is None else f"one of {list(self.choices)}"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, str) and bool(value) and (self.choices is None or value in self.choices)


class Nullable(Spec):
    """``null`` or what ``inner`` accepts.

    :param inner: the spec of a value that is not null
    """

    def __init__(self, inner: Spec) -> None:
        self.inner = inner
        self.expected = f"null or {inner.expected}"

    def check(self, value: Any, field: str) -> None:
        if value is None:
            return
        try:
            self.inner.check(value, field)
        except _Invalid as invalid:
            if invalid.field != field:  # a field inside the value: its own message names it
                raise
            message = invalid.message  # the inner spec's own words (a class list, a range), null added
            raise _Invalid(field, "must be null or " + message[len("must "):].removeprefix("be ")
                           if message.startswith("must ") else message) from None


class ListOf(Spec):
    """A list of ``item``, of ``min_len`` to ``max_len`` entries.

    :param item: the spec of each entry
    :param min_len: the fewest entries
    :param max_len: the most entries (``None``: no bound)
    """

    def __init__(self, item: Spec, min_len: int = 0, max_len: int | None = None) -> None:
        self.item, self.min_len, self.max_len = item, min_len, max_len
        count = f"{min_len}" if max_len == min_len else f"{min_len} or more" if max_len is None else f"{min_len} to {max_len}"
        self.expected = f"a list of {count} entries, each {item.expected}"

    def check(self, value: Any, field: str) -> None:
        if not isinstance(value, list) or len(value) < self.min_len or (self.max_len is not None and len(value) > self.max_len):
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")
        for index, item in enumerate(value):
            self.item.check(item, _join(field, index))


class RealArray(Spec):
    """A number, or a list of them nested to any depth (a ``Box`` bound): finite, or infinite where ``allow_inf``.

    :param allow_inf: ``-inf`` and ``inf`` accepted (unbounded ``Box`` dimensions)
    """

    def __init__(self, allow_inf: bool = False) -> None:
        self.allow_inf = allow_inf
        self.expected = "numbers" + ("" if allow_inf else " (finite)") + " or lists of them"

    def check(self, value: Any, field: str) -> None:
        # iterative, so that a list nested ten thousand deep is refused without a RecursionError
        stack = [value]
        while stack:
            item = stack.pop()
            if isinstance(item, list):
                stack.extend(item)
            elif not self._number(item):
                raise _Invalid(field, f"must be {self.expected}, got {_shown(item)}")

    def _number(self, item: Any) -> bool:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            return False
        try:
            number = float(item)
        except OverflowError:  # an int too large for a float
            return False
        return not math.isnan(number) and (self.allow_inf or math.isfinite(number))


class Object(Spec):
    """An object with string keys, each value ``value`` (any JSON value when ``None``).

    :param value: the spec of each value
    """

    def __init__(self, value: Spec | None = None) -> None:
        self.value = value
        self.expected = "an object" + ("" if value is None else f" of {value.expected}")

    def check(self, value: Any, field: str) -> None:
        if not isinstance(value, dict):
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")
        if self.value is not None:
            for key, item in value.items():
                self.value.check(item, _join(field, key))


class Record(Spec):
    """An object with the keys ``required``, any of ``optional``, and no others unless ``extra``.

    :param required: key -> spec, keys that must be there
    :param optional: key -> spec, keys that may be missing (files of earlier versions, defaults in the loaders)
    :param extra: other keys accepted as they are (checked by whatever reads them)
    """

    def __init__(self, required: Mapping[str, Spec], optional: Mapping[str, Spec] | None = None, extra: bool = False) -> None:
        self.required, self.optional, self.extra = dict(required), dict(optional or {}), extra
        self.expected = f"an object with the keys {sorted(self.required)}"

    def check(self, value: Any, field: str) -> None:
        if not isinstance(value, dict):
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")
        missing = [key for key in self.required if key not in value]
        if missing:
            raise _Invalid(_join(field, missing[0]), "is missing (every file of this format has it)")
        unknown = sorted(str(key) for key in value if key not in self.required and key not in self.optional)
        if unknown and not self.extra:
            raise _Invalid(field, f"has key(s) {unknown} that this format never holds (allowed: "
                                  f"{sorted({*self.required, *self.optional})})")
        for key, spec in {**self.required, **self.optional}.items():
            if key in value:
                spec.check(value[key], _join(field, key))


class OneOf(Spec):
    """What one of ``options`` accepts (the first whose check passes).

    :param options: the specs tried in turn
    :param expected: what the field must be, for the message
    """

    def __init__(self, *options: Spec, expected: str) -> None:
        self.options = options
        self.expected = expected

    def check(self, value: Any, field: str) -> None:
        for option in self.options:
            try:
                option.check(value, field)
                return
            except _Invalid:
                continue
        raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")


class Wrapped(Spec):
    """``{"<key>": inner}``, the form :func:`~sb3_decairl.common.model_io.value_to_json` gives tuples, layouts, ...

    :param key: the one key (``"__tuple__"``, ``"__agent_layout__"``, ``"__schedule__"``)
    :param inner: the spec of its value
    """

    def __init__(self, key: str, inner: Spec) -> None:
        self.key, self.inner = key, inner
        self.expected = f"{{{key!r}: {inner.expected}}}"

    def check(self, value: Any, field: str) -> None:
        if not isinstance(value, dict) or set(value) != {self.key}:
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")
        self.inner.check(value[self.key], field)


class ClassName(Spec):
    """``{"__class__": name}`` naming a class of ``role`` (see :func:`~sb3_decairl.common.model_io.allowed_class_names`):
    the name, or an earlier name of it in ``CLASS_NAME_ALIASES``, must be in the role's list.

    :param role: ``"activation"``, ``"optimizer"``, ``"features_extractor"``, ``"policy"`` or ``"rollout_buffer"``
    """

    def __init__(self, role: str) -> None:
        self.role = role
        self.expected = f'{{"__class__": <a {role} class name>}}'

    def check(self, value: Any, field: str) -> None:
        from sb3_decairl.common.model_io import CLASS_NAME_ALIASES, allowed_class_names

        allowed = allowed_class_names(self.role)
        name = value.get("__class__") if isinstance(value, dict) and set(value) == {"__class__"} else None
        stable = CLASS_NAME_ALIASES.get(name, name) if isinstance(name, str) else None
        if stable not in allowed:
            raise _Invalid(field, f'must be {{"__class__": name}} with name one of the {self.role} classes {allowed}, '
                                  f"got {_shown(value)}")


def _hidden_sizes() -> ListOf:
    return ListOf(Int(1, MAX_HIDDEN_SIZE), max_len=MAX_HIDDEN_LAYERS)


def _schedule(minimum: float | None) -> Spec:
    """A learning-rate or clip-range value: a number, or a sampled schedule (``model_io.schedule_to_json``)."""
    number = Real(minimum)
    return OneOf(number, Wrapped("__schedule__", ListOf(number, min_len=2)),
                 expected=f"{number.expected}, or {{'__schedule__': [2 or more such numbers]}}")


SEED = Nullable(Int(0, MAX_SEED))
LAYOUT = Object()  # every field is checked by AgentLayout.from_dict, which names it
LAYOUT_VALUE = Wrapped("__agent_layout__", LAYOUT)
_NET_ARCH = OneOf(_hidden_sizes(), Record({}, {"pi": _hidden_sizes(), "vf": _hidden_sizes()}),
                  expected=f"a list of at most {MAX_HIDDEN_LAYERS} ints in [1, {MAX_HIDDEN_SIZE}] or "
                           "{'pi': [...], 'vf': [...]} of them")
_OPTIMIZER_KWARGS = Object(OneOf(Real(), Bool(), Wrapped("__tuple__", ListOf(Real())), Nullable(Bool()),
                                   expected="a finite number, true/false, null or a tuple of finite numbers"))
SPACE = OneOf(
    Record({"type": Text(("Box",)), "low": RealArray(allow_inf=True), "high": RealArray(allow_inf=True),
            "shape": ListOf(Int(0, MAX_OBS_DIM), max_len=MAX_SPACE_DIMS), "dtype": Text()}),
    Record({"type": Text(("Discrete",)), "n": Int(1, MAX_ACTIONS)}, {"start": Int()}),
    Record({"type": Text(("MultiDiscrete",)), "nvec": ListOf(Int(1, MAX_ACTIONS), min_len=1, max_len=MAX_ACTIONS)}),
    expected="a Box, Discrete or MultiDiscrete space as model_io.space_to_json writes it",
)

#: ``policy_kwargs`` keys of SB3's ActorCriticPolicy and the package's policies; others go to the policy class, whose
#: constructor refuses what it does not take
POLICY_KWARGS = Nullable(Record({}, {
    "net_arch": _NET_ARCH,
    "activation_fn": ClassName("activation"),
    "ortho_init": Bool(),
    "use_sde": Bool(),
    "log_std_init": Real(),
    "full_std": Bool(),
    "use_expln": Bool(),
    "squash_output": Bool(),
    "features_extractor_class": ClassName("features_extractor"),
    "features_extractor_kwargs": Nullable(Object()),
    "share_features_extractor": Bool(),
    "normalize_images": Bool(),
    "optimizer_class": ClassName("optimizer"),
    "optimizer_kwargs": Nullable(_OPTIMIZER_KWARGS),
    "agent_layout": LAYOUT_VALUE,
    "actor_obs": Text(ACTOR_OBS),
    "share_parameters": Bool(),
    "group_actors": Nullable(Bool()),
    "latent": Object(),  # CoGAILPolicy: LatentCodeLayout.from_dict reads it
    "recognition_hidden": Int(1, MAX_HIDDEN_SIZE),
}, extra=True))


def generator_spec(learning_rate: Spec | None = None) -> Record:
    """A DecPPO (or SB3 PPO) as ``json_state.dec_ppo_to_json`` writes it.

    :param learning_rate: the spec of ``hyperparameters.learning_rate`` (default: a finite number >= 0 or a schedule)
    """
    hyperparameters = Record({}, {
        "learning_rate": learning_rate or _schedule(0.0),
        "n_steps": Int(1, MAX_N_STEPS),
        "batch_size": Int(1, MAX_BATCH_SIZE),
        "n_epochs": Int(1),
        "gamma": Real(0.0, 1.0),
        "gae_lambda": Real(0.0, 1.0),
        "clip_range": _schedule(0.0),
        "clip_range_vf": Nullable(_schedule(0.0)),
        "normalize_advantage": Bool(),
        "ent_coef": Real(),
        "vf_coef": Real(0.0),
        "max_grad_norm": Real(0.0, allow_inf=True),
        "use_sde": Bool(),
        "sde_sample_freq": Int(-1),
        "rollout_buffer_class": Nullable(ClassName("rollout_buffer")),
        "rollout_buffer_kwargs": Nullable(Object()),
        "target_kl": Nullable(Real(0.0, strict=True)),
        "stats_window_size": Int(1),
        "tensorboard_log": Nullable(Text()),
        "policy_kwargs": POLICY_KWARGS,
        "verbose": Int(0, 2),
        "seed": SEED,
    }, extra=True)  # others are refused by dec_ppo_from_json, which knows this SB3's PPO arguments
    return Record(
        {
            "policy_class": ClassName("policy"),
            "hyperparameters": hyperparameters,
            "observation_space": SPACE,
            "action_space": SPACE,
            "n_envs": Int(1, MAX_ENV_ENTRIES),
            "counters": Record({
                "num_timesteps": Int(0),
                "_total_timesteps": Int(0),
                "_num_timesteps_at_start": Int(0),
                "_n_updates": Int(0),
                "_episode_num": Int(0),
                # below 0 once training ran past its planned total (the committed models have -0.001)
                "_current_progress_remaining": Real(),
            }),
        },
        {"ep_info_buffer": ListOf(Record({}, {"r": Real(), "l": Real(0.0), "t": Real(0.0)}))},
    )


def _reward_net_spec() -> Record:
    return Record({
        "hid_sizes": _hidden_sizes(),
        "potential_hid_sizes": Nullable(_hidden_sizes()),
        "activation": Text(REWARD_NET_ACTIVATIONS),
        "normalize_input": Bool(),
        "gamma": Real(0.0, 1.0),
    })


_OBS_NORMALIZATION = Nullable(Record({
    "mean": ListOf(Real()), "var": ListOf(Real(0.0)), "count": Real(0.0), "clip_obs": Real(0.0, strict=True),
    "epsilon": Real(0.0, strict=True), "training": Bool(),
}))
_LEARNING_RATE = Real(0.0)

DEC_AIRL = Record(
    {
        "format": Text(),
        "demo_batch_size": Int(1, MAX_BATCH_SIZE),
        "n_disc_updates_per_round": Int(0),  # BC has none
        "disc_lr": _LEARNING_RATE,
        "gen_reward": Text(GEN_REWARDS),
        "seed": SEED,
        "reward_net": _reward_net_spec(),
        "layout": LAYOUT,
        "generator": generator_spec(),
        # numpy's and Python's setstate check the states themselves
        "random_state": Record({"demo_sampling": Object(), "numpy_global": ListOf(Spec()), "python_global": ListOf(Spec())}),
    },
    {
        # a trainer class of the DecAIRL family (the loaders compare it with their own class's name)
        "algorithm": Text(),
        "bc_epochs": Int(0),
        "bc_batch_size": Int(1, MAX_BATCH_SIZE),
        "bc_lr": _LEARNING_RATE,
        "bc_done": Bool(),
        "bc_coef": Real(0.0),
        "bc_balance_states": Bool(),  # the earlier form of bc_state_weights
        "bc_state_weights": Text(BC_STATE_WEIGHTS),
        "freeze_obs_stats": Bool(),
        "normalize_gen_reward": Bool(),
        "gen_reward_stats": Nullable(Record({"mean": Real(), "var": Real(0.0), "count": Real(0.0)})),
        "actor_warmup_steps": Int(0),
        "warmup_learning_rate": Nullable(_LEARNING_RATE),
        "uniform_negatives": Real(0.0, 1.0),
        "obs_normalization": _OBS_NORMALIZATION,
    },
)

#: DecGAIL's file (``sb3_decairl.DecGAIL/1``): DecAIRL's settings, every field of them written (a format of its own has no
#: earlier files), with the GAIL discriminator in place of the shaped reward net, its gradient penalty, and the GAIL
#: generator reward
DEC_GAIL = Record({
    **DEC_AIRL.required,
    **{key: spec for key, spec in DEC_AIRL.optional.items() if key != "bc_balance_states"},
    "gen_reward": Text(("softplus",)),
    "reward_net": Record({"hid_sizes": _hidden_sizes(), "activation": Text(REWARD_NET_ACTIVATIONS),
                          "normalize_input": Bool()}),
    "grad_penalty": Real(0.0),
})

CO_GAIL = Record(
    {
        "format": Text(),
        "latent": Record({"layout": LAYOUT, "code_size": Int(1, MAX_OBS_DIM), "code_agent": Text()}),
        "discriminator": Record({"hid_sizes": _hidden_sizes(), "activation": Text(REWARD_NET_ACTIVATIONS),
                                 "normalize_input": Bool()}),
        "demo_batch_size": Int(1, MAX_BATCH_SIZE),
        "disc_epochs": Int(0),
        "disc_warmup_rounds": Int(0),
        "disc_warmup_epochs": Int(0),
        "disc_lr": _LEARNING_RATE,
        "grad_penalty": Real(0.0),
        "seed": SEED,
        "bc_epochs": Int(0),
        "bc_batch_size": Int(1, MAX_BATCH_SIZE),
        "bc_lr": _LEARNING_RATE,
        "bc_done": Bool(),
        "n_rounds": Int(0),
        # the learning rate is checked by check_co_gail_learning_rate, which knows learning_rate_decay_from
        "generator": generator_spec(learning_rate=OneOf(Real(), Wrapped("__schedule__", ListOf(Real(0.0), min_len=2)),
                                                        expected="a finite number or a schedule")),
        "code_coef": Real(0.0),
        "inv_coef": Real(0.0),
    },
    {"learning_rate_decay_from": Nullable(_LEARNING_RATE)},  # files written before schedules were saved as such
)

BC = Record(
    {"format": Text(), "seed": SEED, "layout": LAYOUT, "generator": generator_spec()},
    {
        "algorithm": Text(),
        "bc_batch_size": Int(1, MAX_BATCH_SIZE),
        "bc_lr": _LEARNING_RATE,
        "bc_done": Bool(),
        "obs_normalization": _OBS_NORMALIZATION,
    },
)

SUPERSUIT_PPO = Record(
    {
        "format": Text(),
        "demo_batch_size": Int(1, MAX_BATCH_SIZE),
        "n_disc_updates_per_round": Int(0),
        "disc_lr": _LEARNING_RATE,
        "gen_reward": Text(GEN_REWARDS),
        "reward_hid_sizes": _hidden_sizes(),
        "seed": SEED,
        "layout": LAYOUT,
        "ppo": generator_spec(),
    },
    {
        # looked up in gymnasium's registry by supersuit_ppo._registered_env_id, which refuses anything else by name
        "env_id": Spec(),
        # the joint env copies: n_envs, named n_copies in files written before the rename (one of them, see
        # check_env_copies)
        "n_envs": Int(1, MAX_ENVS),
        "n_copies": Int(1, MAX_ENVS),
    },
)


def _local_policy_activations() -> tuple[str, ...]:
    """The ``torch.nn`` class names a LocalPolicy file may name (``LocalPolicy`` builds ``getattr(nn, name)``)."""
    from sb3_decairl.common.model_io import ACTIVATION_CLASSES

    return tuple(cls.__name__ for cls in ACTIVATION_CLASSES)


LOCAL_POLICY = Record({
    "format": Text(),
    "config": Record(
        {
            "agent": Text(),
            "input_dim": Int(1, MAX_OBS_DIM),
            "actor_obs": Text(ACTOR_OBS),
            # [position in its group, group size]
            "agent_id": Nullable(ListOf(Int(0, MAX_AGENTS), min_len=2, max_len=2)),
            "pi_arch": _hidden_sizes(),
            "activation_fn": Text(_local_policy_activations()),
            "action_space": OneOf(Record({"n": Int(1, MAX_ACTIONS)}),
                                  Record({"low": ListOf(Real(), 1, MAX_ACTIONS), "high": ListOf(Real(), 1, MAX_ACTIONS)}),
                                  expected=f"{{'n': int in [1, {MAX_ACTIONS}]}} or {{'low': [...], 'high': [...]}} of 1 "
                                           f"to {MAX_ACTIONS} finite numbers"),
            "use_sde": Bool(),
            "dist_kwargs": Object(OneOf(Bool(), Real(), expected="true/false or a finite number")),
        },
        {"obs_norm": Nullable(Record({"clip_obs": Real(0.0, strict=True), "epsilon": Real(0.0)}))},
    ),
})


def check_co_gail_learning_rate(config: dict[str, Any]) -> None:
    """A CoGAIL file's generator learning rate is >= 0, except in files with ``learning_rate_decay_from``: there the
    stored constant is the decay's last value, replaced on load by the decay, and may have run below 0 (the
    committed ``feeding_co_gail.zip`` holds -1.2e-06)."""
    if config.get("learning_rate_decay_from") is None:
        _schedule(0.0).check(config["generator"]["hyperparameters"].get("learning_rate", 0.0),
                             "generator.hyperparameters.learning_rate")


def check_rollout_size(generator_field: str) -> Callable[[dict[str, Any]], None]:
    """SB3's PPO asserts (an ``AssertionError``, not a ``ValueError``) that a rollout has more than one step when
    advantages are normalized."""
    def check(config: dict[str, Any]) -> None:
        generator = config[generator_field]
        hyper = generator["hyperparameters"]
        if hyper.get("normalize_advantage", True) and hyper.get("n_steps", 2048) * generator["n_envs"] <= 1:
            raise _Invalid(f"{generator_field}.hyperparameters.n_steps",
                           f"times n_envs must be > 1 with normalize_advantage, got {hyper.get('n_steps', 2048)}")
    return check


def check_env_copies(config: dict[str, Any]) -> None:
    """A SuperSuitPPO file names its joint env copies once: ``n_envs``, or ``n_copies`` in files of before the rename."""
    held = [key for key in ("n_envs", "n_copies") if key in config]
    if not held:
        raise _Invalid("n_envs", "is missing (every file of this format has it, or n_copies in earlier files)")
    if len(held) > 1:
        raise _Invalid("n_copies", "is the earlier name of n_envs; a file holds one of them, not both")


# ---------------------------------------------------------------------- sizes across fields
# Each field's own bound is in its spec above; these checks bound what several fields make together (a rollout's
# rows, a net's weights) before the loaders build anything, with the limits of sb3_decairl.common.limits.

#: a team as the sizes checks see it: per agent, the width of its observation and of its action (the number of a
#: Discrete agent's actions, a Box agent's numbers)
_Team = list[tuple[int, int]]


def _team_of(layout: Any, field: str) -> _Team | None:
    """Per agent (observation width, action width) of a layout as ``AgentLayout.to_dict`` writes it, after checking
    that the team has at most :data:`MAX_AGENTS` agents and its global observation and joint action at most
    :data:`MAX_OBS_DIM` and :data:`MAX_ACTIONS` numbers; ``None`` for a layout of another shape (``AgentLayout.from_dict``
    refuses it, field by field, before anything is built on it)."""
    if not isinstance(layout, dict):
        return None
    agents, obs_spaces, action_spaces = (layout.get(key) for key in ("agents", "obs_spaces", "action_spaces"))
    if not all(isinstance(part, list) for part in (agents, obs_spaces, action_spaces)):
        return None
    if max(len(agents), len(obs_spaces), len(action_spaces)) > MAX_AGENTS:
        raise _Invalid(_join(field, "agents"), f"must name at most {MAX_AGENTS} agents, got {len(agents)}")
    team: _Team = []
    for obs, act in zip(obs_spaces, action_spaces):
        low = obs.get("low") if isinstance(obs, dict) else None
        if not isinstance(low, list) or not isinstance(act, dict):
            return None
        n = act.get("n")
        if n is not None and not (isinstance(n, int) and not isinstance(n, bool)):
            return None
        width = n if n is not None else len(act["low"]) if isinstance(act.get("low"), list) else None
        if width is None:
            return None
        team.append((len(low), width))
    if sum(o for o, _ in team) > MAX_OBS_DIM:
        raise _Invalid(_join(field, "obs_spaces"), f"add up to a global observation of "
                                                   f"{sum(o for o, _ in team)} numbers, more than {MAX_OBS_DIM}")
    if sum(a for _, a in team) > MAX_ACTIONS:
        raise _Invalid(_join(field, "action_spaces"), f"add up to a joint action of width "
                                                      f"{sum(a for _, a in team)}, more than {MAX_ACTIONS}")
    return team


def _space_width(space: dict[str, Any]) -> int:
    """The numbers a space (as ``space_to_json`` writes it, its schema checked) takes in a flat observation or action
    head: a Box's size, a Discrete's ``n``, a MultiDiscrete's actions together."""
    if space["type"] == "Box":
        return math.prod(space["shape"])
    if space["type"] == "Discrete":
        return int(space["n"])
    return sum(space["nvec"])


def _check_parameters(field: str, parameters: int, what: str) -> None:
    if parameters > MAX_NET_PARAMETERS:
        raise _Invalid(field, f"makes {what} of {parameters:,} weights and biases, more than the {MAX_NET_PARAMETERS:,} "
                              "a net of this package may have (its nets have 10**4 to 10**5); refused before building it")


def _arch(net_arch: Any) -> tuple[list[int], list[int]]:
    """(actor, critic) hidden sizes of a ``net_arch`` its spec checked (absent: the policies' 64 x 64)."""
    if net_arch is None:
        return [64, 64], [64, 64]
    if isinstance(net_arch, dict):
        return list(net_arch.get("pi", [])), list(net_arch.get("vf", []))
    return list(net_arch), list(net_arch)


def check_generator_sizes(generator_field: str, layout_field: str | None) -> Callable[[dict[str, Any]], None]:
    """The rollout of a generator (``n_envs * n_steps`` rows of observations and actions) and its policy's nets (the
    actors and the critic, their weights counted from the spaces, the layout and ``net_arch``) within the limits
    of :mod:`sb3_decairl.common.limits`; each field's own bound is its spec's.

    :param generator_field: the generator's key (``"generator"``, ``"ppo"``)
    :param layout_field: the dotted key of the team's layout (``None``: none)
    """
    def check(config: dict[str, Any]) -> None:
        generator = config[generator_field]
        hyper = generator["hyperparameters"]
        where = f"{generator_field}.hyperparameters"
        obs_width = _space_width(generator["observation_space"])
        act_width = _space_width(generator["action_space"])
        for key, width, maximum in (("observation_space", obs_width, MAX_OBS_DIM),
                                    ("action_space", act_width, MAX_ACTIONS)):
            if width > maximum:
                raise _Invalid(f"{generator_field}.{key}", f"describes a space of {width} numbers, more than {maximum}")
        rows = hyper.get("n_steps", 2048) * generator["n_envs"]
        if rows > MAX_ROLLOUT_STEPS:
            raise _Invalid(f"{where}.n_steps", f"times n_envs ({generator['n_envs']}) makes rollouts of {rows} rows, "
                                               f"more than {MAX_ROLLOUT_STEPS}")
        if rows * (obs_width + act_width) > MAX_ROLLOUT_VALUES:
            raise _Invalid(f"{where}.n_steps", f"times n_envs ({generator['n_envs']}) makes rollouts of {rows} rows of "
                                               f"{obs_width + act_width} numbers, more than {MAX_ROLLOUT_VALUES} in all")
        kwargs = hyper.get("policy_kwargs") or {}
        pi, vf = _arch(kwargs.get("net_arch"))
        layout = config
        for key in (layout_field or "").split(".") if layout_field else ():
            layout = layout.get(key) if isinstance(layout, dict) else None
        team = _team_of(layout, layout_field) if layout_field else None
        policy = generator["policy_class"]["__class__"]
        if team is None or policy == "stable_baselines3.common.policies.ActorCriticPolicy":
            parameters = mlp_parameters(obs_width, pi, act_width) + mlp_parameters(obs_width, vf, 1)
        else:
            extra = max(0, obs_width - sum(o for o, _ in team))  # a latent code appended to the observation
            local = kwargs.get("actor_obs", "local") == "local"
            actors = sum(mlp_parameters((o if local else obs_width) + extra + len(team), pi, a) for o, a in team)
            critics = len(team) if policy == "sb3_decairl.PerAgentCriticPolicy" else 1
            parameters = actors + critics * mlp_parameters(obs_width, vf, 1)
            recognition = kwargs.get("recognition_hidden")
            if recognition is not None:  # CoGAIL's recognition net
                parameters += mlp_parameters(obs_width + act_width, [recognition], max(1, extra))
        _check_parameters(f"{where}.policy_kwargs.net_arch", parameters, "a policy (actors and critic)")
    return check


def check_reward_net_sizes(field: str, layout_field: str, parts: Sequence[str], code_field: str | None = None
                           ) -> Callable[[dict[str, Any]], None]:
    """A discriminator's or reward net's weights within :data:`MAX_NET_PARAMETERS`: each part an MLP on the global
    observation and the joint action's one-hot (the potential on the observation alone), one per agent for MA-AIRL.

    :param field: the dotted key of the net's settings, or of its hidden sizes when ``parts`` is empty
    :param layout_field: the dotted key of the team's layout
    :param parts: the keys of the hidden sizes in the settings (``"hid_sizes"``, ``"potential_hid_sizes"``: null
        takes ``hid_sizes``); empty: ``field`` is the hidden sizes of a base and a potential
    :param code_field: the dotted key of a latent code's size the discriminator also reads (CoGAIL)
    """
    def value(config: dict[str, Any], dotted: str) -> Any:
        for key in dotted.split("."):
            config = config.get(key) if isinstance(config, dict) else None
        return config

    def check(config: dict[str, Any]) -> None:
        team = _team_of(value(config, layout_field), layout_field)
        if team is None:
            return
        obs, acts = sum(o for o, _ in team), sum(a for _, a in team)
        code = value(config, code_field) if code_field else 0
        settings = value(config, field)
        if parts:
            hidden = [settings.get(part) for part in parts]
            base = mlp_parameters(obs + acts + code, hidden[0], 1)
            potential = 0 if len(hidden) < 2 else mlp_parameters(obs, hidden[1] if hidden[1] is not None else hidden[0], 1)
            # the field of the larger part is named
            named = f"{field}.{parts[1] if len(parts) > 1 and hidden[1] is not None and potential > base else parts[0]}"
        else:
            base, potential, named = mlp_parameters(obs + acts, settings, 1), mlp_parameters(obs, settings, 1), field
        nets = len(team) if config.get("algorithm") == "MAAIRL" else 1  # one reward net per agent
        _check_parameters(named, nets * (base + potential), "a reward net" if nets == 1 else f"{nets} reward nets")
    return check


def check_local_policy_sizes(config: dict[str, Any]) -> None:
    """A LocalPolicy's net (``input_dim``, the agent id, ``pi_arch``, the action head) within :data:`MAX_NET_PARAMETERS`."""
    settings = config["config"]
    space = settings["action_space"]
    width = space["n"] if "n" in space else len(space["low"])
    group = settings["agent_id"][1] if settings.get("agent_id") else 0
    _check_parameters("config.pi_arch", mlp_parameters(settings["input_dim"] + group, settings["pi_arch"], width),
                      "an actor")


#: a file format's schema: the member's record and the checks across fields run after it
FileSchema = tuple[Record, tuple[Callable[[dict[str, Any]], None], ...]]

_GENERATOR_ROLLOUT = check_rollout_size("generator")
_GENERATOR_SIZES = check_generator_sizes("generator", "layout")
#: the schemas of the trainers' files, one per format; :mod:`sb3_decairl.registry` names each algorithm's and
#: registers it (:func:`register_schema`)
DEC_AIRL_FILE: FileSchema = (DEC_AIRL, (_GENERATOR_ROLLOUT, _GENERATOR_SIZES,
                                        check_reward_net_sizes("reward_net", "layout", ("hid_sizes", "potential_hid_sizes"))))
DEC_GAIL_FILE: FileSchema = (DEC_GAIL, (_GENERATOR_ROLLOUT, _GENERATOR_SIZES,
                                        check_reward_net_sizes("reward_net", "layout", ("hid_sizes",))))
BC_FILE: FileSchema = (BC, (_GENERATOR_ROLLOUT, _GENERATOR_SIZES))
CO_GAIL_FILE: FileSchema = (CO_GAIL, (_GENERATOR_ROLLOUT, check_co_gail_learning_rate,
                                      check_generator_sizes("generator", "latent.layout"),
                                      check_reward_net_sizes("discriminator", "latent.layout", ("hid_sizes",),
                                                             code_field="latent.code_size")))
SUPERSUIT_PPO_FILE: FileSchema = (SUPERSUIT_PPO, (check_rollout_size("ppo"), check_env_copies,
                                                  check_generator_sizes("ppo", "layout"),
                                                  check_reward_net_sizes("reward_hid_sizes", "layout", ())))
LOCAL_POLICY_FILE: FileSchema = (LOCAL_POLICY, (check_local_policy_sizes,))

#: format -> its schema: LocalPolicy's (not an algorithm's: it is here from the start) and the trainers' formats,
#: which :mod:`sb3_decairl.registry` registers from its table when the package is imported (a view of the registry;
#: change the registry, not this dict)
SCHEMAS: dict[str, FileSchema] = {"sb3_decairl.LocalPolicy/2": LOCAL_POLICY_FILE}


def register_schema(file_format: str, schema: FileSchema) -> None:
    """Check files of ``file_format`` against ``schema`` from now on (idempotent; the registry's entries that share a
    format share its schema).

    :param file_format: the ``format`` the file's JSON member names (``"sb3_decairl.DecAIRL/2"``)
    :param schema: its record and cross-field checks
    :raises ValueError: when the format already has another schema
    """
    known = SCHEMAS.get(file_format)
    if known is not None and known is not schema:
        raise ValueError(f"the file format {file_format!r} already has another schema")
    SCHEMAS[file_format] = schema


def check_model_config(config: Any, path: str, member: str) -> None:
    """Refuse a settings object that breaks its format's schema (see the module docstring); settings of a format
    without a schema (an earlier format, another class's file) are left to the caller, which refuses or reads them.

    :param config: the parsed JSON member
    :param path: the file, for the messages
    :param member: the member, for the messages
    :raises ValueError: naming ``path``, ``member`` and the field
    """
    if not isinstance(config, dict):
        return
    fmt = config.get("format")
    schema = SCHEMAS.get(fmt) if isinstance(fmt, str) else None
    if schema is None:
        return
    record, cross_checks = schema
    unknown = sorted(str(key) for key in config if key not in record.required and key not in record.optional)
    if unknown:
        raise ValueError(f"{path!r}: member {member!r}: top-level key(s) {unknown} are not fields of a {fmt} file "
                         "(a file this package writes never holds them); refused")
    try:
        record.check(config, "")
        for check in cross_checks:
            check(config)
    except _Invalid as invalid:
        raise ValueError(f"{path!r}: member {member!r}: field {invalid.field!r} {invalid.message}") from None


# ---------------------------------------------------------------------- tensor members
# The tensor members (read with torch.load(weights_only=True), so only tensors and plain containers) are checked here
# too, by model_io.read_tensor_member, before anything reads a value of them: every tensor dense, contiguous (no zero
# strides: an expanded view of a few bytes would make every later operation allocate its full size), of the dtype
# the package writes (floats: float32 or float64; the generator's random state: uint8), finite; variances, counts
# and Adam's second moments >= 0; an optimizer's state as the package's Adam writes it. The shapes are the model's
# business: load_state_dict compares them (and model_io.load_optimizer_state an optimizer's moments with its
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


def _tensor_problem(tensor: Any, where: str) -> str | None:
    """What is wrong with one tensor of a member, or ``None``."""
    import torch as th

    if tensor.layout is not th.strided or getattr(tensor, "is_nested", False) or tensor.device.type != "cpu":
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
        for key, value in group.items():
            field = f"{at}[{key!r}]"
            if key == "lr":
                low = lr_minimum
                if not _number(value) or (low is not None and value < low):
                    yield field, f"must be a finite number{'' if low is None else f' >= {low:g}'}, got {_shown(value)}"
            elif key == "eps":
                if not _number(value) or value <= 0:
                    yield field, f"must be a finite number > 0, got {_shown(value)}"
            elif key == "weight_decay":
                if not _number(value) or value < 0:
                    yield field, f"must be a finite number >= 0, got {_shown(value)}"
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
        moments = [entry[key] for key in ("exp_avg", "exp_avg_sq", "max_exp_avg_sq") if key in entry]
        if not all(isinstance(m, th.Tensor) for m in moments) or len({tuple(m.shape) for m in moments}) != 1:
            yield at, "must hold moments exp_avg and exp_avg_sq: tensors of one shape"


#: where a generator's optimizer state is in its member: SB3 sets its learning rate from the generator's schedule
#: (checked by the JSON schema) before every update, so the one saved is only required to be finite. It can be below
#: 0: a linear schedule evaluated once training ran past its planned total (the committed ``feeding_co_gail.zip``
#: holds -1.2e-06); the discriminators' optimizers, whose saved rate is the one they step with, need it >= 0
GENERATOR_OPTIMIZER = "['policy.optimizer']"


def check_model_tensors(content: Any, path: str, member: str) -> None:
    """Refuse a tensor member whose tensors or optimizer states are not what the package writes (see the comment
    above :data:`TENSOR_FLOAT_DTYPES`), naming the file, the member and where in it; called by
    :func:`~sb3_decairl.common.model_io.read_tensor_member` before anything reads a value of the member.

    :param content: what ``torch.load(weights_only=True)`` read
    :param path: the file, for the messages
    :param member: the member, for the messages
    :raises ValueError: naming ``path``, ``member`` and the key path of the first problem
    """
    import torch as th

    todo: list[tuple[Any, str]] = [(content, "")]
    while todo:
        value, where = todo.pop()
        problem: tuple[str, str] | None = None
        if isinstance(value, th.Tensor):
            what = _tensor_problem(value, where)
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
