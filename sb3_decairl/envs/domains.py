"""The domains the command line knows by a short name, each with what it brings built in.

A :class:`Domain` names a registered gymnasium id of a joint env and, optionally, its expert (what
``sb3-decairl record`` records when no ``--expert`` is given), how many env copies the recording steps at once, and
an evaluator of its own (what ``sb3-decairl evaluate`` reports instead of the reward, steps and adverse interactions
every env gets). The package's two domains are entries of :data:`DOMAINS` like any other; a user's package registers
its own with :func:`register_domain` when it is imported (``--gym-packages``), and an id with no entry is taken as it
is, with ``--expert`` naming its expert. Parts are named as ``"module:attribute"`` and imported when first used, so
that naming a domain does not import its simulator.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["DOMAINS", "Domain", "find_domain", "load_part", "register_domain"]


@dataclass(frozen=True)
class Domain:
    """A task the command line knows by name.

    :param name: its short name (``--env NAME``)
    :param env_id: the registered gymnasium id of its joint env
    :param expert: ``"module:factory"``, ``factory(vec_env)`` returning the expert (an object with SB3's ``predict`` or
        a callable ``obs -> actions``) for that ``VecEnv``; ``None``: ``record`` needs ``--expert``
    :param record_envs: env copies the recording steps at once (``make_joint_vec_env(env_id, record_envs, seed)``)
    :param evaluator: ``"module:function"``, ``function(trainer, demos, n_episodes=, eps=, seed=)`` returning
        ``{row name: {metric: value}}``; ``None``: the reward, steps and adverse interactions of any env
    """

    name: str
    env_id: str
    expert: str | None = None
    record_envs: int = 1
    evaluator: str | None = None

    def __post_init__(self) -> None:
        if not self.name or not self.name.isidentifier():
            raise ValueError(f"a domain's name must be an identifier, got {self.name!r}")
        for field in ("expert", "evaluator"):
            spec = getattr(self, field)
            if spec is not None and not _is_part(spec):
                raise ValueError(f"{self.name}: {field} must be 'module:attribute', got {spec!r}")
        if not isinstance(self.record_envs, int) or isinstance(self.record_envs, bool) or self.record_envs < 1:
            raise ValueError(f"{self.name}: record_envs must be a positive integer, got {self.record_envs!r}")


def _is_part(spec: str) -> bool:
    module, _, attribute = spec.partition(":")
    return bool(module) and all(p.isidentifier() for p in module.split(".")) and attribute.isidentifier()


#: the domains by short name: the package's two, and those a user's package registered
DOMAINS: dict[str, Domain] = {}


def register_domain(domain: Domain) -> None:
    """Add ``domain`` to :data:`DOMAINS` (a name or an id already there is refused unless it is the same entry).

    :raises ValueError: when another domain has the name or the id
    """
    for known in DOMAINS.values():
        if known != domain and (known.name == domain.name or known.env_id == domain.env_id):
            raise ValueError(f"a domain {known.name!r} ({known.env_id}) is registered already")
    DOMAINS[domain.name] = domain


def find_domain(name_or_id: str) -> Domain | None:
    """The domain of a short name or of a gymnasium id; ``None`` for an id no domain names."""
    if name_or_id in DOMAINS:
        return DOMAINS[name_or_id]
    return next((d for d in DOMAINS.values() if d.env_id == name_or_id), None)


def load_part(spec: str) -> Callable[..., Any]:
    """The attribute ``"module:attribute"`` names, imported.

    :raises ImportError: when the module cannot be imported or has no such attribute
    """
    module_name, _, attribute = spec.partition(":")
    module = importlib.import_module(module_name)
    try:
        return getattr(module, attribute)
    except AttributeError:
        raise ImportError(f"module {module_name!r} has no attribute {attribute!r}") from None


def onion_expert(venv: Any) -> Any:
    """The onion line's expert team (it reads the observations alone, whatever the ``VecEnv``)."""
    from sb3_decairl.envs.onion.model import OnionSortingExpert

    return OnionSortingExpert()


def feeding_expert(venv: Any) -> Any:
    """The feeding scene's scripted expert for the copies of ``venv`` (a ``DummyVecEnv``: it reads their simulators)."""
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    return FeedingScriptedExpert(venv.envs)


register_domain(Domain("onion", "sb3_decairl/OnionSorting-v0", expert="sb3_decairl.envs.domains:onion_expert",
                       record_envs=8, evaluator="sb3_decairl.envs.onion.tasks:evaluate_onion"))
register_domain(Domain("feeding", "sb3_decairl/Feeding-v0", expert="sb3_decairl.envs.domains:feeding_expert"))
