"""The building blocks of the file schemas: a :class:`Spec` per kind of field (an int in a range, a record of named
fields, ...), whose ``check`` raises :class:`_Invalid` naming the field."""

from __future__ import annotations

import math
import reprlib
from collections.abc import Mapping, Sequence
from typing import Any


class _Invalid(Exception):
    """A field that does not have its schema's type or range (turned into the ``ValueError`` naming the file)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(field, message)
        self.field = field
        self.message = message


#: how a value is shown in a message: a few items of a container, in time that does not grow with its size
_SHOWN = reprlib.Repr()
_SHOWN.maxlist = _SHOWN.maxtuple = _SHOWN.maxdict = 8
_SHOWN.maxstring = _SHOWN.maxother = 80
_SHOWN.maxlevel = 3


def _shown(value: Any) -> str:
    """``value`` for a message, cut short (a hand-edited file can hold a huge list where a number belongs: only the
    part shown is turned into text)."""
    text = _SHOWN.repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _join(field: str, key: str | int) -> str:
    if isinstance(key, int):
        return f"{field}[{key}]"
    return f"{field}.{key}" if field else key


class Spec:
    """A field's type and range: :meth:`check` raises :class:`_Invalid` naming the field when ``value`` breaks it.

    :param expected: what the field must be, as the message says it (``"an int >= 0"``)
    """

    expected = "a value"

    def check(self, value: Any, field: str) -> None:
        """Refuse ``value`` unless it fits.

        :param value: the JSON value
        :param field: its dotted name in the member
        """
        if not self.accepts(value):
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` fits (specs with fields of their own override :meth:`check` instead)."""
        return True


def _range_text(minimum: float | None, maximum: float | None, strict: bool = False) -> str:
    def shown(bound: float) -> str:
        return str(bound) if isinstance(bound, int) else f"{bound:g}"

    if minimum is not None and maximum is not None:
        return f" in {'(' if strict else '['}{shown(minimum)}, {shown(maximum)}]"
    if minimum is not None:
        return f" {'>' if strict else '>='} {shown(minimum)}"
    if maximum is not None:
        return f" <= {shown(maximum)}"
    return ""


class Int(Spec):
    """An int (not a bool, not ``6.0``) in ``[minimum, maximum]``.

    :param minimum: the smallest value (``None``: no bound)
    :param maximum: the largest value (``None``: no bound)
    """

    def __init__(self, minimum: int | None = None, maximum: int | None = None) -> None:
        self.minimum, self.maximum = minimum, maximum
        self.expected = "an int" + _range_text(minimum, maximum)

    def accepts(self, value: Any) -> bool:
        return (isinstance(value, int) and not isinstance(value, bool)
                and (self.minimum is None or value >= self.minimum) and (self.maximum is None or value <= self.maximum))


class Real(Spec):
    """A finite number (an int or a float, not a bool) in ``[minimum, maximum]``.

    :param minimum: the smallest value (``None``: no bound)
    :param maximum: the largest value (``None``: no bound)
    :param strict: the minimum itself is refused (``> minimum``)
    :param allow_inf: ``+inf`` (written as ``{"__float__": "inf"}``) is accepted too, where it means "no limit"
    """

    def __init__(self, minimum: float | None = None, maximum: float | None = None, strict: bool = False,
                 allow_inf: bool = False) -> None:
        self.minimum, self.maximum, self.strict, self.allow_inf = minimum, maximum, strict, allow_inf
        self.expected = "a finite number" + _range_text(minimum, maximum, strict) + (" or inf" if allow_inf else "")

    def accepts(self, value: Any) -> bool:
        if self.allow_inf and value == {"__float__": "inf"}:
            return True
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        try:
            number = float(value)
        except OverflowError:  # an int too large for a float
            return False
        if not math.isfinite(number):
            return False
        if self.minimum is not None and (number <= self.minimum if self.strict else number < self.minimum):
            return False
        return self.maximum is None or number <= self.maximum


class Bool(Spec):
    """``true`` or ``false`` (the string ``"no"`` or the number ``0`` are refused, not read as truth values)."""

    expected = "true or false"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, bool)


class Text(Spec):
    """A non-empty string, one of ``choices`` when given.

    :param choices: the allowed strings (``None``: any non-empty string)
    """

    def __init__(self, choices: Sequence[str] | None = None) -> None:
        self.choices = None if choices is None else tuple(choices)
        self.expected = "a non-empty string" if choices is None else f"one of {list(self.choices)}"

    def accepts(self, value: Any) -> bool:
        return isinstance(value, str) and bool(value) and (self.choices is None or value in self.choices)


class Nullable(Spec):
    """``null`` or what ``inner`` accepts.

    :param inner: the spec of a value that is not null
    """

    def __init__(self, inner: Spec) -> None:
        self.inner = inner
        self.expected = f"null or {inner.expected}"

    def check(self, value: Any, field: str) -> None:
        if value is None:
            return
        try:
            self.inner.check(value, field)
        except _Invalid as invalid:
            if invalid.field != field:  # a field inside the value: its own message names it
                raise
            message = invalid.message  # the inner spec's own words (a class list, a range), null added
            raise _Invalid(field, "must be null or " + message[len("must "):].removeprefix("be ")
                           if message.startswith("must ") else message) from None


class ListOf(Spec):
    """A list of ``item``, of ``min_len`` to ``max_len`` entries.

    :param item: the spec of each entry
    :param min_len: the fewest entries
    :param max_len: the most entries (``None``: no bound)
    """

    def __init__(self, item: Spec, min_len: int = 0, max_len: int | None = None) -> None:
        self.item, self.min_len, self.max_len = item, min_len, max_len
        count = f"{min_len}" if max_len == min_len else f"{min_len} or more" if max_len is None else f"{min_len} to {max_len}"
        self.expected = f"a list of {count} entries, each {item.expected}"

    def check(self, value: Any, field: str) -> None:
        if not isinstance(value, list) or len(value) < self.min_len or (self.max_len is not None and len(value) > self.max_len):
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")
        for index, item in enumerate(value):
            self.item.check(item, _join(field, index))


class RealArray(Spec):
    """A number, or a list of them nested to any depth (a ``Box`` bound): finite, or infinite where ``allow_inf``.

    :param allow_inf: ``-inf`` and ``inf`` accepted (unbounded ``Box`` dimensions)
    """

    def __init__(self, allow_inf: bool = False) -> None:
        self.allow_inf = allow_inf
        self.expected = "numbers" + ("" if allow_inf else " (finite)") + " or lists of them"

    def check(self, value: Any, field: str) -> None:
        # iterative, so that a list nested ten thousand deep is refused without a RecursionError
        stack = [value]
        while stack:
            item = stack.pop()
            if isinstance(item, list):
                stack.extend(item)
            elif not self._number(item):
                raise _Invalid(field, f"must be {self.expected}, got {_shown(item)}")

    def _number(self, item: Any) -> bool:
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            return False
        try:
            number = float(item)
        except OverflowError:  # an int too large for a float
            return False
        return not math.isnan(number) and (self.allow_inf or math.isfinite(number))


class Object(Spec):
    """An object with string keys, each value ``value`` (any JSON value when ``None``).

    :param value: the spec of each value
    """

    def __init__(self, value: Spec | None = None) -> None:
        self.value = value
        self.expected = "an object" + ("" if value is None else f" of {value.expected}")

    def check(self, value: Any, field: str) -> None:
        if not isinstance(value, dict):
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")
        if self.value is not None:
            for key, item in value.items():
                self.value.check(item, _join(field, key))


class Record(Spec):
    """An object with the keys ``required``, any of ``optional``, and no others unless ``extra``.

    :param required: key -> spec, keys that must be there
    :param optional: key -> spec, keys that may be missing (files of earlier versions, defaults in the loaders)
    :param extra: other keys accepted as they are (checked by whatever reads them)
    """

    def __init__(self, required: Mapping[str, Spec], optional: Mapping[str, Spec] | None = None, extra: bool = False) -> None:
        self.required, self.optional, self.extra = dict(required), dict(optional or {}), extra
        self.expected = f"an object with the keys {sorted(self.required)}"

    def check(self, value: Any, field: str) -> None:
        if not isinstance(value, dict):
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")
        missing = [key for key in self.required if key not in value]
        if missing:
            raise _Invalid(_join(field, missing[0]), "is missing (every file of this format has it)")
        unknown = sorted(str(key) for key in value if key not in self.required and key not in self.optional)
        if unknown and not self.extra:
            raise _Invalid(field, f"has key(s) {unknown} that this format never holds (allowed: "
                                  f"{sorted({*self.required, *self.optional})})")
        for key, spec in {**self.required, **self.optional}.items():
            if key in value:
                spec.check(value[key], _join(field, key))


class OneOf(Spec):
    """What one of ``options`` accepts (the first whose check passes).

    :param options: the specs tried in turn
    :param expected: what the field must be, for the message
    """

    def __init__(self, *options: Spec, expected: str) -> None:
        self.options = options
        self.expected = expected

    def check(self, value: Any, field: str) -> None:
        for option in self.options:
            try:
                option.check(value, field)
                return
            except _Invalid:
                continue
        raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")


class Wrapped(Spec):
    """``{"<key>": inner}``, the form :func:`~sb3_decairl.persistence.values.value_to_json` gives tuples, layouts, ...

    :param key: the one key (``"__tuple__"``, ``"__agent_layout__"``, ``"__schedule__"``)
    :param inner: the spec of its value
    """

    def __init__(self, key: str, inner: Spec) -> None:
        self.key, self.inner = key, inner
        self.expected = f"{{{key!r}: {inner.expected}}}"

    def check(self, value: Any, field: str) -> None:
        if not isinstance(value, dict) or set(value) != {self.key}:
            raise _Invalid(field, f"must be {self.expected}, got {_shown(value)}")
        self.inner.check(value[self.key], field)


class ClassName(Spec):
    """``{"__class__": name}`` naming a class of ``role`` (see :func:`~sb3_decairl.persistence.classes.allowed_class_names`):
    the name, or an earlier name of it in ``CLASS_NAME_ALIASES``, must be in the role's list.

    :param role: ``"activation"``, ``"optimizer"``, ``"features_extractor"``, ``"policy"`` or ``"rollout_buffer"``
    """

    def __init__(self, role: str) -> None:
        self.role = role
        self.expected = f'{{"__class__": <a {role} class name>}}'

    def check(self, value: Any, field: str) -> None:
        from sb3_decairl.persistence.classes import CLASS_NAME_ALIASES, allowed_class_names

        allowed = allowed_class_names(self.role)
        name = value.get("__class__") if isinstance(value, dict) and set(value) == {"__class__"} else None
        stable = CLASS_NAME_ALIASES.get(name, name) if isinstance(name, str) else None
        if stable not in allowed:
            raise _Invalid(field, f'must be {{"__class__": name}} with name one of the {self.role} classes {allowed}, '
                                  f"got {_shown(value)}")
