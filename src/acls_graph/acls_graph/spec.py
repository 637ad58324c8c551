"""Declared, range-checked settings: the one place that says what a valid value is.

A `Setting` names a field, its type, its allowed range or choices, its unit and
its default. Scenario files and ROS parameters are both checked against such
declarations, so a bad value is always reported the same way: the field, the
value, and what is allowed.
"""
from __future__ import annotations

import dataclasses
import math
import reprlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar, dataclass_transform, get_args, get_type_hints

from .loader import LoadError
from .loader import load_yaml as _load_yaml

REQUIRED = object()
KIND_WORDS = {float: "a number", int: "an integer", bool: "true or false", str: "a string"}
_SHORT = reprlib.Repr()
_SHORT.maxstring, _SHORT.maxother, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxlevel = 60, 60, 6, 6, 2


def shown(value: Any) -> str:
    """A value as an error message quotes it: its repr, shortened (a pasted blob or a huge mapping stays short)."""
    return _SHORT.repr(value)


class SpecError(ValueError):
    """A value that breaks its declaration; the message names the field and what is allowed."""

    def __init__(self, field: str, message: str):
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message

    @property
    def errors(self) -> tuple[SpecError, ...]:
        return (self,)


class SpecErrors(SpecError):
    """Several fields' errors found in one pass (`validate` lists them all); its message joins them."""

    def __init__(self, errors: Iterable[SpecError]):
        flat = tuple(e for error in errors for e in error.errors)
        ValueError.__init__(self, "; ".join(str(e) for e in flat))
        self.field = flat[0].field
        self.message = flat[0].message
        self._errors = flat

    @property
    def errors(self) -> tuple[SpecError, ...]:
        return self._errors


class Collector:
    """Gathers the SpecErrors of independent checks, so that one pass reports every bad field:
    `with collector.check(): ...` records a SpecError raised inside and carries on; `raise_any()` at the end."""

    def __init__(self) -> None:
        self.errors: list[SpecError] = []

    def check(self) -> _Catch:
        return _Catch(self)

    def raise_any(self) -> None:
        if self.errors:
            raise self.errors[0] if len(self.errors) == 1 else SpecErrors(self.errors)


class _Catch:
    def __init__(self, collector: Collector):
        self.collector = collector

    def __enter__(self) -> _Catch:
        return self

    def __exit__(self, kind: object, error: BaseException | None, traceback: object) -> bool:
        if isinstance(error, SpecError):
            self.collector.errors.append(error)
            return True
        return False


@dataclass(frozen=True)
class Setting:
    name: str
    kind: type                      # float, int, bool or str
    default: Any = REQUIRED
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    unit: str = ""
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def allowed(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind is bool:
            return "true or false"
        word = KIND_WORDS[self.kind]
        if self.kind is str:
            return word
        unit = f" {self.unit}" if self.unit else ""
        def bound(x: float | None) -> str:  # an integer's bounds in full (2147483647, not 2.14748e+09)
            assert x is not None
            return str(int(x)) if self.kind is int and float(x).is_integer() else f"{x:g}"

        if self.minimum is None and self.maximum is None:
            return f"{word}{unit}"
        if self.maximum is None:
            return f"{word} >= {bound(self.minimum)}{unit}"
        if self.minimum is None:
            return f"{word} <= {bound(self.maximum)}{unit}"
        return f"{word} in [{bound(self.minimum)}, {bound(self.maximum)}]{unit}"

    def check(self, value: Any, prefix: str = "") -> Any:
        """The value converted to the declared kind, or SpecError naming the field and the allowed range."""
        field = prefix + self.name
        bad = SpecError(field, f"got {shown(value)}; allowed: {self.allowed()}")
        if self.kind is bool:
            if not isinstance(value, bool):
                raise bad
            return value
        if self.kind is str:
            if not isinstance(value, str) or (self.choices is not None and value not in self.choices):
                raise bad
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad
        if self.kind is int and not (isinstance(value, int) or (math.isfinite(value) and value.is_integer())):
            raise bad
        try:
            number = self.kind(value)
        except (OverflowError, ValueError):         # an int too large for a float; an infinite float as an int
            raise bad from None
        if not math.isfinite(number):
            raise bad
        if (self.minimum is not None and number < self.minimum) or (
            self.maximum is not None and number > self.maximum
        ):
            raise bad
        return number


def check_section(settings: Iterable[Setting], values: Mapping[str, Any] | None, prefix: str = "") -> dict[str, Any]:
    """Every declared setting checked (defaults filled in); unknown or missing keys are errors."""
    settings = tuple(settings)
    values = {} if values is None else values
    if not isinstance(values, Mapping):
        raise SpecError(prefix.rstrip(".") or "<root>", f"expected a mapping, got {type(values).__name__}")
    known = {s.name for s in settings}
    found = Collector()
    for key in values:
        if key not in known:
            found.errors.append(SpecError(prefix + shown(key).strip("'"), "unknown key; allowed keys: "
                                          + ", ".join(sorted(known))))
    checked = {}
    for setting in settings:
        with found.check():
            if setting.name in values:
                checked[setting.name] = setting.check(values[setting.name], prefix)
            elif setting.default is REQUIRED:
                raise SpecError(prefix + setting.name, f"missing; allowed: {setting.allowed()}")
            else:
                checked[setting.name] = setting.default
    found.raise_any()
    return checked


T = TypeVar("T")


class _Default:
    def __repr__(self) -> str:
        return "DEFAULT"


DEFAULT: Any = _Default()
"""What a `section` field with a default is set to in its class: the default itself is its Setting's."""


def _optional_kind(hint: Any) -> Any:
    """`float | None` as its Setting states it (kind float, default None: "the ship's" and the like)."""
    args = get_args(hint)
    if len(args) == 2 and type(None) in args:
        return next(a for a in args if a is not type(None))
    return hint


@dataclass_transform(frozen_default=True)
def section(settings: Iterable[Setting]) -> Callable[[type[T]], type[T]]:
    """Class decorator: the frozen dataclass of a section whose fields are declared in `settings`.

    The class lists the fields as `name: type`, and `name: type = DEFAULT` where the Setting has a default,
    so that readers, type checkers and IDEs see them; the defaults themselves, the ranges and the units stay
    in `settings`. The fields come in the table's order with the required ones first (as `settings_dataclass`
    makes them); a field whose name, order, type or having a default differs from its Setting is an error
    when the module is imported.
    """
    ordered = sorted(settings, key=lambda s: not s.required)

    def make(cls: type[T]) -> type[T]:
        declared = [(name, _optional_kind(kind), getattr(cls, name, None) is DEFAULT)
                    for name, kind in get_type_hints(cls).items()]
        expected = [(s.name, s.kind, not s.required) for s in ordered]
        if declared != expected:
            raise TypeError(f"{cls.__name__}: fields (name, type, default) {declared} differ from its "
                            f"settings {expected}")
        for s in ordered:
            if not s.required:
                setattr(cls, s.name, s.default)
        return dataclass(frozen=True)(cls)

    return make


def settings_dataclass(name: str, settings: Iterable[Setting], doc: str = "", namespace: dict | None = None) -> type:
    """A frozen dataclass with one field per declared setting (its default, if any), so a section's fields
    and defaults are declared once; `namespace` adds properties and methods."""
    settings = sorted(settings, key=lambda s: not s.required)      # fields without a default come first
    fields = [(s.name, s.kind) if s.required else (s.name, s.kind, dataclasses.field(default=s.default))
              for s in settings]
    cls = dataclasses.make_dataclass(name, fields, frozen=True, namespace=dict(namespace or {}))
    cls.__doc__ = doc or cls.__doc__
    return cls


def load_yaml(path: str | Path, error: type[Exception], what: str) -> Any:
    """A YAML file's content through the one loader (`acls_graph.loader`); `error` naming the file (as `what`)
    when it cannot be read or parsed."""
    try:
        return _load_yaml(path, what)
    except LoadError as failure:
        raise error(str(failure)) from None
