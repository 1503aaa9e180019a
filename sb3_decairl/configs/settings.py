"""The machinery of the trainers' typed configs: a :func:`setting` is a dataclass field that carries, besides its
default, its check (type and range, with the constructor's error types and messages), its entry in the file schema
(derived from the same type and range) and its value for files that predate it; :class:`TrainerConfig` is the base of
the configs (:mod:`sb3_decairl.configs`).

The contract of a config class (one per algorithm):

- each field is a setting of the trainer that its file stores: the constructor takes it under the same name and
  default (``tests/test_configs.py`` compares the signatures), :meth:`TrainerConfig.from_kwargs` checks it there,
  ``_config`` writes it (:meth:`TrainerConfig.json_of`) and ``_from_config`` reads it back
  (:meth:`TrainerConfig.kwargs_of_file`);
- its schema entry, checked when a file is read before anything is built (:mod:`sb3_decairl.persistence.schema`), is
  :meth:`TrainerConfig.schema_fields`'s: required when the field has no ``file_default`` (every file of the format
  has it), optional otherwise;
- a check stricter than the schema's closed range (a learning rate ``> 0``, ``uniform_negatives < 1``) is the
  constructor's alone: the schema checks the type and the bounds (its messages say ``>= 0``), and a file holding the
  value is refused when the trainer is built from it.

Adding a setting is one field here and one keyword argument of the constructor.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, TypeVar

import numpy as np

from sb3_decairl.common.validation import check_float, check_int
from sb3_decairl.persistence.schema import FileSchema
from sb3_decairl.persistence.specs import Bool, Int, Nullable, Real, Record, Spec, Text

__all__ = ["REQUIRED", "Setting", "TrainerConfig", "bool_setting", "choice_setting", "file_schema", "float_setting",
           "int_setting", "setting"]


class _Required:
    """The ``file_default`` of a setting every file of its format holds."""

    def __repr__(self) -> str:
        return "REQUIRED"


#: ``file_default`` of a setting that every file of the format holds (its schema entry is required)
REQUIRED: Any = _Required()

_T = TypeVar("_T", bound="TrainerConfig")


@dataclasses.dataclass(frozen=True)
class Setting:
    """What a config field carries besides its default (``dataclasses.field(metadata={"setting": ...})``).

    :param check: ``(name, value) -> value``, the value checked and normalized (``int``, ``float``, ``bool``); raises
        ``TypeError`` / ``ValueError`` naming the setting
    :param spec: the field's entry in the file schema
    :param file_default: the value for a file that lacks the field (written before it existed): a value, a callable
        ``(file's settings) -> value`` (a value derived from a key of an earlier form), or :data:`REQUIRED`
    :param attribute: the trainer keeps the value as an attribute of that name (``False``: a part of the trainer
        keeps it, e.g. ``gen_reward`` its discriminator, and a read-only property gives it)
    """

    check: Callable[[str, Any], Any]
    spec: Spec
    file_default: Any = REQUIRED
    attribute: bool = True

    def value_of_file(self, name: str, config: Mapping[str, Any]) -> Any:
        """The field's value in a file's settings: the file's, else the file default."""
        if name in config:
            return config[name]
        if self.file_default is REQUIRED:
            raise KeyError(name)  # the schema refuses such a file first
        return self.file_default(config) if callable(self.file_default) else self.file_default


def setting(default: Any, check: Callable[[str, Any], Any], spec: Spec, *, file_default: Any = REQUIRED,
            attribute: bool = True) -> Any:
    """A config field: ``default`` and its :class:`Setting` (see there for the other arguments)."""
    return dataclasses.field(default=default, metadata={"setting": Setting(check, spec, file_default, attribute)})


def _nullable(check: Callable[[str, Any], Any], spec: Spec, nullable: bool) -> tuple[Callable[[str, Any], Any], Spec]:
    if not nullable:
        return check, spec
    return (lambda name, value: None if value is None else check(name, value)), Nullable(spec)


def int_setting(default: int | None, *, minimum: int | None = None, maximum: int | None = None,
                nullable: bool = False, file_default: Any = REQUIRED) -> Any:
    """An int in ``[minimum, maximum]`` (:func:`~sb3_decairl.common.validation.check_int`; schema ``Int``)."""
    check, spec = _nullable(lambda name, value: check_int(name, value, minimum=minimum, maximum=maximum),
                            Int(minimum, maximum), nullable)
    return setting(default, check, spec, file_default=file_default)


def float_setting(default: float | None, *, minimum: float | None = None, maximum: float | None = None,
                  strict_minimum: bool = False, below_maximum: str | None = None, nullable: bool = False,
                  file_default: Any = REQUIRED) -> Any:
    """A finite number in ``[minimum, maximum]`` (:func:`~sb3_decairl.common.validation.check_float`; schema ``Real``
    on the closed range).

    :param strict_minimum: the constructor refuses ``minimum`` itself (the schema does not; see the module docstring)
    :param below_maximum: the constructor refuses ``maximum`` itself, with this reason in its message
        (``"{name} must be below {maximum} ({reason}), got {value!r}"``)
    :param nullable: ``None`` is a value too (schema ``Nullable``)
    """

    def check(name: str, value: Any) -> float:
        out = check_float(name, value, minimum=minimum, maximum=maximum, strict_minimum=strict_minimum)
        if below_maximum is not None and maximum is not None and value >= maximum:
            raise ValueError(f"{name} must be below {maximum:g} ({below_maximum}), got {value!r}")
        return out

    check, spec = _nullable(check, Real(minimum, maximum), nullable)
    return setting(default, check, spec, file_default=file_default)


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a bool, got {value!r}")
    return bool(value)


def bool_setting(default: bool, *, file_default: Any = REQUIRED) -> Any:
    """``True`` or ``False`` (numpy's bool too; ``0``, ``"no"`` refused with a ``TypeError``; schema ``Bool``)."""
    return setting(default, _check_bool, Bool(), file_default=file_default)


def choice_setting(default: str | None, choices: Sequence[str], *, none_is: str | None = None,
                   refusal: str | None = None, file_default: Any = REQUIRED, attribute: bool = True) -> Any:
    """One of the strings ``choices`` (a ``ValueError`` naming them; schema ``Text(choices)``).

    :param none_is: the choice ``None`` stands for (a default that the constructor resolves, ``None`` in its signature)
    :param refusal: the message of a refusal, formatted with ``value`` (default: ``"{name} must be one of {choices},
        got {value!r}"``)
    :param attribute: see :class:`Setting`
    """
    choices = tuple(choices)

    def check(name: str, value: Any) -> str:
        if value is None and none_is is not None:
            return none_is
        if not isinstance(value, str) or value not in choices:
            raise ValueError(refusal.format(value=value) if refusal is not None
                             else f"{name} must be one of {choices}, got {value!r}")
        return value

    return setting(default, check, Text(choices), file_default=file_default, attribute=attribute)


def _settings(cls: type) -> list[tuple[str, Setting]]:
    return [(f.name, f.metadata["setting"]) for f in dataclasses.fields(cls) if "setting" in f.metadata]


@dataclasses.dataclass(frozen=True)
class TrainerConfig:
    """Base of the trainers' configs (see the module docstring for the contract). An instance holds checked values:
    building one (``DecAIRLConfig(demo_batch_size=512)``) runs every field's check, as the trainer's constructor does.
    """

    #: where every file of the format holds every field (a format of its own, with no earlier files): the schema
    #: entries are all required, whatever the fields' ``file_default``
    every_file_has_every_field: ClassVar[bool] = False

    def __post_init__(self) -> None:
        for name, spec in _settings(type(self)):
            object.__setattr__(self, name, spec.check(name, getattr(self, name)))

    # ------------------------------------------------------------------ the constructor's side
    @classmethod
    def from_kwargs(cls: type[_T], kwargs: Mapping[str, Any]) -> _T:
        """The config of a constructor's arguments: each field from ``kwargs`` (the constructor's ``locals()``; other
        names are left out), its default where absent, checked.

        :raises TypeError: a value of the wrong type, naming the setting
        :raises ValueError: a value out of range, naming the setting
        """
        return cls(**{name: kwargs[name] for name, _ in _settings(cls) if name in kwargs})

    @classmethod
    def check_settings(cls, **values: Any) -> dict[str, Any]:
        """Some fields checked alone (a subclass's own arguments, checked before its base's constructor runs)."""
        specs = dict(_settings(cls))
        return {name: specs[name].check(name, value) for name, value in values.items()}

    def apply_to(self, obj: Any) -> None:
        """Keep each field on ``obj`` as the attribute of its name (fields with ``attribute=False`` left out)."""
        for name, spec in _settings(type(self)):
            if spec.attribute:
                setattr(obj, name, getattr(self, name))

    def to_dict(self) -> dict[str, Any]:
        """The fields, name -> value, in the class's order."""
        return {name: getattr(self, name) for name, _ in _settings(type(self))}

    # ------------------------------------------------------------------ the file's side
    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """The settings' names, in the class's order."""
        return tuple(name for name, _ in _settings(cls))

    @classmethod
    def json_of(cls, trainer: Any) -> dict[str, Any]:
        """What a trainer's file stores of its settings: each field's current value on ``trainer`` (the attribute,
        or the property, of its name), in the class's order."""
        return {name: getattr(trainer, name) for name, _ in _settings(cls)}

    @classmethod
    def kwargs_of_file(cls, config: Mapping[str, Any]) -> dict[str, Any]:
        """The constructor arguments of a file's settings: each field the file's (checked by the schema), or, for a
        file that predates it, its ``file_default``."""
        return {name: spec.value_of_file(name, config) for name, spec in _settings(cls)}

    @classmethod
    def schema_fields(cls) -> tuple[dict[str, Spec], dict[str, Spec]]:
        """The file schema's entries of the settings: ``(required, optional)``, name -> spec."""
        required: dict[str, Spec] = {}
        optional: dict[str, Spec] = {}
        for name, spec in _settings(cls):
            every_file = cls.every_file_has_every_field or spec.file_default is REQUIRED
            (required if every_file else optional)[name] = spec.spec
        return required, optional


def file_schema(config_class: type[TrainerConfig], fields: Record,
                checks: tuple[Any, ...]) -> FileSchema:
    """A format's schema: the record of the file's other ``fields`` with the settings' entries of ``config_class``
    (:meth:`~sb3_decairl.configs.settings.TrainerConfig.schema_fields`), and the checks across fields."""
    required, optional = config_class.schema_fields()
    shared = (set(required) | set(optional)) & (set(fields.required) | set(fields.optional))
    if shared:
        raise RuntimeError(f"{config_class.__name__}'s settings {sorted(shared)} are fields of the file's record too")
    # the format first, then the settings (a file missing several is told the first setting it lacks, as before)
    first = {key: spec for key, spec in fields.required.items() if key == "format"}
    return Record({**first, **required, **fields.required}, {**fields.optional, **optional}, extra=fields.extra), checks
