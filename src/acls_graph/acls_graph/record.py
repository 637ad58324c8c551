"""`record`: the dataclass of the values made every control step (guidance, a step's inputs and decisions,
states, the MPC's input, QP and result, deck estimates and forecasts, grid responses).

A record is a dataclass with slots that is not frozen. It is still a value: nothing changes one once it
is made. It is not declared frozen because a frozen dataclass's `__init__` sets each field through
`object.__setattr__`, which takes about three times as long. A landing makes tens of thousands of these
records, so the difference shows in a campaign. Declarations that are made once (configurations,
gains, models) stay `@dataclass(frozen=True)`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TypeVar, dataclass_transform

T = TypeVar("T")


@dataclass_transform()
def record(cls: type[T]) -> type[T]:
    """`@dataclass(slots=True)`, under a name that type checkers and IDEs read as a dataclass."""
    return dataclass(slots=True)(cls)
