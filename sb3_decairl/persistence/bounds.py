"""The checks across the fields of a model file: what several fields make together (a rollout's rows, a net's weights)
within :mod:`sb3_decairl.common.limits`, before the loaders build anything."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from sb3_decairl.common.limits import (MAX_ACTIONS, MAX_AGENTS, MAX_NET_PARAMETERS, MAX_OBS_DIM, MAX_ROLLOUT_STEPS,
                                       MAX_ROLLOUT_VALUES, mlp_parameters)
from sb3_decairl.persistence.records import _schedule
from sb3_decairl.persistence.specs import _Invalid, _join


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
