"""Shared behaviour of the configuration dataclasses (YAML-loadable, validated, picklable
as plain dicts)."""

import dataclasses
import math
import typing


class Validated:
    """Dataclass mixin: ``validate()`` runs on construction. Drake's YAML loader sets
    fields after construction, so loaders call ``validate()`` again once loaded.

    ``to_dict()`` / ``from_dict()`` turn a configuration into nested plain dicts and back:
    the form worker processes receive (picklable, Drake-free) and dataset attributes store."""

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:  # pragma: no cover - every subclass overrides it
        raise NotImplementedError

    def require_positive(self, *names: str) -> None:
        """Raise ValueError naming the first of the fields ``names`` that is not a
        finite positive number."""
        for name in names:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{type(self).__name__}.{name} must be positive, got {value!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict):
        """Rebuild from :meth:`to_dict`'s output, nested dataclass fields included. A key
        that is not a field raises ValueError naming it."""
        return _from_dict(cls, data)


def _from_dict(cls, data: dict):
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
