"""The package's trainers by name (the CLI's ``--algo``, the zoo's keys), and loading any saved trainer.

The names, classes and file formats are the registry's (:mod:`sb3_decairl.registry`); this module gives the views of
it that the package has always had. Every trainer's file says what it holds (a JSON member naming its format and,
for the DecAIRL family, the class), so :func:`load_trainer` picks the class from the file without unpickling anything.
"""

from __future__ import annotations

import os
import zipfile
from typing import Any

from sb3_decairl import registry

#: algorithm key -> class name, every trainer of the registry (``"dec_airl": "DecAIRL"``, ...)
ALGORITHMS: dict[str, str] = {a.key: a.class_name for a in registry.trainers()}


def algorithm_class(name: str) -> type:
    """The trainer class of an algorithm key (``"dec_airl"``, ``"ma_airl"``, ...) or class name (``"MAAIRL"``)."""
    entry = registry.by_class_name(ALGORITHMS.get(name, name))
    if entry is None or not entry.is_trainer:
        raise ValueError(f"unknown algorithm {name!r}; choose one of {sorted(ALGORITHMS)}")
    return entry.load_class()


def trainer_class_of(path: str | os.PathLike[str]) -> type:
    """The trainer class a file written by one of the trainers' ``save`` holds (read from its JSON member)."""
    from sb3_decairl.persistence.archive import model_load_path, open_model_archive, read_json_member

    path = model_load_path(path, "trainer")
    members = registry.config_members()
    try:
        with open_model_archive(path, "trainer file") as archive:
            names = set(archive.namelist())
            for member in members:
                if member not in names:
                    continue
                owners = registry.owners_of_member(member)
                class_name: Any = owners[0].class_name
                if len(owners) > 1:
                    # only the class name is read here; the class's load checks the whole file against its schema.
                    # Files without the field are of the member's first trainer (DecAIRL's, from before the field)
                    config = read_json_member(archive, member, str(path), check_schema=False)
                    class_name = config.get("algorithm", class_name) if isinstance(config, dict) else None
                if class_name not in ALGORITHMS.values():
                    raise ValueError(f"{str(path)!r} names an unknown trainer {class_name!r}")
                return algorithm_class(class_name)
    except zipfile.BadZipFile as error:
        raise ValueError(f"{str(path)!r} is not a trainer file (not a zip: {error})") from error
    raise ValueError(f"{str(path)!r} is not a file written by a trainer's save (none of {sorted(members)} in it)")


def load_trainer(path: str | os.PathLike[str], env: Any = None, demos: Any = None, **kwargs: Any) -> Any:
    """Load whichever trainer ``path`` holds (any of :data:`ALGORITHMS`: DecAIRL, MAAIRL, DecGAIL, CoGAIL, BC or
    SuperSuitPPO) with its class's ``load``.

    :param path: the zip
    :param env: env to continue training on (optional for prediction)
    :param demos: demonstrations to continue training with (optional)
    :param kwargs: further arguments of the class's ``load``
    """
    return trainer_class_of(path).load(path, env=env, demos=demos, **kwargs)
