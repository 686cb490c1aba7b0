"""Small helpers that read YAML mappings into typed values and name the bad field on error.

Every message that echoes a bad value does it through :func:`shown`, which cuts the value to a
short prefix without ever building its whole text: a file can hold a value of any size (a YAML
alias bomb is a few hundred bytes that stand for a billion list items), and an error message
must stay a line.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Mapping
from typing import Any

import numpy as np


class ConfigError(ValueError):
    """A profile, scenario or parameter file holds a missing or out-of-range value."""


_MISSING = object()

#: Longest echo of a bad value in an error message, in characters; a longer one is cut.
MAX_ECHO_CHARS = 80

#: Integers wider than this are echoed by their size, not their digits (printing a huge integer
#: costs time quadratic in its length, and Python refuses beyond 4300 digits).
_MAX_ECHO_INT_BITS = 128


class _ShortRepr(reprlib.Repr):
    """``repr`` that looks at no more of a value than it prints (nested levels and items cut)."""

    def __init__(self) -> None:
        super().__init__()
        self.maxlevel = 3
        self.maxtuple = self.maxlist = self.maxarray = self.maxdict = 6
        self.maxset = self.maxfrozenset = self.maxdeque = 6
        self.maxstring = self.maxother = self.maxlong = MAX_ECHO_CHARS

    def repr_int(self, x: int, level: int) -> str:
        if x.bit_length() > _MAX_ECHO_INT_BITS:
            return f"<{'-' if x < 0 else ''}integer of {x.bit_length()} bits>"
        return super().repr_int(x, level)

    def repr_bytes(self, x: bytes, level: int) -> str:
        head = repr(x[: self.maxstring])
        return head if len(x) <= self.maxstring else f"{head}...({len(x)} bytes)"


_SHORT_REPR = _ShortRepr()


def shown(value: Any, limit: int = MAX_ECHO_CHARS) -> str:
    """A short ``repr`` of ``value`` for an error message: at most ``limit`` characters.

    Nested containers are cut after a few items and levels before anything is formatted, so the
    cost does not grow with the value.
    """
    try:
        text = _SHORT_REPR.repr(value)
    except Exception:  # noqa: BLE001 - a value whose repr fails is still echoed by its type
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def section(data: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    """Return ``data[key]`` as a mapping, or raise naming ``where.key``."""
    value = data.get(key, _MISSING) if isinstance(data, Mapping) else _MISSING
    if value is _MISSING:
        raise ConfigError(f"{where}.{key}: missing section")
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}.{key}: expected a mapping, got {shown(value)}")
    return value


def number(
    data: Mapping[str, Any],
    key: str,
    where: str,
    *,
    default: Any = _MISSING,
    min_value: float | None = None,
    max_value: float | None = None,
    strict_min: bool = False,
    allow_none: bool = False,
) -> float | None:
    """Read a finite float, optionally bounded; ``allow_none`` accepts null for an off option."""
    value = data.get(key, default)
    name = f"{where}.{key}"
    if value is _MISSING:
        raise ConfigError(f"{name}: missing")
    if value is None:
        if allow_none:
            return None
        raise ConfigError(f"{name}: must be a number, got null")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name}: must be a number, got {shown(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the float range
        raise ConfigError(f"{name}: must be finite, got {shown(value)}") from None
    if not math.isfinite(value):
        raise ConfigError(f"{name}: must be finite, got {value!r}")
    if min_value is not None:
        if strict_min and value <= min_value:
            raise ConfigError(f"{name}: must be > {min_value:g}, got {value:g}")
        if not strict_min and value < min_value:
            raise ConfigError(f"{name}: must be >= {min_value:g}, got {value:g}")
    if max_value is not None and value > max_value:
        raise ConfigError(f"{name}: must be <= {max_value:g}, got {value:g}")
    return value


def integer(
    data: Mapping[str, Any],
    key: str,
    where: str,
    *,
    default: Any = _MISSING,
    min_value: int | None = None,
    max_value: int | None = None,
) -> int:
    value = data.get(key, default)
    name = f"{where}.{key}"
    if value is _MISSING:
        raise ConfigError(f"{name}: missing")
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{name}: must be an integer, got {shown(value)}")
    if min_value is not None and value < min_value:
        raise ConfigError(f"{name}: must be >= {min_value}, got {shown(value)}")
    if max_value is not None and value > max_value:
        raise ConfigError(f"{name}: must be <= {max_value}, got {shown(value)}")
    return int(value)


def text(data: Mapping[str, Any], key: str, where: str, *, default: Any = _MISSING) -> str:
    value = data.get(key, default)
    name = f"{where}.{key}"
    if value is _MISSING:
        raise ConfigError(f"{name}: missing")
    if not isinstance(value, str):
        raise ConfigError(f"{name}: must be a string, got {shown(value)}")
    return value


def vector(
    data: Mapping[str, Any],
    key: str,
    where: str,
    *,
    length: int = 3,
    default: Any = _MISSING,
) -> np.ndarray:
    """Read a list of ``length`` finite numbers as a read-only float array."""
    value = data.get(key, default)
    name = f"{where}.{key}"
    if value is _MISSING:
        raise ConfigError(f"{name}: missing")
    arr = _as_array(value, name)
    if arr.shape != (length,):
        raise ConfigError(f"{name}: expected {length} numbers, got {shown(value)}")
    arr.setflags(write=False)
    return arr


def matrix(data: Mapping[str, Any], key: str, where: str, *, shape: tuple[int, int]) -> np.ndarray:
    """Read a list of rows as a read-only float array of the given shape."""
    value = data.get(key, _MISSING)
    name = f"{where}.{key}"
    if value is _MISSING:
        raise ConfigError(f"{name}: missing")
    arr = _as_array(value, name)
    if arr.shape != shape:
        raise ConfigError(
            f"{name}: expected {shape[0]} rows of {shape[1]} numbers, got {shown(value)}"
        )
    arr.setflags(write=False)
    return arr


#: Longest list :func:`vector` and :func:`matrix` convert (their fields hold a few numbers; a
#: longer list is refused before it is looked at).
_MAX_ARRAY_ITEMS = 64


def _as_array(value: Any, name: str) -> np.ndarray:
    bad = f"{name}: expected a list of numbers, got {shown(value)}"
    if not isinstance(value, (list, tuple)) or len(value) > _MAX_ARRAY_ITEMS:
        raise ConfigError(bad)
    for item in value:  # rows of a matrix: one level of short lists of plain numbers
        items = item if isinstance(item, (list, tuple)) else (item,)
        if len(items) > _MAX_ARRAY_ITEMS or not all(_plain_number(x) for x in items):
            raise ConfigError(bad)
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:  # ragged rows, huge integers
        raise ConfigError(bad) from exc
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}: all values must be finite, got {shown(value)}")
    return arr


def _plain_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


#: Unknown keys named in one message.
_MAX_UNKNOWN_SHOWN = 10


def reject_unknown(data: Mapping[str, Any], allowed: set[str], where: str) -> None:
    """Catch typos: a key the schema does not know is an error naming it."""
    unknown = sorted((key for key in data if key not in allowed), key=str)
    if unknown:
        names = ", ".join(
            k if isinstance(k, str) and len(k) <= MAX_ECHO_CHARS else shown(k)
            for k in unknown[:_MAX_UNKNOWN_SHOWN]
        )
        more = len(unknown) - _MAX_UNKNOWN_SHOWN
        raise ConfigError(
            f"{where}: unknown key(s) {names}{f' and {more} more' if more > 0 else ''}; "
            f"allowed: {sorted(allowed)}"
        )
