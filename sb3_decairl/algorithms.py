"""The package's trainers by name (the CLI's ``--algo``, the zoo's keys), and loading any saved trainer.

Every trainer's file says what it holds (a JSON member naming its format and, for the DecAIRL family, the class),
so :func:`load_trainer` picks the class from the file without unpickling anything.
"""

from __future__ import annotations

import os
import zipfile
from typing import Any

#: algorithm key -> class name (in ``sb3_decairl`` or ``sb3_decairl.baselines``)
ALGORITHMS: dict[str, str] = {
    "dec_airl": "DecAIRL",
    "ma_airl": "MAAIRL",
    "co_gail": "CoGAIL",
    "bc": "BC",
    "supersuit_ppo": "SuperSuitPPO",
}
#: the JSON member that names each file format
_CONFIG_MEMBERS = {"dec_airl.json": None, "co_gail.json": "CoGAIL", "bc.json": "BC", "supersuit_ppo.json": "SuperSuitPPO"}


def algorithm_class(name: str) -> type:
    """The trainer class of an algorithm key (``"dec_airl"``, ``"ma_airl"``, ...) or class name (``"MAAIRL"``)."""
    import sb3_decairl
    from sb3_decairl import baselines

    class_name = ALGORITHMS.get(name, name)
    if class_name not in ALGORITHMS.values():
        raise ValueError(f"unknown algorithm {name!r}; choose one of {sorted(ALGORITHMS)}")
    return getattr(sb3_decairl if class_name == "DecAIRL" else baselines, class_name)


def trainer_class_of(path: str | os.PathLike[str]) -> type:
    """The trainer class a file written by one of the trainers' ``save`` holds (read from its JSON member)."""
    from sb3_decairl.common.model_io import model_load_path, read_json_member
    from sb3_decairl.common.file_reading import open_regular_file

    path = model_load_path(path, "trainer")
    try:
        with open_regular_file(path, "trainer file") as stream, zipfile.ZipFile(stream) as archive:
            names = set(archive.namelist())
            for member, class_name in _CONFIG_MEMBERS.items():
                if member in names:
                    if class_name is None:
                        # only the class name is read here; the class's load checks the whole file against its schema
                        config = read_json_member(archive, member, str(path), check_schema=False)
                        class_name = config.get("algorithm", "DecAIRL") if isinstance(config, dict) else None
                    if class_name not in ALGORITHMS.values():
                        raise ValueError(f"{str(path)!r} names an unknown trainer {class_name!r}")
                    return algorithm_class(class_name)
    except zipfile.BadZipFile as error:
        raise ValueError(f"{str(path)!r} is not a trainer file (not a zip: {error})") from error
    raise ValueError(f"{str(path)!r} is not a file written by a trainer's save (none of {sorted(_CONFIG_MEMBERS)} in it)")


def load_trainer(path: str | os.PathLike[str], env: Any = None, demos: Any = None, **kwargs: Any) -> Any:
    """Load whichever trainer ``path`` holds (DecAIRL, MAAIRL, CoGAIL, BC or SuperSuitPPO) with its class's ``load``.

    :param path: the zip
    :param env: env to continue training on (optional for prediction)
    :param demos: demonstrations to continue training with (optional)
    :param kwargs: further arguments of the class's ``load``
    """
    return trainer_class_of(path).load(path, env=env, demos=demos, **kwargs)
