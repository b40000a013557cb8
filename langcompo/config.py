"""Dataclass configs: defaults, validation, and a versioned JSON form.

Every stage has a ``@dataclass`` config deriving :class:`Config`. ``validate`` runs after
``__init__`` and raises ``ValueError`` naming the field; ``to_dict``/``from_dict`` give the JSON form
stored as ``config.json`` beside each checkpoint. Unknown keys in a file are an error rather than
being silently dropped, so a checkpoint from another version is noticed.
"""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, ClassVar, Self, TypeVar

from langcompo.typecheck import check_fields

T = TypeVar("T", bound="Config")


@dataclasses.dataclass
class Config:
    """Base of all configs. Subclasses override :meth:`validate` and may bump ``VERSION``."""

    VERSION: ClassVar[int] = 1
    # Fields added after a config's JSON form was first written, with their defaults: written only
    # when they differ, so configs (and the run folders and sweep jobs keyed by them) that do not use
    # a later field keep the JSON form they had before it.
    ADDED: ClassVar[dict[str, Any]] = {}

    def __post_init__(self) -> None:
        # validate's own messages come first; a value of the wrong type it does not name (``lr: "fast"``
        # fails its comparison) is named by the annotation check
        try:
            self.validate()
        except TypeError:
            check_fields(self)
            raise
        check_fields(self)

    def validate(self) -> None:
        """Raise ``ValueError`` if a field is out of range. Default: no constraints."""

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form, nested configs included (each by its own ``to_dict``)."""
        data = dataclasses.asdict(self)
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, Config):
                data[f.name] = value.to_dict()
        for name, default in self.ADDED.items():
            if data.get(name) == default:
                data.pop(name)
        return data

    def with_overrides(self, overrides: dict[str, Any]) -> Self:
        """A copy with ``overrides`` applied: a partial, nested dict (a CLI ``--config`` file, a
        sweep's ``ours:``) whose unnamed fields keep this config's values, nested ones included.
        (``from_dict`` of a partial dict would take a nested config's class defaults instead.)"""
        return type(self).from_dict(deep_update(self.to_dict(), overrides))

    @classmethod
    def from_dict(cls: type[T], data: dict[str, Any]) -> T:
        """Build from :meth:`to_dict` output; nested configs and tuples are rebuilt too."""
        hints = typing.get_type_hints(cls)
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"{cls.__name__}: unknown config keys {unknown}")
        kwargs: dict[str, Any] = {}
        for key, value in data.items():
            hint = hints[key]
            if isinstance(hint, type) and issubclass(hint, Config) and not isinstance(value, Config):
                if not isinstance(value, dict):  # e.g. `motion: null` in a task's training block
                    raise ValueError(f"{cls.__name__}.{key} must be a mapping of {hint.__name__} keys, "
                                     f"got {type(value).__name__}")
                value = hint.from_dict(value)
            elif isinstance(value, list) and typing.get_origin(hint) is tuple:
                value = tuple(value)
            kwargs[key] = value
        return cls(**kwargs)


def deep_update(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` applied key by key; a dict meeting a dict is merged, not replaced."""
    merged = dict(base)
    for key, value in overrides.items():
        merged[key] = deep_update(merged[key], value) if isinstance(
            value, dict) and isinstance(merged.get(key), dict) else value
    return merged


def check(condition: bool, message: str) -> None:
    """Raise ``ValueError(message)`` unless ``condition`` holds (for ``validate`` bodies)."""
    if not condition:
        raise ValueError(message)
