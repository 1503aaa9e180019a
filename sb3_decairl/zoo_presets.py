"""The zoo configs' entries that are generated from the package's Python recipes, so each recipe is written once.

A recipe is data in Python (the feeding run: :data:`~sb3_decairl.envs.feeding.training.FEEDING_DEC_AIRL_CONFIG`, its
perception model and budget), which the package, the benchmarks and rl-zoo3 all read: rl-zoo3 through the block of
its YAML config that this module writes between a ``# BEGIN generated`` and an ``# END generated`` line. Rewrite the
blocks after changing a recipe::

    python -m sb3_decairl.zoo_presets          # rewrites the blocks of sb3_decairl/zoo_configs/ (and zoo_configs/)
    python -m sb3_decairl.zoo_presets --check  # exit 1 naming each stale block

The rest of each config file (comments, the other entries) is hand-written and left as it is.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from collections.abc import Callable
from typing import Any

from torch import nn

__all__ = ["GENERATED", "generated_block", "render_entry", "stale_blocks", "write_blocks", "zoo_entry_of_feeding_run"]

#: the shipped configs (package data) and, in a clone, the copies the README's ``--conf-file zoo_configs/...`` names
CONFIG_DIRS = (pathlib.Path(__file__).resolve().parent / "zoo_configs",
               pathlib.Path(__file__).resolve().parent.parent / "zoo_configs")


def zoo_entry_of_feeding_run() -> dict[str, Any]:
    """The zoo entry of the package's feeding run: rl-zoo3's keys (``normalize`` off: DecAIRL normalizes the
    observations itself and keeps their statistics in its own file; the budget; the policy; the demonstrations' file)
    then the perception model as ``env_kwargs`` and every DecAIRL setting of the recipe, in the recipe's order."""
    from sb3_decairl.envs.feeding.training import (
        FEEDING_DEC_AIRL_CONFIG,
        FEEDING_DEMOS_FILE,
        FEEDING_TIMESTEPS,
        FEEDING_TRAINING_ENV_KWARGS,
    )

    return {"normalize": False, "n_timesteps": FEEDING_TIMESTEPS, "policy": "DecMlpPolicy", "demos": FEEDING_DEMOS_FILE,
            "env_kwargs": dict(FEEDING_TRAINING_ENV_KWARGS), **FEEDING_DEC_AIRL_CONFIG}


#: config file name -> env id -> the function giving that entry
GENERATED: dict[str, dict[str, Callable[[], dict[str, Any]]]] = {
    "dec_airl.yml": {"sb3_decairl/Feeding-v0": zoo_entry_of_feeding_run},
}

_BEGIN = "# BEGIN generated from the package's recipe by `python -m sb3_decairl.zoo_presets`: edit the recipe, not this"
_END = "# END generated"
#: plain words YAML 1.1 reads as booleans or null (a string spelled so is quoted)
_YAML_WORDS = {"true", "false", "yes", "no", "on", "off", "y", "n", "null"}


def _scalar(value: Any) -> str:
    """One YAML scalar as rl-zoo3's ``yaml.safe_load`` reads it back (YAML 1.1 reads ``3e-05`` as a string, hence
    ``!!float``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        return f"!!float {text}" if "e" in text else text
    if isinstance(value, str):
        plain = value[:1].isalpha() and all(c.isalnum() or c in "_./-" for c in value)
        return value if plain and value.lower() not in _YAML_WORDS else "'" + value.replace("'", "''") + "'"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_scalar(v) for v in value) + "]"
    raise TypeError(f"no YAML form for {value!r} in a generated zoo entry")


def _python_literal(value: Any) -> str:
    """``policy_kwargs`` as the string rl-zoo3 evaluates (``dict(...)``, torch's ``nn.<Activation>`` classes)."""
    if isinstance(value, dict):
        return "dict(" + ", ".join(f"{k}={_python_literal(v)}" for k, v in value.items()) + ")"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_python_literal(v) for v in value) + "]"
    if isinstance(value, type) and issubclass(value, nn.Module) and getattr(nn, value.__name__, None) is value:
        return f"nn.{value.__name__}"
    if isinstance(value, (bool, int, float, str)):
        return repr(value)
    raise TypeError(f"no rl-zoo3 form for {value!r} in policy_kwargs")


def render_entry(env_id: str, entry: dict[str, Any]) -> str:
    """``entry`` as the YAML lines of the config's mapping for ``env_id`` (two-space indent, nested mappings one level
    deeper, ``policy_kwargs`` as a quoted ``dict(...)`` string)."""
    lines = [f"{env_id}:"]
    for key, value in entry.items():
        if key == "policy_kwargs":
            lines.append(f'  {key}: "{_python_literal(value)}"')
        elif isinstance(value, dict):
            lines.append(f"  {key}:")
            lines.extend(f"    {k}: {_scalar(v)}" for k, v in value.items())
        else:
            lines.append(f"  {key}: {_scalar(value)}")
    return "\n".join(lines) + "\n"


def generated_block(file_name: str) -> str:
    """The generated block of one config file, its marker lines included."""
    entries = GENERATED[file_name]
    body = "".join(render_entry(env_id, make()) for env_id, make in entries.items())
    return f"{_BEGIN}\n{body}{_END}\n"


def _split(text: str, path: pathlib.Path) -> tuple[str, str, str]:
    begin, end = text.find(_BEGIN), text.find(_END)
    if begin < 0 or end < begin:
        raise ValueError(f"{path}: no '{_BEGIN[:20]}...' / '{_END}' lines around its generated block")
    stop = end + len(_END) + (1 if text[end + len(_END): end + len(_END) + 1] == "\n" else 0)
    return text[:begin], text[begin:stop], text[stop:]


def _config_files() -> list[pathlib.Path]:
    return [d / name for d in CONFIG_DIRS if d.is_dir() for name in GENERATED if (d / name).exists()]


def stale_blocks() -> list[pathlib.Path]:
    """The config files whose generated block differs from what the recipes give now."""
    stale = []
    for path in _config_files():
        _, block, _ = _split(path.read_text(), path)
        if block != generated_block(path.name):
            stale.append(path)
    return stale


def write_blocks() -> list[pathlib.Path]:
    """Rewrite every stale generated block in place; the files rewritten."""
    from sb3_decairl.common.files import atomic_write

    written = []
    for path in stale_blocks():
        head, _, tail = _split(path.read_text(), path)
        atomic_write(path, (head + generated_block(path.name) + tail).encode())
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report stale blocks (exit 1 if any)")
    args = parser.parse_args(argv)
    if args.check:
        stale = stale_blocks()
        for path in stale:
            print(f"{path}: its generated block is stale; run python -m sb3_decairl.zoo_presets")
        return 1 if stale else 0
    for path in write_blocks():
        print(f"rewrote the generated block of {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
