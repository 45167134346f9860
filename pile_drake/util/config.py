"""Shared behaviour of the configuration dataclasses (YAML-loadable, validated, picklable
as plain dicts).

Every field of every configuration dataclass is checked against its declared type
(an ``int`` field holds an integer, not ``2.5`` nor ``True``; a ``float`` field a finite
number) and against the class's :class:`Range` for it, with the field named in the
message: a value the physics cannot take (a negative friction aborts Chipmunk) stops
before any work, as one line.
"""

import contextlib
import contextvars
import copy
import dataclasses
import math
import numbers
import re
import typing


@dataclasses.dataclass(frozen=True)
class Range:
    """The values a numeric field may take: ``lo`` to ``hi`` (None: unbounded), the lower
    end excluded with ``lo_open``."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False

    def __contains__(self, value) -> bool:
        if self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo):
            return False
        return self.hi is None or value <= self.hi

    def __str__(self) -> str:
        if self.hi is None:
            return f"{'>' if self.lo_open else '>='} {_bound(self.lo)}"
        if self.lo is None:
            return f"<= {_bound(self.hi)}"
        return f"in {'(' if self.lo_open else '['}{_bound(self.lo)}, {_bound(self.hi)}]"


def _bound(x) -> str:
    """A range's end as a user writes it: an integer in full (a seed's 2**63 - 1, not
    9.22337e+18), a number in its shortest form."""
    return str(x) if isinstance(x, int) else f"{x:g}"


POSITIVE = Range(0.0, lo_open=True)
NON_NEGATIVE = Range(0.0)
SEED = Range(0, 2**63 - 1)  # numpy seeds are non-negative integers


class Validated:
    """Dataclass mixin: ``validate()`` runs on construction. Drake's YAML loader sets
    fields after construction, so loaders call ``validate()`` again once loaded.

    A subclass lists the allowed values of its numeric fields in ``RANGES`` (a class
    attribute, field name -> :class:`Range`), and names the float fields that may be
    infinite in ``INFINITE_OK``; its ``validate()`` calls ``super().validate()`` (the type
    and range checks of every field) before its own checks between fields.

    ``to_dict()`` / ``from_dict()`` turn a configuration into nested plain dicts and back:
    the form worker processes receive (picklable, Drake-free) and dataset attributes store."""

    RANGES = {}
    INFINITE_OK = ()

    def __post_init__(self):
        self.validate()

    def __setattr__(self, name, value):
        if self.__dict__.get("_sealed", False):
            raise AttributeError(
                f"{type(self).__name__} is immutable once built: cannot set {name!r}; "
                f"build a changed one with dataclasses.replace(...)"
            )
        object.__setattr__(self, name, value)

    def validate(self) -> None:
        """Raise ValueError naming the first field of a wrong type or out of range."""
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            check_value(
                f"{type(self).__name__}.{f.name}",
                getattr(self, f.name),
                hints.get(f.name),
                self.RANGES.get(f.name),
                f.name in self.INFINITE_OK,
            )

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict):
        """Rebuild from :meth:`to_dict`'s output, nested dataclass fields included. A key
        that is not a field raises ValueError naming it."""
        return _from_dict(cls, data)


# Set while a loader (Drake's yaml_load_typed) fills the fields of freshly built objects.
_FILLING = contextvars.ContextVar("pile_drake_filling", default=False)


@contextlib.contextmanager
def filling():
    """Within this context a :class:`Sealed` object is neither validated nor sealed when
    constructed, so that a loader can set its fields one by one; whoever opened the
    context validates the result and calls :func:`seal` once it is filled."""
    token = _FILLING.set(True)
    try:
        yield
    finally:
        _FILLING.reset(token)


class Sealed(Validated):
    """A :class:`Validated` dataclass that is immutable once built: construction (and so
    ``dataclasses.replace``) validates it and seals it, and every configuration under it
    (nested ones, copied first so that a caller's object stays its own); assigning a
    field then raises AttributeError. Under :func:`filling` construction does neither."""

    def __post_init__(self):
        if _FILLING.get():
            return
        self.validate()
        seal(self)


def seal(obj) -> None:
    """Make ``obj`` (a :class:`Validated` dataclass) and every Validated configuration in
    its fields refuse assignment; an unsealed nested one is replaced by a sealed copy."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, Validated) and not value.__dict__.get("_sealed", False):
            value = copy.deepcopy(value)
            seal(value)
            object.__setattr__(obj, f.name, value)
    object.__setattr__(obj, "_sealed", True)


def variant_options(kind) -> tuple:
    """The dataclasses of a ``typing.Union`` of dataclasses (a YAML variant field: the
    first is the default, the others are written with a tag, ``!Name {...}``), else ()."""
    if typing.get_origin(kind) is typing.Union:
        options = typing.get_args(kind)
        if all(dataclasses.is_dataclass(o) for o in options):
            return options
    return ()


def check_value(where: str, value, kind, allowed: "Range | None" = None, infinite_ok: bool = False) -> None:
    """Raise ValueError if ``value`` is not of type ``kind`` (bool, int, float, str, a
    list of those) or lies outside ``allowed``; ``where`` names it in the message."""
    if kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"{where} must be true or false, got {value!r}")
        return
    if kind is str:
        if not isinstance(value, str):
            raise ValueError(f"{where} must be a string, got {value!r}")
        return
    if kind in (int, float):
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{where} must be {'an integer' if kind is int else 'a number'}, got {value!r}")
        if kind is int and not (isinstance(value, numbers.Integral) or float(value).is_integer()):
            raise ValueError(f"{where} must be an integer, got {value!r}")
        if math.isnan(value) or (math.isinf(value) and not infinite_ok):
            raise ValueError(f"{where} must be finite, got {value!r}")
        if allowed is not None and value not in allowed:
            raise ValueError(f"{where} must be {allowed}, got {value!r}")
        return
    if typing.get_origin(kind) is list:
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{where} must be a list, got {value!r}")
        (item,) = typing.get_args(kind)
        for i, v in enumerate(value):
            check_value(f"{where}[{i}]", v, item, allowed, infinite_ok)


# A number as people write it that YAML 1.1 (PyYAML) reads as a string: 1e12, 1E-3, +2e5
# (without a dot or a signed exponent); YAML 1.2 and Drake's typed loader read it as a float.
_EXPONENT_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")


def yaml_number(value, kind):
    """``value`` of a parsed YAML document, read as the number it is where a float field
    holds one: PyYAML's string ``'1e12'`` is the float 1e12. An integer field is written
    in digits (the typed loader reads ``1e3`` as no integer): ValueError saying so."""
    if kind in (int, float) and isinstance(value, str) and _EXPONENT_NUMBER.fullmatch(value.strip()):
        if kind is int:
            raise ValueError(f"must be an integer written in digits, got {value!r}")
        return float(value)
    return value


def check_mapping(cls, data, where: str = "") -> None:
    """Check plain data (e.g. a parsed YAML document) against the fields of dataclass
    ``cls`` before building one: it must be a mapping; every key a field (nested ones
    too); every value of its field's type and range. Raises ValueError naming the key by
    its dotted path (``pile.friction``)."""
    if not isinstance(data, dict):
        raise ValueError(
            f"{where.rstrip('.') or 'the document'} must be a mapping of {cls.__name__} fields, "
            f"got {type(data).__name__} {data!r}"[:300]
        )
    fields = {f.name for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    for key, value in data.items():
        if key not in fields:
            # repr: a key is the user's text, and a newline in it would break the one-line message
            path = f"{where}{key}"
            has = f"has the fields {', '.join(sorted(fields))}" if fields else "has no fields"
            raise ValueError(f"unknown key {path!r} ({cls.__name__} {has})")
        kind = hints[key]
        options = variant_options(kind)
        if options:
            tags = " or ".join(f"!{o.__name__}" for o in options)
            if not isinstance(value, dict):
                raise ValueError(
                    f"'{where}{key}' must be a mapping, {tags} {{...}} (the first the default, "
                    f"untagged), got {value!r}"[:300]
                )
            tag = value.get("_tag")
            chosen = options[0] if tag is None else next((o for o in options if f"!{o.__name__}" == tag), None)
            if chosen is None:
                raise ValueError(f"'{where}{key}' is {tags}, not {tag}")
            check_mapping(chosen, {k: v for k, v in value.items() if k != "_tag"}, f"{where}{key}.")
        elif dataclasses.is_dataclass(kind):
            check_mapping(kind, value, f"{where}{key}.")
        else:
            try:
                value = yaml_number(value, kind)
            except ValueError as err:
                raise ValueError(f"'{where}{key}' {err}") from None
            check_value(
                f"'{where}{key}'",
                value,
                kind,
                getattr(cls, "RANGES", {}).get(key),
                key in getattr(cls, "INFINITE_OK", ()),
            )


def _from_dict(cls, data: dict):
    if not isinstance(data, dict):
        raise ValueError(f"{cls.__name__} must be a mapping of its fields, got {data!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ValueError(f"{cls.__name__} has no field {', '.join(map(repr, unknown))}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        kind = hints.get(name)
        if dataclasses.is_dataclass(kind) and isinstance(value, dict):
            value = _from_dict(kind, value)
        kwargs[name] = value
    return cls(**kwargs)
