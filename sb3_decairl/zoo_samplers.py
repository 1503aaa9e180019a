"""Optuna hyperparameter samplers of ``dec_ppo`` and ``dec_airl`` for rl-zoo3's ``-optimize``.

rl-zoo3 looks a sampler up in ``rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER[algo]`` and calls it as
``sampler(trial, n_actions, n_envs, additional_args)``; ``n_actions`` is the size of a ``Box`` action
space and 0 for any other (the zoo sets it only for ``Box``), which is how these samplers know whether
the agents act in ``Box`` spaces (then gSDE and ``log_std_init`` are searched too). The converters
(``HYPERPARAMS_CONVERTER[algo]``) turn a stored trial's parameters back into hyperparameters, for
``train --storage ... --study-name ... --trial-id N``.

Trial parameters carry the hyperparameters' own names and values (``n_steps`` = 128, not a power of 2),
so a study reads as it is; only the network sizes are strings (``"64x64"``: two layers of 64). The
search space is :data:`DEC_PPO_SPACE` (+ :data:`BOX_ACTION_SPACE` for ``Box`` actions) and, for
``dec_airl``, :data:`DEC_AIRL_SPACE`; :func:`set_search_space` (or ``--search-space name:value`` on
``python -m sb3_decairl.zoo train``) narrows or fixes any of them, e.g. to fit a small budget.
"""

from __future__ import annotations

import ast
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Union

from torch import nn

__all__ = [
    "BOX_ACTION_SPACE",
    "DEC_AIRL_SPACE",
    "DEC_PPO_SPACE",
    "FloatRange",
    "convert_dec_airl_params",
    "convert_dec_ppo_params",
    "hidden_sizes",
    "parse_search_space",
    "reset_search_space",
    "sample_dec_airl_params",
    "sample_dec_ppo_params",
    "search_space",
    "set_search_space",
]


@dataclass(frozen=True)
class FloatRange:
    """A continuous hyperparameter range for ``trial.suggest_float``.

    :param low: lower bound
    :param high: upper bound (>= ``low``)
    :param log: sample on a log scale (``low`` must then be > 0)
    """

    low: float
    high: float
    log: bool = False

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise ValueError(f"FloatRange needs low <= high, got low={self.low}, high={self.high}")
        if self.log and self.low <= 0:
            raise ValueError(f"a log-scale FloatRange needs low > 0, got low={self.low}")


#: a categorical choice list or a float range
Space = Union[list, FloatRange]

#: DecPPO's search space (also searched for DecAIRL's generator)
DEC_PPO_SPACE: dict[str, Space] = {
    "learning_rate": FloatRange(1e-5, 3e-3, log=True),
    "n_steps": [16, 32, 64, 128, 256, 512, 1024, 2048],
    "batch_size": [16, 32, 64, 128, 256, 512, 1024],
    "n_epochs": [1, 5, 10, 20],
    "clip_range": [0.1, 0.2, 0.3, 0.4],
    "ent_coef": FloatRange(1e-8, 0.1, log=True),
    "gae_lambda": [0.8, 0.9, 0.92, 0.95, 0.98, 0.99, 1.0],
    "gamma": [0.9, 0.95, 0.98, 0.99, 0.995, 0.999],
    "net_arch": ["64", "64x64", "128x128", "256x256"],
    "activation_fn": ["tanh", "relu"],
}

#: searched on top of :data:`DEC_PPO_SPACE` only when the agents' actions are ``Box`` (``n_actions > 0``);
#: ``sde_sample_freq`` only when ``use_sde`` is drawn ``True``
BOX_ACTION_SPACE: dict[str, Space] = {
    "use_sde": [False, True],
    "sde_sample_freq": [-1, 4, 8, 16],
    "log_std_init": FloatRange(-4.0, 1.0),
}

#: DecAIRL's discriminator search space (on top of the generator's)
DEC_AIRL_SPACE: dict[str, Space] = {
    "disc_lr": FloatRange(1e-5, 1e-2, log=True),
    "demo_batch_size": [64, 128, 256, 512, 1024, 2048],
    "n_disc_updates_per_round": [1, 2, 4, 8, 16],
    "gen_reward": ["airl", "softplus", "shaped"],
    "reward_hid_sizes": ["64", "64x64", "128x128", "256x256"],
}

ACTIVATIONS: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}
_HIDDEN_SIZE_PARAMS = ("net_arch", "reward_hid_sizes")
_DEFAULTS: dict[str, Space] = {**DEC_PPO_SPACE, **BOX_ACTION_SPACE, **DEC_AIRL_SPACE}
_OVERRIDES: dict[str, Space] = {}


def hidden_sizes(spec: str) -> list[int]:
    """Layer sizes from a size string: ``"64x64"`` -> ``[64, 64]``, ``"64"`` -> ``[64]``.

    :param spec: positive integers joined by ``x``
    """
    try:
        sizes = [int(s) for s in str(spec).split("x")]
    except ValueError:
        sizes = []
    if not sizes or any(s < 1 for s in sizes):
        raise ValueError(f"hidden sizes must look like '64x64' (positive integers joined by 'x'), got {spec!r}")
    return sizes


def _check_space(name: str, space: Any) -> Space:
    """Validate one override against the default kind of ``name``; return it as a :data:`Space`."""
    if name not in _DEFAULTS:
        raise ValueError(f"unknown search-space parameter {name!r}; known: {sorted(_DEFAULTS)}")
    default = _DEFAULTS[name]
    if isinstance(space, FloatRange):
        if not isinstance(default, FloatRange):
            raise ValueError(f"{name} is categorical (choices {default}); give a list of choices, not a range")
        return space
    if isinstance(space, tuple):
        if not isinstance(default, FloatRange):
            raise ValueError(f"{name} is categorical (choices {default}); give a list of choices, not a range {space}")
        if len(space) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in space):
            raise ValueError(f"a range for {name} must be (low, high) numbers, got {space!r}")
        return FloatRange(float(space[0]), float(space[1]), log=default.log)
    choices = list(space) if isinstance(space, list) else [space]
    if not choices:
        raise ValueError(f"the choices for {name} must not be empty")
    for choice in choices:
        if not isinstance(choice, (bool, int, float, str)):
            raise ValueError(f"choices for {name} must be numbers, strings or booleans, got {choice!r}")
        if name in _HIDDEN_SIZE_PARAMS:
            hidden_sizes(choice)
        elif name == "activation_fn" and choice not in ACTIVATIONS:
            raise ValueError(f"activation_fn choices must be in {sorted(ACTIVATIONS)}, got {choice!r}")
        elif name == "gen_reward" and choice not in DEC_AIRL_SPACE["gen_reward"]:
            raise ValueError(f"gen_reward choices must be in {DEC_AIRL_SPACE['gen_reward']}, got {choice!r}")
        elif isinstance(default, list) and isinstance(default[0], bool):
            if not isinstance(choice, bool):
                raise ValueError(f"choices for {name} must be True or False, got {choice!r}")
        elif isinstance(default, FloatRange) or isinstance(default[0], (int, float)):
            if isinstance(choice, bool) or not isinstance(choice, (int, float)):
                raise ValueError(f"choices for {name} must be numbers, got {choice!r}")
            if isinstance(default, list) and isinstance(default[0], int) and int(choice) != choice:
                raise ValueError(f"choices for {name} must be integers, got {choice!r}")
    return choices


def set_search_space(**overrides: Any) -> None:
    """Narrow or fix parameters of the search space for the following trials (in this process).

    A list gives the choices of a parameter (one element fixes it), a ``(low, high)`` tuple or a
    :class:`FloatRange` the range of a continuous one, a scalar fixes it. The study still records
    every parameter. Example: ``set_search_space(n_steps=[16, 32], learning_rate=(1e-4, 1e-3))``.

    :param overrides: parameter name -> choices or range
    """
    checked = {name: _check_space(name, space) for name, space in overrides.items()}
    _OVERRIDES.update(checked)


def reset_search_space() -> None:
    """Forget every :func:`set_search_space` override (back to the default spaces)."""
    _OVERRIDES.clear()


def search_space(algo: str, box_actions: bool) -> dict[str, Space]:
    """The search space in force for ``algo`` (defaults with the overrides applied).

    :param algo: ``"dec_ppo"`` or ``"dec_airl"``
    :param box_actions: whether the agents' actions are ``Box`` (adds :data:`BOX_ACTION_SPACE`)
    """
    if algo not in ("dec_ppo", "dec_airl"):
        raise ValueError(f"algo must be 'dec_ppo' or 'dec_airl', got {algo!r}")
    space: dict[str, Space] = dict(DEC_PPO_SPACE)
    if box_actions:
        space.update(BOX_ACTION_SPACE)
    if algo == "dec_airl":
        space.update(DEC_AIRL_SPACE)
    return {name: _OVERRIDES.get(name, default) for name, default in space.items()}


def parse_search_space(items: Sequence[str]) -> dict[str, Space]:
    """Parse ``name:value`` strings (``value`` a Python literal) into checked overrides.

    ``["n_steps:[16,32]", "learning_rate:(1e-4,1e-3)", "gen_reward:airl"]`` -> choices, a range and a
    fixed value (a value that is not a literal is taken as a string).

    :param items: the strings given after ``--search-space``
    """
    out: dict[str, Space] = {}
    for item in items:
        name, sep, text = item.partition(":")
        if not sep or not name or not text:
            raise ValueError(f"--search-space entries must be name:value, got {item!r}")
        try:
            value = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            value = text
        out[name] = _check_space(name, value)
    return out


def _suggest(trial: Any, name: str, space: Space) -> Any:
    if isinstance(space, FloatRange):
        return trial.suggest_float(name, space.low, space.high, log=space.log)
    return trial.suggest_categorical(name, space)


def _sample_generator(trial: Any, algo: str, n_actions: int) -> dict[str, Any]:
    """Draw the generator's raw trial parameters (and, for ``dec_airl``, the discriminator's)."""
    space = search_space(algo, box_actions=n_actions > 0)
    params: dict[str, Any] = {}
    for name, sub in space.items():
        if name == "sde_sample_freq" and not params.get("use_sde", False):
            continue
        params[name] = _suggest(trial, name, sub)
    return params


def convert_dec_ppo_params(params: Mapping[str, Any], n_envs: int | None = None) -> dict[str, Any]:
    """DecPPO keyword arguments from a trial's parameters.

    ``net_arch`` and ``activation_fn`` (and ``log_std_init`` where searched) go to ``policy_kwargs``;
    ``batch_size`` is clipped to the rollout size ``n_steps * n_envs`` when ``n_envs`` is known.

    :param params: the trial's parameters (``trial.params``)
    :param n_envs: number of training envs (``None``: no clipping; DecAIRL clips itself)
    """
    hyperparams = dict(params)
    for key in (
        "net_arch",
        "activation_fn",
        "log_std_init",
        *DEC_AIRL_SPACE,
    ):
        hyperparams.pop(key, None)
    policy_kwargs: dict[str, Any] = {}
    if "net_arch" in params:
        sizes = hidden_sizes(params["net_arch"])
        policy_kwargs["net_arch"] = {"pi": sizes, "vf": list(sizes)}
    if "activation_fn" in params:
        if params["activation_fn"] not in ACTIVATIONS:
            raise ValueError(f"activation_fn must be one of {sorted(ACTIVATIONS)}, got {params['activation_fn']!r}")
        policy_kwargs["activation_fn"] = ACTIVATIONS[params["activation_fn"]]
    if "log_std_init" in params:
        policy_kwargs["log_std_init"] = float(params["log_std_init"])
    if policy_kwargs:
        hyperparams["policy_kwargs"] = policy_kwargs
    if not hyperparams.get("use_sde", False):
        hyperparams.pop("sde_sample_freq", None)
    if n_envs is not None and "batch_size" in hyperparams and "n_steps" in hyperparams:
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        hyperparams["batch_size"] = min(int(hyperparams["batch_size"]), int(hyperparams["n_steps"]) * int(n_envs))
    return hyperparams


def convert_dec_airl_params(params: Mapping[str, Any], n_envs: int | None = None) -> dict[str, Any]:
    """DecAIRL keyword arguments from a trial's parameters (the generator's as for DecPPO, plus the
    discriminator's: ``disc_lr``, ``demo_batch_size``, ``n_disc_updates_per_round``, ``gen_reward``,
    ``reward_hid_sizes`` as a tuple).

    :param params: the trial's parameters (``trial.params``)
    :param n_envs: number of training envs (``None``: no clipping of ``batch_size``)
    """
    hyperparams = convert_dec_ppo_params(params, n_envs=n_envs)
    for key in DEC_AIRL_SPACE:
        if key in params:
            hyperparams[key] = params[key]
    if "reward_hid_sizes" in params:
        hyperparams["reward_hid_sizes"] = tuple(hidden_sizes(params["reward_hid_sizes"]))
    return hyperparams


def _record_effective(trial: Any, hyperparams: Mapping[str, Any]) -> None:
    if "batch_size" in hyperparams:
        trial.set_user_attr("batch_size_used", int(hyperparams["batch_size"]))


def sample_dec_ppo_params(trial: Any, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
    """rl-zoo3 sampler for ``dec_ppo``: learning rate, rollout and minibatch sizes, epochs, clipping,
    entropy coefficient, GAE lambda, gamma, network sizes and activation; gSDE (``use_sde``,
    ``sde_sample_freq``) and ``log_std_init`` only when the agents' actions are ``Box``.

    :param trial: the Optuna trial
    :param n_actions: size of a ``Box`` joint action (0 for discrete actions)
    :param n_envs: number of training envs (``batch_size`` is clipped to ``n_steps * n_envs``)
    :param additional_args: the zoo's extra arguments (unused)
    """
    hyperparams = convert_dec_ppo_params(_sample_generator(trial, "dec_ppo", n_actions), n_envs=n_envs)
    _record_effective(trial, hyperparams)
    return hyperparams


def sample_dec_airl_params(trial: Any, n_actions: int, n_envs: int, additional_args: dict[str, Any]) -> dict[str, Any]:
    """rl-zoo3 sampler for ``dec_airl``: the ``dec_ppo`` parameters for its generator plus the
    discriminator's learning rate, expert batch size, updates per round, generator reward form
    (``airl``, ``softplus``, ``shaped``) and reward-net sizes.

    :param trial: the Optuna trial
    :param n_actions: size of a ``Box`` joint action (0 for discrete actions)
    :param n_envs: number of training envs
    :param additional_args: the zoo's extra arguments (unused)
    """
    hyperparams = convert_dec_airl_params(_sample_generator(trial, "dec_airl", n_actions), n_envs=n_envs)
    _record_effective(trial, hyperparams)
    return hyperparams
