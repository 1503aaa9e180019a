"""The class table of the model files: the only classes a saved hyperparameter may name (by a stable name), looked up
here on load and never imported from a name in a file. The package's own classes register themselves
(:func:`register_model_class`); :mod:`sb3_decairl.registry` hands in a source that imports every algorithm
(:func:`add_model_class_source`), so that this module imports nothing of the algorithms.
"""

from __future__ import annotations

from collections.abc import Callable

import torch as th

#: classes of the package a saved hyperparameter may name, by their stable name (see :func:`register_model_class`)
_MODEL_CLASSES: dict[str, type] = {}
#: names that files written earlier use for a class (its import path then) -> its stable name. A class that moves
#: keeps its stable name, so files keep loading; add a line here only when a class is renamed.
CLASS_NAME_ALIASES: dict[str, str] = {
    "sb3_decairl.dec_ppo.policies.DecActorCriticPolicy": "sb3_decairl.DecActorCriticPolicy",
    "sb3_decairl.dec_ppo.buffers.DecRolloutBuffer": "sb3_decairl.DecRolloutBuffer",
    "sb3_decairl.baselines.ma_airl.policies.PerAgentCriticPolicy": "sb3_decairl.PerAgentCriticPolicy",
    "sb3_decairl.baselines.ma_airl.policies.PerAgentRolloutBuffer": "sb3_decairl.PerAgentRolloutBuffer",
    "sb3_decairl.baselines.co_gail.CoGAILPolicy": "sb3_decairl.CoGAILPolicy",
}


#: functions that make the package's model classes known (each imports modules whose classes register with
#: :func:`register_model_class`), called before the class table is read. The layer above hands them in
#: (:mod:`sb3_decairl.registry` hands in one that imports every registered algorithm), so that this module imports
#: no algorithm, not even by a module name
_CLASS_SOURCES: list[Callable[[], object]] = []


def add_model_class_source(source: Callable[[], object]) -> None:
    """Call ``source`` before every look-up in the class table, so that the classes it imports (and that register
    themselves) are known to the reader and the writer (idempotent).

    :param source: a function without arguments; it should be cheap after its first call
    """
    if source not in _CLASS_SOURCES:
        _CLASS_SOURCES.append(source)


def stable_class_name(cls: type) -> str:
    """The name a file gives a class of the package: ``sb3_decairl.<ClassName>``, whatever module defines it."""
    return f"sb3_decairl.{cls.__qualname__}"


def register_model_class(cls: type) -> type:
    """Let saved hyperparameters name ``cls`` (a policy or buffer class) by :func:`stable_class_name`; usable as a
    class decorator.

    Loading looks classes up only in this table (and the few activations and optimizers of
    :data:`ACTIVATION_CLASSES` and :data:`OPTIMIZER_CLASSES`), never by importing a name read from a file.
    """
    name = stable_class_name(cls)
    known = _MODEL_CLASSES.get(name)
    if known is not None and known.__module__ != cls.__module__:
        raise ValueError(f"two model classes would have the file name {name!r}: {known.__module__} and {cls.__module__}")
    _MODEL_CLASSES[name] = cls
    return cls


#: the activations a saved hyperparameter may name: SB3's and DecActorCriticPolicy's default (Tanh) and the ones the
#: package offers by name (the reward nets' ``relu``/``tanh``/``elu``/``leaky_relu``/``silu``, the zoo's
#: ``activation_fn`` choices); any other module (``torch.nn.Identity``, a container, a loss) is refused
ACTIVATION_CLASSES: tuple[type[th.nn.Module], ...] = (th.nn.Tanh, th.nn.ReLU, th.nn.ELU, th.nn.LeakyReLU, th.nn.SiLU)
#: the optimizers a saved hyperparameter may name: Adam, the one every trainer of the package builds (SB3's default)
OPTIMIZER_CLASSES: tuple[type[th.optim.Optimizer], ...] = (th.optim.Adam,)

#: the classes a saved value may name, by role (see :func:`allowed_class_names`)
CLASS_ROLES = ("activation", "optimizer", "features_extractor", "policy", "rollout_buffer")


def _class_tables() -> dict[str, type]:
    """The classes a hyperparameter may name: what the package's trainers save and nothing else (the activations
    of :data:`ACTIVATION_CLASSES`, the optimizers of :data:`OPTIMIZER_CLASSES`, SB3's ``FlattenExtractor``, SB3's
    PPO policy and buffer that SuperSuitPPO saves, and the classes registered with :func:`register_model_class`)."""
    return {name: cls for role in CLASS_ROLES for name, cls in _classes_of(role).items()}


def _classes_of(role: str) -> dict[str, type]:
    """name -> class, for the classes of ``role`` a file may name."""
    from stable_baselines3.common.buffers import RolloutBuffer
    from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
    from stable_baselines3.common.torch_layers import FlattenExtractor

    # the package's classes register when their modules are imported; a file may name any of them, so the sources
    # handed in from above make them all known (a MAAIRL file read by DecAIRL.load must reach its own "holds a MAAIRL
    # trainer" message)
    for source in tuple(_CLASS_SOURCES):
        source()

    if role == "activation":
        return {f"torch.nn.{cls.__name__}": cls for cls in ACTIVATION_CLASSES}
    if role == "optimizer":
        return {f"torch.optim.{cls.__name__}": cls for cls in OPTIMIZER_CLASSES}
    if role == "features_extractor":
        # the package's policies slice the flat observation, so they take no other extractor
        return {"stable_baselines3.common.torch_layers.FlattenExtractor": FlattenExtractor}
    if role == "policy":
        # SB3 PPO's own policy: SuperSuitPPO saves its PPO this way
        known: dict[str, type] = {"stable_baselines3.common.policies.ActorCriticPolicy": ActorCriticPolicy}
        return {**known, **{n: c for n, c in _MODEL_CLASSES.items() if issubclass(c, BasePolicy)}}
    if role == "rollout_buffer":
        known = {"stable_baselines3.common.buffers.RolloutBuffer": RolloutBuffer}
        return {**known, **{n: c for n, c in _MODEL_CLASSES.items() if issubclass(c, RolloutBuffer)}}
    raise ValueError(f"unknown class role {role!r}; one of {CLASS_ROLES}")


def allowed_class_names(role: str | None = None) -> list[str]:
    """The class names a model file may hold, for one role (``"activation"``, ``"optimizer"``,
    ``"features_extractor"``, ``"policy"``, ``"rollout_buffer"``) or for all (``None``), sorted.

    :param role: the role, or ``None``
    """
    return sorted(_class_tables() if role is None else _classes_of(role))


def _class_name(cls: type) -> str | None:
    for name, known in _class_tables().items():
        if known is cls:
            return name
    return None
