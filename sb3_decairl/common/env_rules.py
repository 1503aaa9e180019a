"""The optional rules an env may offer the package, as typed interfaces (docs/design.md, 4.1).

A Dec-MDP needs only PettingZoo's parallel API (or, joint, a gymnasium env or an SB3 ``VecEnv``). An env that knows
more about its own states offers it as one of these rules, and the trainers and the evaluation use it:

- :class:`ActionMaskRule`: ``action_mask_rule(global_obs) -> joint masks`` (the onion line)
- :class:`TrueStateRule`: ``true_state_rule(global_obs) -> true global states`` (the feeding robot's perception)
- :class:`PerceptionRule`: ``perception_rule(global_states, rng) -> perceived global states`` (the same)
- :class:`AgentViewRules`: ``agent_view_rules``, ``{agent: (global_obs -> the global state as that agent perceives
  it)}`` (the same)

An env offers a rule by having the attribute: a method, a function stored on the class (``staticmethod``) or on the
instance, or a property. On an instance that has no such rule the attribute may be ``None`` (``{}`` for
``agent_view_rules``): the feeding env offers its three rules only with its perception model on. Declaring the
Protocol as a base (``class MyEnv(ParallelEnv, TrueStateRule)``) says so to a reader and a type checker; the package
finds a rule whether or not the class declares it (the Protocols are structural and runtime-checkable), and checks
its shape when it reads it (:func:`check_rule`): a rule that is not callable, or cannot be called as its Protocol
says (a missing or an extra required argument), or a declared Protocol whose method the env does not implement, is
refused with a ``TypeError`` naming the env, the rule, the expected call and the one found.
:class:`~sb3_decairl.common.joint_env.JointEnv` checks its parallel env's rules when it is built and forwards them;
:func:`~sb3_decairl.common.joint_env.env_rule` finds one on a joint env (through wrappers) or a ``VecEnv`` of them.

Every rule works on batches: ``global_obs`` is ``[B, obs_dim]``, the agents' flattened local observations
concatenated in the env's agent order (its :class:`~sb3_decairl.common.agents.AgentLayout`); it returns new arrays
and leaves its input unchanged, and reads nothing of the env's current episode (a row is a state, not a step).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

#: global observations ``[B, obs_dim]`` -> an array of the same rows (a view of them, true states, masks)
ObsRule = Callable[[np.ndarray], np.ndarray]
#: global observations ``[B, obs_dim]`` -> the global state as one agent perceives it ``[B, obs_dim]``
ViewRule = ObsRule


@runtime_checkable
class ActionMaskRule(Protocol):
    """An env whose valid joint actions follow from the global observation alone (Discrete agents).

    ``action_mask_rule(global_obs)``: ``global_obs`` ``[B, obs_dim]`` -> ``bool [B, sum_i n_i]``, each agent's mask of
    its ``n_i`` actions (True: allowed), concatenated in agent order: sb3-contrib's joint mask format, as the env's
    ``action_masks()`` gives for its current state. The same rows give the same masks, whatever the env's state.

    Used for the demonstrations recorded without masks (the expert's ``log pi`` under the masked policy), for
    generator rows without rollout masks, and by the random team.
    """

    def action_mask_rule(self, global_obs: np.ndarray, /) -> np.ndarray:
        """Joint masks ``bool [B, sum_i n_i]`` of global observations ``[B, obs_dim]``."""
        ...


@runtime_checkable
class TrueStateRule(Protocol):
    """An env whose agents perceive each other imperfectly, and whose true state can be read back from the joint
    observation (the feeding human's own copy of what the robot perceives of it).

    ``true_state_rule(global_obs)``: joint observations ``[B, obs_dim]`` -> the true global states behind them,
    ``float32 [B, obs_dim]`` (the same layout; the perceived entries replaced by the true ones).

    Used by the discriminator, which judges the true state behind each rollout observation, as the demonstrations
    hold it (``log pi`` stays the policy's, on what it perceived).
    """

    def true_state_rule(self, global_obs: np.ndarray, /) -> np.ndarray:
        """The true global states ``[B, obs_dim]`` behind joint observations ``[B, obs_dim]``."""
        ...


@runtime_checkable
class PerceptionRule(Protocol):
    """An env with a perception model: what its agents would perceive of given true states.

    ``perception_rule(global_states, rng)``: true global states ``[B, obs_dim]`` and a ``numpy.random.Generator``
    -> the joint observations the agents would perceive of them, ``float32 [B, obs_dim]``. Each row stands for an
    independent episode; every draw comes from ``rng`` (the same generator state gives the same rows).

    Used by the BC warm start, which fits the actors on perceived demonstration states (as they meet them in
    training and deployment).
    """

    def perception_rule(self, global_states: np.ndarray, rng: np.random.Generator, /) -> np.ndarray:
        """The perceived joint observations ``[B, obs_dim]`` of true global states ``[B, obs_dim]``."""
        ...


@runtime_checkable
class AgentViewRules(Protocol):
    """An env in which some agents perceive the others imperfectly, for actors that read the global state.

    ``agent_view_rules``: a mapping ``{agent: rule}``, each ``rule(global_obs)`` giving, for joint observations
    ``[B, obs_dim]``, the global state as that agent perceives it ``[B, obs_dim]`` (the other agents' slices
    replaced by what it perceives of them). Empty where every agent sees the others as they are; an agent without a
    rule sees the global observation as it is.

    Used at deployment by :class:`~sb3_decairl.evaluation.perceived_views.ActorsOnPerceivedStates`: a global-state
    actor (the MMDP ablation, MA-AIRL, Co-GAIL) beside a person has only its perception of the person.
    """

    agent_view_rules: Mapping[str, ViewRule]


#: attribute -> its Protocol
RULES: dict[str, type] = {
    "action_mask_rule": ActionMaskRule,
    "true_state_rule": TrueStateRule,
    "perception_rule": PerceptionRule,
    "agent_view_rules": AgentViewRules,
}
_CALLS = {
    "action_mask_rule": ("action_mask_rule(global_obs) -> joint masks", 1),
    "true_state_rule": ("true_state_rule(global_obs) -> true global states", 1),
    "perception_rule": ("perception_rule(global_states, rng) -> perceived global states", 2),
    "agent_view_rules": ("agent_view_rules[agent](global_obs) -> the agent's view", 1),
}


def rule_attribute(rule: type | str) -> str:
    """The attribute name of a rule given by its Protocol (or by the name itself).

    :raises ValueError: for anything that is not one of :data:`RULES`
    """
    for name, protocol in RULES.items():
        if rule is protocol or rule == name:
            return name
    raise ValueError(f"unknown env rule {rule!r}: one of {sorted(RULES)} or their Protocols "
                     f"({', '.join(p.__name__ for p in RULES.values())})")


def _describe(fn: Any) -> str:
    name = getattr(fn, "__qualname__", None) or type(fn).__qualname__
    try:
        return f"{name}{inspect.signature(fn)}"
    except (TypeError, ValueError):
        return name


def _callable_problem(fn: Any, n_args: int) -> str | None:
    """Why ``fn`` cannot be called with ``n_args`` positional arguments (None: it can, or its signature is unknown)."""
    if not callable(fn):
        return f"it is not callable (a {type(fn).__name__})"
    try:
        signature = inspect.signature(fn)
    except (TypeError, ValueError):
        return None  # a builtin without a signature: taken as it is
    try:
        signature.bind(*range(n_args))
    except TypeError as error:
        return f"it is {_describe(fn)}, which cannot be called with {n_args} argument{'s' * (n_args > 1)} ({error})"
    return None


def check_rule(value: Any, rule: type | str, owner: str) -> Any:
    """``value`` (what an env has under the rule's attribute) checked against the rule's Protocol.

    :param value: the attribute's value (``None``: the env offers no such rule)
    :param rule: the Protocol (or its attribute name)
    :param owner: the env, for the message (its class name)
    :return: ``None`` where the env offers no rule (for ``agent_view_rules``: ``None`` or an empty mapping), else
        ``value`` (a dict copy for ``agent_view_rules``)
    :raises TypeError: a rule of the wrong shape, naming the env, the rule, the expected call and what was found
    """
    name = rule_attribute(rule)
    protocol = RULES[name]
    call, n_args = _CALLS[name]
    where = f"{name} of {owner} must be {call} ({protocol.__module__}.{protocol.__qualname__})"
    if value is None:
        return None
    if name == "agent_view_rules":
        if not isinstance(value, Mapping):
            raise TypeError(f"{where}: a mapping agent -> rule, but it is a {type(value).__name__}")
        for agent, view in value.items():
            if not isinstance(agent, str):
                raise TypeError(f"{where}: its keys are agent names, but one is {agent!r}")
            problem = _callable_problem(view, n_args)
            if problem:
                raise TypeError(f"{where}, but the rule of agent {agent!r}: {problem}")
        return dict(value) if value else None
    if getattr(value, "__func__", value) is getattr(protocol, name):
        raise TypeError(f"{where}: {owner} declares {protocol.__qualname__} but does not implement {name}")
    problem = _callable_problem(value, n_args)
    if problem:
        raise TypeError(f"{where}, but {problem}")
    return value


def check_env_rules(env: Any) -> None:
    """Check every rule ``env`` offers (its own attributes; a joint env checks its parallel env's so).

    :raises TypeError: for the first rule of the wrong shape (see :func:`check_rule`)
    """
    for name in RULES:
        check_rule(getattr(env, name, None), name, type(env).__name__)


__all__ = [
    "RULES",
    "ActionMaskRule",
    "AgentViewRules",
    "ObsRule",
    "PerceptionRule",
    "TrueStateRule",
    "ViewRule",
    "check_env_rules",
    "check_rule",
    "rule_attribute",
]
