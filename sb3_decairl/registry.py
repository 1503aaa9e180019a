"""The one table of the package's algorithms: every place that needs to know them (the trainers by name and
:func:`~sb3_decairl.algorithms.load_trainer`, the CLI's ``train --algo``, the rl-zoo3 plug-in, the file schemas and
the class table of the persistence layer, the tests) reads it here.

Each entry (:class:`Algorithm`) names its class by dotted path (imported when first asked for, so that importing the
registry stays light), the JSON member and format of the file its ``save`` writes and the schema of that format, the
options of ``sb3-decairl train`` it takes, and whether the zoo offers it. Adding an algorithm is one entry here (and
its record in :mod:`sb3_decairl.persistence.records` when its file has a format of its own).

The package imports this module first (``sb3_decairl/__init__.py``), and on import it hands the ground floor what it
needs from above (:func:`install`): the schemas of the trainers' formats to
:func:`~sb3_decairl.persistence.schema.register_schema`, and a function that imports every registered algorithm (so
that their policies and buffers are in the class table) to
:func:`~sb3_decairl.persistence.classes.add_model_class_source`. Neither ``common/`` nor ``persistence/`` imports an
algorithm: the dependency goes from here down.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from sb3_decairl import configs
from sb3_decairl.persistence import classes, schema as model_schema
from sb3_decairl.persistence.schema import FileSchema

__all__ = [
    "ALGORITHM_TABLE",
    "CLI_OPTIONS",
    "Algorithm",
    "by_class_name",
    "cli_algorithms",
    "config_members",
    "file_formats",
    "get",
    "import_model_classes",
    "install",
    "owners_of_member",
    "trainers",
    "zoo_algorithms",
]

#: the options of ``sb3-decairl train`` that only some algorithms take (:attr:`Algorithm.cli_options` names them)
CLI_OPTIONS = ("actor_obs", "gen_reward")


@dataclass(frozen=True)
class Algorithm:
    """One algorithm of the package.

    :param key: its name on the command line (``train --algo``), in the zoo and in :data:`~sb3_decairl.algorithms.ALGORITHMS`
    :param class_path: ``"module:ClassName"`` of its class, imported on first use (:meth:`load_class`)
    :param config_member: the JSON member of the file its ``save`` writes; trainers that share a member (the DecAIRL
        family's ``dec_airl.json``) are told apart by the file's ``algorithm`` field
    :param file_format: the ``format`` that member names
    :param schema: that format's schema (:mod:`sb3_decairl.persistence.schema`), checked before anything is built
    :param cli_options: the options of :data:`CLI_OPTIONS` that ``sb3-decairl train --algo KEY`` takes (``None``: not
        offered by the command line)
    :param zoo: offered by the rl-zoo3 plug-in (``python -m sb3_decairl.zoo train --algo KEY``)
    :param from_demos: a trainer from demonstrations (DecPPO is not: it learns from the env's reward)
    """

    key: str
    class_path: str
    config_member: str | None = None
    file_format: str | None = None
    schema: FileSchema | None = None
    cli_options: frozenset[str] | None = frozenset()
    zoo: bool = True
    from_demos: bool = True

    def __post_init__(self) -> None:
        module, _, name = self.class_path.partition(":")
        if not module or not name.isidentifier():
            raise ValueError(f"{self.key}: class_path must be 'module:ClassName', got {self.class_path!r}")
        if (self.config_member is None) != (self.file_format is None) or (self.schema is None) != (self.file_format is None):
            raise ValueError(f"{self.key}: a trainer names its file's member, format and schema together")
        if self.cli_options is not None and not set(self.cli_options) <= set(CLI_OPTIONS):
            raise ValueError(f"{self.key}: unknown command-line options {sorted(set(self.cli_options) - set(CLI_OPTIONS))}")
        if self.cli_options is not None and not self.is_trainer:
            raise ValueError(f"{self.key}: the command line trains and saves trainers only")

    @property
    def class_name(self) -> str:
        """The class's name (``"DecAIRL"``), as a trainer's file names it in its ``algorithm`` field."""
        return self.class_path.partition(":")[2]

    @property
    def is_trainer(self) -> bool:
        """A trainer from demonstrations (every entry's file is the package's own, saved and loaded without pickles)."""
        return self.config_member is not None and self.from_demos

    def load_class(self) -> type:
        """The class (its module imported now if it was not), checked against the entry: a trainer's ``file_layout``
        must name the entry's member and format."""
        module, _, name = self.class_path.partition(":")
        cls = getattr(importlib.import_module(module), name)
        layout = getattr(cls, "file_layout", None)
        if self.config_member is not None and (layout is None or tuple(layout[:2]) != (self.config_member, self.file_format)):
            raise RuntimeError(f"the registry's entry {self.key!r} names the file ({self.config_member!r}, "
                               f"{self.file_format!r}) but {name}.file_layout is {layout!r}")
        return cls


_S = model_schema
_FAMILY = "dec_airl.json"  # the DecAIRL family's member: which trainer a file holds is its "algorithm" field

#: every algorithm, in the order the command line and the zoo list them
ALGORITHM_TABLE: tuple[Algorithm, ...] = (
    Algorithm("dec_ppo", "sb3_decairl.dec_ppo.dec_ppo:DecPPO", "dec_ppo.json", "sb3_decairl.DecPPO/1", _S.DEC_PPO_FILE,
              cli_options=None, from_demos=False),
    Algorithm("dec_airl", "sb3_decairl.dec_airl.dec_airl:DecAIRL", _FAMILY, "sb3_decairl.DecAIRL/2", configs.DEC_AIRL_FILE,
              frozenset({"actor_obs", "gen_reward"})),
    Algorithm("ma_airl", "sb3_decairl.baselines.ma_airl.ma_airl:MAAIRL", _FAMILY, "sb3_decairl.DecAIRL/2",
              configs.DEC_AIRL_FILE, frozenset({"gen_reward"})),
    Algorithm("dec_gail", "sb3_decairl.baselines.dec_gail.dec_gail:DecGAIL", _FAMILY, "sb3_decairl.DecGAIL/1",
              configs.DEC_GAIL_FILE, frozenset({"actor_obs"})),
    Algorithm("co_gail", "sb3_decairl.baselines.co_gail.co_gail:CoGAIL", "co_gail.json", "sb3_decairl.CoGAIL/1",
              configs.CO_GAIL_FILE),
    Algorithm("bc", "sb3_decairl.baselines.bc.bc:BC", "bc.json", "sb3_decairl.BC/1", configs.BC_FILE),
    Algorithm("supersuit_ppo", "sb3_decairl.baselines.supersuit_ppo:SuperSuitPPO", "supersuit_ppo.json",
              "sb3_decairl.SuperSuitPPO/1", configs.SUPERSUIT_PPO_FILE, frozenset({"gen_reward"})),
)
_BY_KEY = {a.key: a for a in ALGORITHM_TABLE}
_BY_CLASS_NAME = {a.class_name: a for a in ALGORITHM_TABLE}
if len(_BY_KEY) != len(ALGORITHM_TABLE) or len(_BY_CLASS_NAME) != len(ALGORITHM_TABLE):
    raise RuntimeError("two entries of the algorithm registry share a key or a class name")


def get(key: str) -> Algorithm:
    """The entry of an algorithm key (``"dec_airl"``).

    :raises KeyError: for an unknown key
    """
    return _BY_KEY[key]


def by_class_name(name: str) -> Algorithm | None:
    """The entry of a class name (``"MAAIRL"``), ``None`` if no algorithm has it."""
    return _BY_CLASS_NAME.get(name)


def trainers() -> tuple[Algorithm, ...]:
    """The trainers from demonstrations with files of their own (what :func:`~sb3_decairl.algorithms.load_trainer`
    loads), in the table's order."""
    return tuple(a for a in ALGORITHM_TABLE if a.is_trainer)


def cli_algorithms() -> tuple[Algorithm, ...]:
    """What ``sb3-decairl train --algo`` offers."""
    return tuple(a for a in ALGORITHM_TABLE if a.cli_options is not None)


def zoo_algorithms() -> tuple[Algorithm, ...]:
    """What the rl-zoo3 plug-in offers."""
    return tuple(a for a in ALGORITHM_TABLE if a.zoo)


def owners_of_member(member: str) -> tuple[Algorithm, ...]:
    """The trainers whose files hold ``member`` (several for the DecAIRL family's)."""
    return tuple(a for a in trainers() if a.config_member == member)


def config_members() -> tuple[str, ...]:
    """The trainers' JSON members, each once, in the table's order."""
    return tuple(dict.fromkeys(a.config_member for a in trainers() if a.config_member is not None))


def file_formats() -> tuple[str, ...]:
    """The trainers' file formats, each once."""
    return tuple(dict.fromkeys(a.file_format for a in trainers() if a.file_format is not None))


_classes_imported = False


def import_model_classes() -> None:
    """Import every registered algorithm's class, so that the policies and buffers their modules register are in the
    persistence layer's class table (a file may name any of them). Handed to
    :func:`~sb3_decairl.persistence.classes.add_model_class_source` by :func:`install`; cheap after its first call."""
    global _classes_imported
    if _classes_imported:
        return
    _classes_imported = True  # first: a module imported below that reads the class table comes back here and returns
    try:
        for algorithm in ALGORITHM_TABLE:
            algorithm.load_class()
    except BaseException:
        _classes_imported = False
        raise


def install() -> None:
    """Hand the persistence layer what it needs from the table (idempotent): each format's schema to
    :func:`~sb3_decairl.persistence.schema.register_schema`, :func:`import_model_classes` to
    :func:`~sb3_decairl.persistence.classes.add_model_class_source`."""
    for algorithm in ALGORITHM_TABLE:
        assert algorithm.file_format is not None and algorithm.schema is not None
        model_schema.register_schema(algorithm.file_format, algorithm.schema)
    classes.add_model_class_source(import_model_classes)


install()
