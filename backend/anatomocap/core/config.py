"""Checked parameters: the frozen config dataclasses of ``core`` declare each field's valid range beside it,
and one base checks the ranges, stores a config (``to_dict``) and reads it back (``from_dict``).

::

    @dataclass(frozen=True)
    class BlobConfig(CheckedConfig, what="blob detector"):
        threshold: float = number(100.0, above=0)
        min_area_px: int = integer(3, at_least=1)
        method: str = choice("otsu", ("otsu", "fixed"))

A :func:`number` field holds a finite int or float, stored as a float; an :func:`integer` field an int; a
:func:`choice` field one of its options (``True`` and ``False`` are neither numbers nor integers). A value
outside its declaration is an :class:`InvalidConfig` naming the field (``field``; ``value`` for numbers):
``blob detector: threshold must be a finite number > 0, got -1.0``. A rule tying fields together goes in the
subclass's :meth:`CheckedConfig.check`, which runs once every field is in range.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import MISSING, Field, asdict, dataclass, field, fields
from typing import Any, ClassVar, TypeVar

from anatomocap.core.errors import InvalidConfig

C = TypeVar("C", bound="CheckedConfig")

_SPEC = "anatomocap.config"


@dataclass(frozen=True)
class _Range:
    """The declaration of a :func:`number` or :func:`integer` field."""

    integer: bool
    above: float | None = None
    at_least: float | None = None
    below: float | None = None
    at_most: float | None = None

    def bounds(self) -> str:
        """`` > 0``, `` in [0, 1)``, ... (empty: unbounded)."""
        low = self.above if self.above is not None else self.at_least
        high = self.below if self.below is not None else self.at_most
        if low is not None and high is not None:
            return f" in {'(' if self.above is not None else '['}{low}, {high}{')' if self.below is not None else ']'}"
        if low is not None:
            return f" {'>' if self.above is not None else '>='} {low}"
        if high is not None:
            return f" {'<' if self.below is not None else '<='} {high}"
        return ""

    def holds(self, value: Any) -> bool:
        kind = int if self.integer else int | float
        if isinstance(value, bool) or not isinstance(value, kind) or not math.isfinite(value):
            return False
        return ((self.above is None or value > self.above) and (self.at_least is None or value >= self.at_least)
                and (self.below is None or value < self.below) and (self.at_most is None or value <= self.at_most))

    def checked(self, what: str, name: str, value: Any) -> Any:
        if not self.holds(value):
            kind = "an integer" if self.integer else "a finite number"
            shown = value if isinstance(value, int | float) and not isinstance(value, bool) else repr(value)
            raise InvalidConfig(f"{what}: {name} must be {kind}{self.bounds()}, got {value!r}", field=name,
                                value=shown)
        return value if self.integer else float(value)


@dataclass(frozen=True)
class _Choice:
    """The declaration of a :func:`choice` field."""

    options: tuple[Any, ...]

    def checked(self, what: str, name: str, value: Any) -> Any:
        if value not in self.options:
            raise InvalidConfig(f"{what}: {name} must be one of {list(self.options)}, got {value!r}", field=name)
        return value


def number(default: float, *, above: float | None = None, at_least: float | None = None,
           below: float | None = None, at_most: float | None = None) -> Any:
    """A float field within the given bounds (``above``/``below`` exclusive, ``at_least``/``at_most``
    inclusive; none: any finite number)."""
    return field(default=default, metadata={_SPEC: _Range(False, above, at_least, below, at_most)})


def integer(default: int, *, at_least: int | None = None, at_most: int | None = None) -> Any:
    """An int field within ``[at_least, at_most]`` (either end may be open)."""
    return field(default=default, metadata={_SPEC: _Range(True, at_least=at_least, at_most=at_most)})


def choice(default: Any, options: Sequence[Any]) -> Any:
    """A field that holds one of ``options`` (given in the order the error message lists them)."""
    return field(default=default, metadata={_SPEC: _Choice(tuple(options))})


def check_known_fields(cls: type, values: Mapping[str, Any], what: str, field: str) -> None:
    """Refuse ``values`` with keys that are not fields of the config dataclass ``cls``.

    Raises:
        InvalidConfig: ``unknown {what} parameters: [...]; known: [...]`` (``field`` and the unknown keys).
    """
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise InvalidConfig(f"unknown {what} parameters: {unknown}; known: {sorted(known)}", field=field,
                            unknown=unknown)


class CheckedConfig:
    """Base of the checked config dataclasses (each ``@dataclass(frozen=True)``; see the module docstring).

    Class keywords: ``what`` names the parameters in messages (``"temporal model"``); ``key`` is the
    ``field`` of an unknown-parameters error of :meth:`from_dict` (the name the config is stored under; by
    default ``what``).
    """

    what: ClassVar[str] = "configuration"
    key: ClassVar[str] = "configuration"

    def __init_subclass__(cls, *, what: str | None = None, key: str | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if what is not None:
            cls.what = cls.key = what
        if key is not None:
            cls.key = key

    def __post_init__(self) -> None:
        for item in fields(self):
            spec = item.metadata.get(_SPEC)
            if spec is not None:
                object.__setattr__(self, item.name, spec.checked(self.what, item.name, getattr(self, item.name)))
        self.check()

    def check(self) -> None:
        """Rules between fields (none here); raises ``InvalidConfig``."""

    def to_dict(self) -> dict[str, Any]:
        """The parameters, every field named (nested configs as dicts, tuples as lists once JSON-encoded)."""
        return asdict(self)

    @classmethod
    def from_dict(cls: type[C], values: Mapping[str, Any]) -> C:
        """Parameters stored by :meth:`to_dict` (or read from JSON); absent fields take their defaults.

        A field whose default is a checked config is read with that class's ``from_dict``, one whose default
        is a tuple is made a tuple.

        Raises:
            InvalidConfig: an unknown field (``field``: the class's ``key``), or a value outside its range.
        """
        check_known_fields(cls, values, cls.what, cls.key)
        kinds = {item.name: _default_kind(item) for item in fields(cls)}
        read = {}
        for name, value in values.items():
            kind = kinds[name]
            if isinstance(kind, type) and issubclass(kind, CheckedConfig) and isinstance(value, Mapping):
                value = kind.from_dict(value)
            elif kind is tuple and isinstance(value, list):
                value = tuple(value)
            read[name] = value
        return cls(**read)


def _default_kind(item: Field[Any]) -> type | None:
    if item.default_factory is not MISSING:
        return item.default_factory if isinstance(item.default_factory, type) else None
    return None if item.default is MISSING else type(item.default)
