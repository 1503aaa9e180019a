"""The domains the command line knows by a short name, each with what it brings built in.

A :class:`Domain` names a registered gymnasium id of a joint env and, optionally, its expert (what
``sb3-decairl record`` records when no ``--expert`` is given), how many env copies the recording steps at once, and
an evaluator of its own (what ``sb3-decairl evaluate`` reports instead of the reward, steps and adverse interactions
every env gets), and the step its recipe takes on recorded demonstrations (what ``record`` applies before it writes
them). The package's two domains are entries of :data:`DOMAINS` like any other; a user's package registers
its own with :func:`register_domain` when it is imported (``--gym-packages``), and an id with no entry is taken as it
is, with ``--expert`` naming its expert. Parts are named as ``"module:attribute"`` and imported when first used
(:func:`import_attribute`), so that naming a domain does not import its simulator.
"""

from __future__ import annotations

import importlib
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

__all__ = ["DOMAINS", "Domain", "find_domain", "import_attribute", "is_attribute_spec", "register_domain"]


def is_attribute_spec(spec: Any) -> bool:
    """Whether ``spec`` is a ``"module:attribute"`` string (dotted module of identifiers, an identifier after it)."""
    if not isinstance(spec, str):
        return False
    module, _, attribute = spec.partition(":")
    return bool(module) and all(part.isidentifier() for part in module.split(".")) and attribute.isidentifier()


@dataclass(frozen=True)
class Domain:
    """A task the command line knows by name.

    :param name: its short name (``--env NAME``): an identifier
    :param env_id: the registered gymnasium id of its joint env
    :param expert: ``"module:factory"``, ``factory(vec_env)`` returning the expert (an object with SB3's ``predict`` or
        a callable ``obs -> actions``) for that ``VecEnv``; ``None``: ``record`` needs ``--expert``
    :param record_envs: env copies the recording steps at once (``make_joint_vec_env(env_id, record_envs, seed)``)
    :param evaluator: ``"module:function"``, ``function(trainer, demos, n_episodes=, eps=, seed=)`` returning
        ``{row name: {metric: number}}`` (``demos``: the ``--demos`` file's, or ``None``; ``eps``: ``--eps``); ``None``:
        the reward, steps and adverse interactions of any env
    :param demos_step: ``"module:function"``, ``function(demos) -> demos`` on :class:`~sb3_decairl.demos.JointDemos`:
        the step the domain's training recipe takes on demonstrations as recorded (the feeding recipe weighs up a
        rare start); ``record`` applies it unless ``--as-recorded``; ``None``: the demonstrations as recorded
    :raises TypeError: for a part that is not a string
    :raises ValueError: for an empty or malformed value
    """

    name: str
    env_id: str
    expert: str | None = None
    record_envs: int = 1
    evaluator: str | None = None
    demos_step: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"a domain's name must be an identifier (letters, digits, _), got {self.name!r}")
        if not isinstance(self.env_id, str) or not self.env_id.strip():
            raise ValueError(f"{self.name}: env_id must be a gymnasium id, got {self.env_id!r}")
        for part in ("expert", "evaluator", "demos_step"):
            spec = getattr(self, part)
            if spec is not None and not isinstance(spec, str):
                raise TypeError(f"{self.name}: {part} must be a 'module:attribute' string or None, got {spec!r}")
            if spec is not None and not is_attribute_spec(spec):
                raise ValueError(f"{self.name}: {part} must be 'module:attribute', got {spec!r}")
        try:
            record_envs = operator.index(self.record_envs) if not isinstance(self.record_envs, bool) else 0
        except TypeError:
            record_envs = 0
        if record_envs < 1:
            raise ValueError(f"{self.name}: record_envs must be a positive integer, got {self.record_envs!r}")
        object.__setattr__(self, "record_envs", int(record_envs))


_DOMAINS: dict[str, Domain] = {}
#: the domains by short name (read-only; :func:`register_domain` adds one): the package's two, and those a user's
#: package registered
DOMAINS: Mapping[str, Domain] = MappingProxyType(_DOMAINS)


def register_domain(domain: Domain, *, replace: bool = False) -> None:
    """Add ``domain`` to :data:`DOMAINS`. The same entry again changes nothing.

    :param replace: replace the entry of the same name (an edited domain in a notebook, say)
    :raises TypeError: for anything but a :class:`Domain`
    :raises ValueError: when another domain has the name (without ``replace``) or the id
    """
    if not isinstance(domain, Domain):
        raise TypeError(f"register_domain takes a Domain, got {type(domain).__name__}")
    for known in _DOMAINS.values():
        if known == domain or (replace and known.name == domain.name):
            continue
        if known.name == domain.name or known.env_id == domain.env_id:
            clash = "name" if known.name == domain.name else "id"
            raise ValueError(f"cannot register {domain!r}: its {clash} is the {known.name} domain's "
                             f"({known.name}, {known.env_id}; register_domain(..., replace=True) replaces a name)")
    _DOMAINS[domain.name] = domain


def find_domain(name_or_id: str) -> Domain | None:
    """The domain of a short name or of a gymnasium id; ``None`` for any other string."""
    if name_or_id in _DOMAINS:
        return _DOMAINS[name_or_id]
    return next((d for d in _DOMAINS.values() if d.env_id == name_or_id), None)


def import_attribute(spec: str) -> Callable[..., Any]:
    """The callable ``"module:attribute"`` names, imported.

    :raises ValueError: when ``spec`` is not ``"module:attribute"``
    :raises ImportError: when the module cannot be imported, has no such attribute, or the attribute is not callable
    """
    if not is_attribute_spec(spec):
        raise ValueError(f"{spec!r} is not 'module:attribute'")
    module_name, _, attribute = spec.partition(":")
    module = importlib.import_module(module_name)
    try:
        found = getattr(module, attribute)
    except AttributeError:
        raise ImportError(f"module {module_name!r} has no attribute {attribute!r}") from None
    if not callable(found):
        raise ImportError(f"{spec} is a {type(found).__name__}, not a function or class")
    return found


register_domain(Domain("onion", "sb3_decairl/OnionSorting-v0", expert="sb3_decairl.envs.onion.model:expert_for",
                       record_envs=8, evaluator="sb3_decairl.envs.onion.tasks:evaluate_onion"))
register_domain(Domain("feeding", "sb3_decairl/Feeding-v0", expert="sb3_decairl.envs.feeding.expert:expert_for",
                       record_envs=4, demos_step="sb3_decairl.envs.feeding.training:weigh_swing_starts"))
