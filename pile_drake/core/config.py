"""Shared behaviour of the configuration dataclasses (YAML-loadable, validated)."""


class Validated:
    """Dataclass mixin: ``validate()`` runs on construction. Drake's YAML loader sets
    fields after construction, so loaders call ``validate()`` again once loaded."""

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:  # pragma: no cover - every subclass overrides it
        raise NotImplementedError
