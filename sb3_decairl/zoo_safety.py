"""No code from a log folder runs through ``python -m sb3_decairl.zoo``.

rl-zoo3's ``enjoy`` and ``record_video`` read a run's ``config.yml`` and ``args.yml`` with PyYAML's unsafe loader
(a ``!!python/object/apply:os.system`` tag runs) and ``eval()`` a string ``normalize:`` value. Within
:func:`safe_zoo_log_files` they read them with :class:`ZooLogLoader` instead: the safe loader plus the two Python tags
rl-zoo3 itself writes (``OrderedDict`` and ``tuple``); any other Python tag, and a ``normalize`` string that is not a
plain literal, stop the command with a message. Where rl-zoo3 unpickles ``vecnormalize.pkl`` it warns first.
"""

from __future__ import annotations

import ast
import collections
import contextlib
import warnings
from collections.abc import Iterator
from typing import Any

import yaml


class UnsafeZooFile(Exception):
    """A zoo log file holds something that would run code when rl-zoo3 reads it."""


class ZooLogLoader(yaml.SafeLoader):
    """PyYAML's safe loader, plus ``OrderedDict`` and ``tuple`` (what rl-zoo3 writes in ``config.yml`` / ``args.yml``)."""

    def get_single_data(self) -> Any:
        try:
            data = super().get_single_data()
        except yaml.constructor.ConstructorError as error:
            raise UnsafeZooFile(
                f"{getattr(self, 'name', 'a zoo log file')}: {error.problem}; refused (this package reads the zoo's "
                "files with a safe loader: only the OrderedDict and tuple tags rl-zoo3 writes are taken)"
            ) from None
        normalize = data.get("normalize") if isinstance(data, dict) else None
        if isinstance(normalize, str):
            try:
                ast.literal_eval(normalize)
            except (ValueError, SyntaxError):
                raise UnsafeZooFile(
                    f"{getattr(self, 'name', 'a zoo log file')}: normalize is {normalize!r}, which rl-zoo3 would eval(); "
                    "refused (write it as a mapping, e.g. {norm_obs: true, norm_reward: false})"
                ) from None
        return data


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> collections.OrderedDict:
    pairs = loader.construct_sequence(node.value[0], deep=True) if isinstance(node, yaml.SequenceNode) else []
    return collections.OrderedDict((key, value) for key, value in pairs)


ZooLogLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)
ZooLogLoader.add_constructor("tag:yaml.org,2002:python/tuple",
                             lambda loader, node: tuple(loader.construct_sequence(node, deep=True)))


@contextlib.contextmanager
def safe_zoo_log_files() -> Iterator[None]:
    """Within the block, rl-zoo3 reads YAML with :class:`ZooLogLoader` wherever it asks for the unsafe loader, and
    warns before it unpickles ``VecNormalize`` statistics."""
    import rl_zoo3.utils
    from stable_baselines3.common.vec_env import VecNormalize

    class WarningVecNormalize(VecNormalize):
        @classmethod
        def load(cls, load_path: str, venv: Any) -> VecNormalize:  # type: ignore[override]
            warnings.warn(
                f"rl-zoo3 unpickles {load_path} (VecNormalize.load): load only log folders you made yourself or trust. "
                "DecAIRL files hold their observation statistics themselves (sb3_decairl.DecAIRL.load reads them "
                "without a pickle)",
                stacklevel=2,
            )
            return VecNormalize.load(load_path, venv)

    saved = (yaml.UnsafeLoader, rl_zoo3.utils.VecNormalize)
    yaml.UnsafeLoader = ZooLogLoader  # rl-zoo3 looks the loader up at each call: yaml.load(f, Loader=yaml.UnsafeLoader)
    rl_zoo3.utils.VecNormalize = WarningVecNormalize
    try:
        yield
    finally:
        yaml.UnsafeLoader, rl_zoo3.utils.VecNormalize = saved
