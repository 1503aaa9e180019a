"""The package's model files, one format for every trainer, ``LocalPolicy`` and ``DecPPO``: a zip of one JSON member
(the settings) and tensor members (the weights), read and written without pickles.

The members of a model zip are read in two ways only: JSON (``json.loads``; bytes that are not UTF-8 JSON, a
pickle say, are refused) and torch files loaded with ``torch.load(weights_only=True)`` (tensors and plain
containers only; anything else is refused by torch). Every refusal is a ``ValueError`` that names the file and
the member. Hyperparameters that are classes (activation functions, optimizers, the policy and rollout buffer
classes) are stored by name and looked up in fixed tables on load, never imported from a name in the file; the
tables hold only what the package's trainers save (:mod:`~sb3_decairl.persistence.classes`). The settings of each
format are checked against its schema (:mod:`sb3_decairl.persistence.schema`) as they are read, before anything is built from them.
"""

from __future__ import annotations

import collections
import contextlib
import io
import json
import os
import pathlib
import zipfile
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import torch as th

from sb3_decairl.common import files
from sb3_decairl.common.limits import MAX_MEMBER_BASE, MAX_MEMBER_RATIO, MAX_MEMBER_RECORDS, MAX_ZIP_MEMBERS
from sb3_decairl.persistence.reading import open_regular_file, zip_entries_declared
from sb3_decairl.persistence.tensors import check_model_tensors

_PICKLE_MAGIC = b"\x80"

#: the suffix a model file gets when its name has none (SB3's rule)
MODEL_SUFFIX = ".zip"


def model_save_path(path: str | os.PathLike[str]) -> pathlib.Path:
    """Where a model saved to ``path`` is written: SB3's rule, ``.zip`` appended only when the name has no suffix
    (``"model"`` -> ``model.zip``; ``"model.v2"``, ``"run.1"`` and ``"model.zip"`` as given).

    Every trainer, :class:`~sb3_decairl.dec_ppo.LocalPolicy`, DecPPO and the command line follow it, and
    :func:`model_load_path` finds what it names.

    :param path: the path given to ``save``
    """
    target = pathlib.Path(path)
    return target if target.suffix else target.with_name(target.name + MODEL_SUFFIX)


def model_load_path(path: str | os.PathLike[str], kind: str = "model") -> pathlib.Path:
    """The file ``load(path)`` opens: ``path`` itself, or ``path`` + ``.zip`` when only that exists (SB3's rule), so
    ``load(p)`` opens what ``save(p)`` wrote (see :func:`model_save_path`).

    :param path: the path given to ``load``
    :param kind: what the file holds, for the messages
    :raises FileNotFoundError: when neither exists
    :raises ValueError: for a directory
    """
    target = pathlib.Path(path)
    if not target.exists():
        with_suffix = target.with_name(target.name + MODEL_SUFFIX)
        if with_suffix.exists():
            target = with_suffix
    if target.is_dir():
        raise ValueError(f"{str(target)!r} is a directory, not a {kind} file")
    if not target.exists():
        raise FileNotFoundError(f"no {kind} file at {str(path)!r}")
    return target


def read_json_member(archive: zipfile.ZipFile, member: str, path: str, check_schema: bool = True) -> Any:
    """The JSON content of ``member`` of ``archive`` (a ``ValueError`` naming ``path`` and ``member`` otherwise).

    Settings whose ``format`` is one the package writes are checked against that format's schema
    (:func:`~sb3_decairl.persistence.schema.check_model_config`) before they are returned, so no loader builds
    anything from a field of the wrong type or range; this is where every trainer's ``load`` (through
    :func:`read_model_file`) and ``LocalPolicy.load`` get the check.

    :param archive: the open zip
    :param member: the member's name
    :param path: the zip's path, for the messages
    :param check_schema: check the settings against their format's schema
    """
    content = _parse_json_member(archive, member, path)
    if check_schema:
        from sb3_decairl.persistence.schema import check_model_config

        check_model_config(content, path, member)
    return content


def _parse_json_member(archive: zipfile.ZipFile, member: str, path: str) -> Any:
    """The parsed JSON of ``member`` (see :func:`read_json_member`)."""
    raw = _read_member(archive, member, path)
    try:
        return json.loads(raw.decode("utf-8"))
    except RecursionError as error:  # nesting far deeper than any file the package writes
        raise ValueError(f"{path!r}: member {member!r} is JSON nested too deeply; refused") from error
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        what = "a pickle" if raw.startswith(_PICKLE_MAGIC) else "not JSON"
        raise ValueError(f"{path!r}: member {member!r} must be JSON but is {what}; refused, nothing was unpickled") from error
    except ValueError as error:  # Python's limit on the digits of an integer read from text
        raise ValueError(f"{path!r}: member {member!r} holds a value this package never writes ({error})") from error


def read_tensor_member(archive: zipfile.ZipFile, member: str, path: str) -> Any:
    """``member`` of ``archive`` read with ``torch.load(weights_only=True)`` on the CPU, its tensors and optimizer
    states checked (:func:`~sb3_decairl.persistence.tensors.check_model_tensors`: dense, contiguous, float32/float64
    where the model has floats, finite, variances and second moments >= 0, Adam's settings as the package writes
    them) before anything reads them; the storages of the member (its own zip's records) are counted before torch
    reads them.

    :param archive: the open zip
    :param member: the member's name
    :param path: the zip's path, for the messages
    """
    from sb3_decairl.persistence.tensors import check_model_tensors

    raw = _read_member(archive, member, path)
    records = zip_entries_declared(io.BytesIO(raw))
    if records is not None and records > MAX_MEMBER_RECORDS:
        raise ValueError(f"{path!r}: member {member!r} declares {records} records, more than the {MAX_MEMBER_RECORDS} "
                         "a tensor member of this package may have; refused before reading it")
    try:
        content = th.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as error:  # noqa: BLE001 - torch raises UnpicklingError, RuntimeError, ... for unsafe content
        first_line = str(error).splitlines()[0] if str(error) else ""
        raise ValueError(
            f"{path!r}: member {member!r} must hold only tensors and plain containers (torch.load with "
            f"weights_only=True); refused, nothing was unpickled ({type(error).__name__}: {first_line})"
        ) from error
    check_model_tensors(content, path, member)
    return content


def tensors_do_not_fit(path: str | os.PathLike[str], members: Sequence[str], error: Exception) -> ValueError:
    """The ``ValueError`` for tensors that ``load_state_dict`` refuses (a wrong shape, a missing or extra key): it names
    the file and the members, where torch's ``RuntimeError`` names neither.

    :param path: the file
    :param members: the tensor members read into the model
    :param error: torch's error
    """
    return ValueError(f"{str(path)!r}: the tensors of member(s) {list(members)} do not fit the model its settings "
                      f"describe ({_torch_error_text(error)})")


#: the most characters of torch's message :func:`tensors_do_not_fit` quotes
_ERROR_TEXT_LIMIT = 600


def _torch_error_text(error: Exception) -> str:
    """torch's message in one line: ``load_state_dict`` puts a header on its first line ("Error(s) in loading
    state_dict for ...:") and what is wrong (the missing, unexpected or mis-shaped keys) on the next ones."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    text = " ".join(lines) if lines else type(error).__name__
    return text if len(text) <= _ERROR_TEXT_LIMIT else text[:_ERROR_TEXT_LIMIT] + " ..."


def check_optimizer_fits(optimizer: th.optim.Optimizer, state: Any) -> None:
    """Raise ``RuntimeError`` (which :func:`loading_from` turns into the ``ValueError`` naming the file and its tensor
    members) unless ``state``, an optimizer state dict its member's check passed, fits ``optimizer``: as many parameter
    groups and parameters, and each parameter's moments of its shape. ``Optimizer.load_state_dict`` compares only
    the numbers of parameters, and a moment of another shape fails, or broadcasts, at the first step.

    :param optimizer: the optimizer built for the model
    :param state: the saved state dict
    """
    if not isinstance(state, dict) or set(state) != {"state", "param_groups"}:
        raise RuntimeError(f"expected an optimizer state dict (the keys 'state' and 'param_groups'), got "
                           f"{sorted(state) if isinstance(state, dict) else type(state).__name__}")
    mine = [list(group["params"]) for group in optimizer.param_groups]
    saved = [list(group.get("params", [])) for group in state["param_groups"]]
    if [len(g) for g in mine] != [len(g) for g in saved]:
        raise RuntimeError(f"the optimizer state has parameter groups of {[len(g) for g in saved]} parameters, the "
                           f"model's optimizer {[len(g) for g in mine]}")
    params = {index: param for indices, group in zip(saved, mine) for index, param in zip(indices, group)}
    for index, entry in state["state"].items():
        param = params.get(index)
        if param is None:
            raise RuntimeError(f"the optimizer state holds parameter {index!r}, which none of its groups has")
        for key in ("exp_avg", "exp_avg_sq", "max_exp_avg_sq"):
            if key in entry and tuple(entry[key].shape) != tuple(param.shape):
                raise RuntimeError(f"the optimizer state of parameter {index} has {key} of shape {tuple(entry[key].shape)}, "
                                   f"its parameter {tuple(param.shape)}")


def load_optimizer_state(optimizer: th.optim.Optimizer, state: Any) -> None:
    """``optimizer.load_state_dict(state)`` after :func:`check_optimizer_fits`.

    :param optimizer: the optimizer built for the model
    :param state: the saved state dict (checked by :func:`read_tensor_member`)
    """
    check_optimizer_fits(optimizer, state)
    optimizer.load_state_dict(state)


@contextlib.contextmanager
def loading_from(path: str | os.PathLike[str], config_member: str, kind: str, tensor_members: Sequence[str]) -> Iterator[None]:
    """Within the block a trainer is built from a file's settings and tensors: whatever refuses them becomes a
    ``ValueError`` naming the file (a hand-edited value refused by the trainer's argument checks, a missing field, a
    number too large for an array, tensors that do not fit).

    :param path: the file
    :param config_member: its JSON member
    :param kind: the trainer's name, for the messages
    :param tensor_members: its tensor members, for the messages
    """
    name = str(path)
    try:
        yield
    except RuntimeError as error:  # load_state_dict: a tensor of another shape, a missing or extra key
        raise tensors_do_not_fit(path, tensor_members, error) from error
    except ValueError as error:
        if name in str(error):
            raise
        raise ValueError(f"{name!r}: {error} (member {config_member!r}, refused by {kind})") from error
    except (KeyError, TypeError, AttributeError, IndexError, OverflowError, RecursionError) as error:
        # a member edited by hand, or of another version: its settings are not those save() writes
        raise ValueError(f"{name!r}: member {config_member!r} does not hold the settings {kind}.save writes "
                         f"({type(error).__name__}: {error})") from error


def write_model_file(
    path: str | os.PathLike[str], config_member: str, config: Any, tensors: dict[str, Any]
) -> pathlib.Path:
    """Write a model's zip atomically: ``config`` as the JSON member ``config_member`` and each ``tensors`` entry as a
    ``torch.save`` member (tensors and plain containers only, so :func:`read_tensor_member` reads it back with
    ``weights_only=True``). The counterpart of :func:`read_model_file`.

    :param path: the file, named by :func:`model_save_path`'s rule; its folder is created (as SB3 does)
    :param config_member: the JSON member's name
    :param config: the settings (JSON-compatible)
    :param tensors: member name -> state dicts / tensors
    :return: the path written
    """
    target = model_save_path(path)
    for member, data in tensors.items():
        # what load would refuse (NaN weights after a diverged update, an optimizer setting load never takes) is not
        # written over a file load reads
        try:
            check_model_tensors(data, str(target), member, any_device=True)
        except ValueError as error:
            raise ValueError(f"not saved (the file at {str(target)!r}, if any, is kept): {error}; load would refuse "
                             "the file") from None
    archive = io.BytesIO()
    with zipfile.ZipFile(archive, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(config_member, json.dumps(config, indent=2))
        for member, data in tensors.items():
            buffer = io.BytesIO()
            th.save(data, buffer)
            zf.writestr(member, buffer.getvalue())
    make_parent_folder(target)
    files.atomic_write(target, archive.getvalue())  # looked up at the call: a test's fault injection reaches it
    return target


def make_parent_folder(target: pathlib.Path) -> None:
    """Create the folder of ``target`` (as SB3's ``save`` does), or raise ``NotADirectoryError`` naming the part of
    the path that is a file (``mkdir``'s ``FileExistsError`` names only that part)."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError) as error:
        blocking = next((str(p) for p in (target.parent, *target.parent.parents) if p.exists() and not p.is_dir()),
                        str(target.parent))
        raise NotADirectoryError(f"cannot write {str(target)!r}: {blocking!r} is a file, not a folder") from error


@contextlib.contextmanager
def open_model_archive(path: str | os.PathLike[str], what: str) -> Iterator[zipfile.ZipFile]:
    """The zip at ``path`` open for reading, once it is known to be a regular file (see
    :func:`~sb3_decairl.persistence.reading.open_regular_file`) whose directory holds at most
    :data:`~sb3_decairl.common.limits.MAX_ZIP_MEMBERS` members, each once: the count its end record declares is
    compared before ``zipfile`` reads the directory, and the entries read are counted again (and their names compared,
    in linear time) before any member is read. A refusal is a ``ValueError`` naming the file.

    :param path: the zip
    :param what: what it holds, for the messages (``"DecAIRL file"``)
    :raises zipfile.BadZipFile: when it is not a zip
    """
    name = str(path)
    with open_regular_file(path, what) as stream:
        declared = zip_entries_declared(stream)
        if declared is not None and declared > MAX_ZIP_MEMBERS:
            raise ValueError(f"{name!r} declares {declared} members, more than the {MAX_ZIP_MEMBERS} a {what} may "
                             "have (this package writes 2 or 3); refused before reading its directory")
        with zipfile.ZipFile(stream) as archive:
            check_archive_members(archive, name, what)
            yield archive


def check_archive_members(archive: zipfile.ZipFile, path: str, what: str = "model file") -> None:
    """Refuse a zip of more than :data:`~sb3_decairl.common.limits.MAX_ZIP_MEMBERS` members or with a member name
    twice (linear in the members).

    :param archive: the open zip
    :param path: its path, for the messages
    :param what: what it holds, for the messages
    """
    names = archive.namelist()
    if len(names) > MAX_ZIP_MEMBERS:
        raise ValueError(f"{path!r} holds {len(names)} members, more than the {MAX_ZIP_MEMBERS} a {what} may have "
                         "(this package writes 2 or 3); refused")
    duplicated = sorted(n for n, times in collections.Counter(names).items() if times > 1)
    if duplicated:
        raise ValueError(f"{path!r} has the members {duplicated} more than once; a file this package writes never does")


def read_model_file(
    path: str | os.PathLike[str],
    config_member: str,
    expected_format: str,
    kind: str,
    tensor_members: Sequence[str],
    check_config: Callable[[dict[str, Any], str], None] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """A trainer's zip: its JSON settings (a dict whose ``format`` is ``expected_format``) and its tensor members,
    without unpickling; every problem is a ``ValueError`` naming the file (and the member).

    The file is found by :func:`model_load_path`'s rule and opened only if it is a regular file (a FIFO or a device
    is refused before and after opening, so a load never blocks or reads without end).

    :param path: the zip
    :param config_member: the JSON member
    :param expected_format: the ``format`` it must name
    :param kind: the trainer's name, for the messages
    :param tensor_members: the members read with ``torch.load(weights_only=True)``
    :param check_config: called with the settings and the path before the format is compared (to refuse an
        earlier format or another class with a message of its own)
    :return: the settings and ``{member: content}``
    """
    target = model_load_path(path, kind)
    name = str(target)
    try:
        with open_model_archive(target, f"{kind} file") as archive:
            names = archive.namelist()
            if config_member not in names:
                raise ValueError(f"{name!r} is not a {kind} file written by {kind}.save (no {config_member!r})")
            if check_config is None:
                # the format first: a file of another trainer's format gets this message, not its schema's
                raw_config = _parse_json_member(archive, config_member, name)
                if not isinstance(raw_config, dict) or raw_config.get("format") != expected_format:
                    found = raw_config.get("format") if isinstance(raw_config, dict) else type(raw_config).__name__
                    raise ValueError(f"{name!r} has format {found!r}, expected {expected_format!r} (a {kind} file)")
            config = read_json_member(archive, config_member, name)
            if check_config is not None and isinstance(config, dict):
                check_config(config, name)
            if not isinstance(config, dict) or config.get("format") != expected_format:
                found = config.get("format") if isinstance(config, dict) else type(config).__name__
                raise ValueError(f"{name!r} has format {found!r}, expected {expected_format!r} (a {kind} file)")
            # (after the format: an earlier format's members get check_config's message)
            extra = sorted(set(names) - {config_member, *tensor_members})
            if extra:
                raise ValueError(f"{name!r} holds the member(s) {extra[:10]}{' ...' if len(extra) > 10 else ''}, which "
                                 f"a {kind} file never has (only {[config_member, *tensor_members]}); refused")
            tensors = {member: read_tensor_member(archive, member, name) for member in tensor_members}
    except (zipfile.BadZipFile, OSError) as error:
        raise ValueError(f"{name!r} is not a {kind} file written by {kind}.save: {error}") from error
    return config, tensors


def _read_member(archive: zipfile.ZipFile, member: str, path: str) -> bytes:
    """The bytes of ``member``, after checking its declared size from the zip directory (no zip bombs)."""
    try:
        info = archive.getinfo(member)
    except KeyError as error:
        raise ValueError(f"{path!r}: member {member!r} is missing; not a file written by this package") from error
    limit = MAX_MEMBER_BASE + MAX_MEMBER_RATIO * info.compress_size
    if info.file_size > limit:
        raise ValueError(
            f"{path!r}: member {member!r} declares {info.file_size} bytes from {info.compress_size} compressed, "
            f"more than the {limit} this package's files can hold; refused before reading"
        )
    try:
        return archive.read(member)
    except (zipfile.BadZipFile, EOFError, OSError, NotImplementedError, RuntimeError) as error:
        raise ValueError(f"{path!r}: member {member!r} cannot be read ({type(error).__name__}: {error})") from error
