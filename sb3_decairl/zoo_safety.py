"""No code from a log folder runs through ``python -m sb3_decairl.zoo``.

rl-zoo3's ``enjoy`` and ``record_video`` read a run's ``config.yml`` and ``args.yml`` with PyYAML's unsafe loader
(a ``!!python/object/apply:os.system`` tag runs), ``eval()`` a string ``normalize:`` value and import the classes that
entries such as ``env_wrapper: [some.module.Wrapper]`` name (``importlib.import_module``: the current folder is on
``sys.path``, so a module inside the log folder itself is importable). Within :func:`safe_zoo_log_files` they read
those files with :class:`ZooLogLoader` instead, which stops the command with a one-line message (a
:class:`RefusedZooFile`) naming the file for:

- a Python tag other than the two rl-zoo3 itself writes (``OrderedDict`` and ``tuple``);
- a ``normalize`` string that is not a plain literal;
- an entry that names code (:data:`CODE_ENTRIES`) with a name outside :data:`ALLOWED_CODE_NAMES`, or a
  ``frame_stack`` that is not an integer;
- a file over :data:`MAX_FILE_BYTES` (refused before parsing), more than :data:`MAX_ALIASES` aliases or more than
  :data:`MAX_EXPANDED_NODES` nodes once the aliases are expanded (a "billion laughs"), an alias inside its own
  anchor, nesting deeper than Python's recursion limit, invalid YAML, several YAML documents, or a top level that is
  not a mapping.

Where rl-zoo3 unpickles ``vecnormalize.pkl`` it warns first.
"""

from __future__ import annotations

import ast
import collections
import contextlib
import io
import os
import stat
import warnings
from collections.abc import Iterator
from typing import Any

import yaml

#: the largest zoo log file read; rl-zoo3's ``config.yml`` and ``args.yml`` take a few KB
MAX_FILE_BYTES = 4 * 1024 * 1024
#: the most aliases (``*name``) a zoo log file may hold; PyYAML writes one only for an object met twice
MAX_ALIASES = 100
#: the most YAML nodes a zoo log file may hold once its aliases are expanded (a 1 KB "billion laughs" holds 10**9)
MAX_EXPANDED_NODES = 100_000

#: the entries whose values rl-zoo3 resolves to code by name: ``env_wrapper`` and ``vec_env_wrapper`` are imported
#: when ``enjoy`` / ``record_video`` build the test env (``create_test_env``), ``callback``, a dotted ``policy`` and
#: ``replay_buffer_class`` when a run is trained from them (``ExperimentManager``)
CODE_ENTRIES = ("env_wrapper", "vec_env_wrapper", "callback", "policy", "replay_buffer_class")
#: per entry of :data:`CODE_ENTRIES`, the names a zoo log file may give: the package's own VecEnv wrappers that take
#: the env as their first argument (as rl-zoo3 builds a wrapper: ``Wrapper(env, **kwargs)``), its policies, and
#: rl-zoo3's own replay buffer name. The committed ``zoo_configs/*.yml`` name no wrapper or callback, and the
#: package's callbacks need arrays or a trainer (no YAML builds them), so none is taken. A ``policy`` or
#: ``replay_buffer_class`` without a dot is an alias SB3 / rl-zoo3 look up in their own tables, never an import
ALLOWED_CODE_NAMES: dict[str, frozenset[str]] = {
    "env_wrapper": frozenset(),
    "vec_env_wrapper": frozenset({
        "sb3_decairl.common.raw_terminal_obs.KeepRawTerminalObservation",
        "sb3_decairl.baselines.latent.LatentCodeVecEnv",
        "sb3_decairl.interop.imitation.RolloutInfoVecWrapper",
    }),
    "callback": frozenset(),
    "policy": frozenset({
        "sb3_decairl.dec_ppo.policies.DecActorCriticPolicy",
        "sb3_decairl.baselines.ma_airl.policies.PerAgentCriticPolicy",
        "sb3_decairl.baselines.co_gail.policies.CoGAILPolicy",
    }),
    "replay_buffer_class": frozenset({"HerReplayBuffer"}),
}
#: the entries of :data:`CODE_ENTRIES` whose plain names (no dot) are aliases, not imports
_ALIASED_ENTRIES = ("policy", "replay_buffer_class")


class RefusedZooFile(Exception):
    """A zoo log file this package does not hand to rl-zoo3; the message names the file and why (one line)."""


class UnsafeZooFile(RefusedZooFile):
    """A zoo log file holds something that would run code when rl-zoo3 reads or uses it."""


class MalformedZooFile(RefusedZooFile):
    """A zoo log file is not one YAML mapping of bounded size (too large, an alias bomb, several documents, ...)."""


# ---------------------------------------------------------------------- reading: size, aliases, structure
def _regular_file_size(stream: Any) -> int | None:
    """The size of the regular file open as ``stream``, or ``None`` (a string, a pipe, a stream without a file)."""
    try:
        status = os.fstat(stream.fileno())
    except (AttributeError, OSError, io.UnsupportedOperation):
        return None
    return status.st_size if stat.S_ISREG(status.st_mode) else None


def _bounded_content(stream: Any, name: str) -> str | bytes:
    """The content of ``stream`` (a file rl-zoo3 opened, or a string), at most :data:`MAX_FILE_BYTES` of it.

    :raises MalformedZooFile: when the file is larger; a regular file's size is checked before it is read, any other
        stream is read no further than one character past the limit
    """
    if isinstance(stream, (str, bytes)):
        content: str | bytes = stream
    else:
        size = _regular_file_size(stream)
        if size is not None and size > MAX_FILE_BYTES:
            raise MalformedZooFile(_too_large(name, f"{size} bytes"))
        try:
            content = stream.read(MAX_FILE_BYTES + 1)
        except UnicodeDecodeError as error:  # rl-zoo3 opens the files as text: UTF-16, binary, ...
            raise MalformedZooFile(f"{name}: not UTF-8 text ({error.reason} at byte {error.start}); refused "
                                   "(rl-zoo3 writes config.yml and args.yml as UTF-8 YAML)") from None
    if len(content) > MAX_FILE_BYTES:
        raise MalformedZooFile(_too_large(name, f"more than {MAX_FILE_BYTES} characters"))
    return content


def _too_large(name: str, size: str) -> str:
    return (f"{name}: {size}, over the {MAX_FILE_BYTES // 2**20} MB this package reads of a zoo log file; refused "
            "(rl-zoo3's config.yml and args.yml take a few KB)")


def _children(node: yaml.Node) -> list[yaml.Node]:
    """The nodes directly inside ``node`` (a mapping's keys and values)."""
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    return []


def expanded_node_count(root: yaml.Node, limit: int = MAX_EXPANDED_NODES) -> int | None:
    """How many nodes ``root`` holds with every alias expanded (an aliased node counts each time it is used), counting
    no further than ``limit + 1``; ``None`` when an alias lies inside its own anchor (an endless expansion).

    It visits each distinct node once, so it takes time linear in the composed file even for an alias bomb.
    """
    sizes: dict[int, int] = {}
    ancestors: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, finished = stack.pop()
        key = id(node)
        if finished:
            ancestors.discard(key)
            sizes[key] = min(limit + 1, 1 + sum(sizes[id(child)] for child in _children(node)))
            continue
        if key in sizes:
            continue
        if key in ancestors:
            return None
        ancestors.add(key)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in ancestors:
                return None
            if id(child) not in sizes:
                stack.append((child, False))
    return sizes[id(root)]


class ZooLogLoader(yaml.SafeLoader):
    """PyYAML's safe loader, plus ``OrderedDict`` and ``tuple`` (what rl-zoo3 writes in ``config.yml`` / ``args.yml``),
    bounded in size and aliases, taking one document whose top level is a mapping, and refusing entries that name
    code outside :data:`ALLOWED_CODE_NAMES` (see the module docstring).

    :raises RefusedZooFile: from the constructor (a file too large) or from ``get_single_data``
    """

    def __init__(self, stream: Any) -> None:
        name = getattr(stream, "name", "a zoo log file")
        name = name if isinstance(name, str) else "a zoo log file"
        super().__init__(_bounded_content(stream, name))
        self.name = name
        self.aliases_seen = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        if self.check_event(yaml.AliasEvent):
            self.aliases_seen += 1
            if self.aliases_seen > MAX_ALIASES:
                raise MalformedZooFile(f"{self.name}: more than {MAX_ALIASES} YAML aliases (*name); refused (an alias "
                                       "bomb, or not a file rl-zoo3 wrote)")
        return super().compose_node(parent, index)

    def get_single_data(self) -> Any:
        node = self._single_node()
        try:
            data = self.construct_document(node) if node is not None else None
        except yaml.constructor.ConstructorError as error:
            if "could not determine a constructor" not in str(error.problem):
                raise MalformedZooFile(f"{self.name}: not valid YAML ({_problem(error)}); refused") from None
            raise UnsafeZooFile(
                f"{self.name}: {error.problem}; refused (this package reads the zoo's "
                "files with a safe loader: only the OrderedDict and tuple tags rl-zoo3 writes are taken)"
            ) from None
        except RecursionError:
            raise MalformedZooFile(f"{self.name}: nested too deeply; refused") from None
        except (ValueError, TypeError, IndexError) as error:  # a tag's value it cannot take (!!float abc, ...)
            raise MalformedZooFile(f"{self.name}: a value cannot be read ({' '.join(str(error).split())}); "
                                   "refused") from None
        if not isinstance(data, dict):
            what = "empty" if data is None else f"a {type(data).__name__}"
            raise MalformedZooFile(f"{self.name}: the top level is {what}, not a mapping; refused (rl-zoo3's "
                                   "config.yml and args.yml are one mapping)")
        check_normalize(data, self.name)
        check_code_entries(data, self.name)
        return data

    def _single_node(self) -> yaml.Node | None:
        """The file's one document, composed and bounded (aliases, their expansion, nesting)."""
        try:
            node = self.get_single_node()
        except yaml.composer.ComposerError as error:
            if "expected a single document" in str(error.context):
                raise MalformedZooFile(f"{self.name}: holds several YAML documents; refused (rl-zoo3's config.yml "
                                       "and args.yml are one mapping)") from None
            raise MalformedZooFile(f"{self.name}: not valid YAML ({_problem(error)}); refused") from None
        except yaml.YAMLError as error:
            raise MalformedZooFile(f"{self.name}: not valid YAML ({_problem(error)}); refused") from None
        except RecursionError:
            raise MalformedZooFile(f"{self.name}: nested too deeply; refused") from None
        if node is None:
            return None
        count = expanded_node_count(node)
        if count is None:
            raise MalformedZooFile(f"{self.name}: a YAML alias inside its own anchor (an endless expansion); refused")
        if count > MAX_EXPANDED_NODES:
            raise MalformedZooFile(f"{self.name}: more than {MAX_EXPANDED_NODES} YAML nodes with its aliases "
                                   "expanded; refused (an alias bomb, or not a file rl-zoo3 wrote)")
        return node


def _problem(error: yaml.YAMLError) -> str:
    """``"<problem> at line N"`` of a PyYAML error, on one line."""
    problem = getattr(error, "problem", None) or getattr(error, "context", None) or str(error)
    mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
    where = f" at line {mark.line + 1}" if mark is not None else ""
    return " ".join(f"{problem}{where}".split())


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> collections.OrderedDict:
    pairs = loader.construct_sequence(node.value[0], deep=True) if isinstance(node, yaml.SequenceNode) else []
    return collections.OrderedDict((key, value) for key, value in pairs)


ZooLogLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)
ZooLogLoader.add_constructor("tag:yaml.org,2002:python/tuple",
                             lambda loader, node: tuple(loader.construct_sequence(node, deep=True)))


# ---------------------------------------------------------------------- the entries rl-zoo3 evaluates or imports
def check_normalize(data: dict[str, Any], name: str) -> None:
    """Refuse a ``normalize`` string that is not a plain literal (rl-zoo3 would ``eval()`` it).

    :raises UnsafeZooFile: naming the file ``name`` and the value
    """
    normalize = data.get("normalize")
    if isinstance(normalize, str):
        try:
            ast.literal_eval(normalize)
        except (ValueError, SyntaxError):
            raise UnsafeZooFile(
                f"{name}: normalize is {normalize!r}, which rl-zoo3 would eval(); "
                "refused (write it as a mapping, e.g. {norm_obs: true, norm_reward: false})"
            ) from None


def code_names(value: Any) -> list[Any]:
    """The names an entry of :data:`CODE_ENTRIES` gives, as rl-zoo3 reads them: one name, a list of names, or of
    one-key mappings ``{name: kwargs}`` (each key a name); ``None`` gives none. Anything else is returned as is
    (and is no allowed name)."""
    if value is None:
        return []
    items = value if isinstance(value, list) else [value]
    names: list[Any] = []
    for item in items:
        names.extend(item.keys() if isinstance(item, dict) else [item])
    return names


def _allowed(entry: str, name: Any) -> bool:
    if not isinstance(name, str):
        return False
    if entry in _ALIASED_ENTRIES and "." not in name and name.isidentifier():
        return True
    return name in ALLOWED_CODE_NAMES[entry]


def check_code_entries(data: dict[str, Any], name: str) -> None:
    """Refuse the entries of a zoo log file that would make rl-zoo3 import code this package does not know.

    :param data: the file's top-level mapping
    :param name: the file, for the message
    :raises UnsafeZooFile: for a name outside :data:`ALLOWED_CODE_NAMES` in an entry of :data:`CODE_ENTRIES`
    :raises MalformedZooFile: for a ``frame_stack`` that is not a non-negative integer (or ``null``)
    """
    for entry in CODE_ENTRIES:
        for refused in (n for n in code_names(data.get(entry)) if not _allowed(entry, n)):
            raise UnsafeZooFile(
                f"{name}: {entry} names {refused!r}, which rl-zoo3 would import and run; refused (only the wrappers, "
                "callbacks and policies this package knows are taken: sb3_decairl.zoo_safety.ALLOWED_CODE_NAMES; run "
                "rl-zoo3's own enjoy on a folder you trust)"
            )
    frame_stack = data.get("frame_stack")
    if frame_stack is not None and (isinstance(frame_stack, bool) or not isinstance(frame_stack, int) or frame_stack < 0):
        raise MalformedZooFile(f"{name}: frame_stack is {frame_stack!r}, not a number of frames to stack (an integer "
                               ">= 0); refused")


# ---------------------------------------------------------------------- the hook into rl-zoo3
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
