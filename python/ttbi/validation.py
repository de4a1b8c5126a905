"""Field checks shared by the schema: each raises ``CaseError`` naming the field, its value and
what is allowed."""
from __future__ import annotations

import math
from typing import Tuple

from .errors import CaseError


def number(path: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CaseError(f"{path} = {v!r}: must be a number")
    v = float(v)
    if not math.isfinite(v):
        raise CaseError(f"{path} = {v}: must be finite")
    return v


def positive(path: str, v) -> None:
    if number(path, v) <= 0.0:
        raise CaseError(f"{path} = {v}: must be > 0")


def non_negative(path: str, v) -> None:
    if number(path, v) < 0.0:
        raise CaseError(f"{path} = {v}: must be >= 0")


def integer_at_least(path: str, v, lo: int) -> None:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise CaseError(f"{path} = {v!r}: must be an integer >= {lo}")


def numbers(path: str, v) -> Tuple[float, ...]:
    """A list of numbers (TOML array or Python sequence) as a tuple of floats."""
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__"):
        raise CaseError(f"{path} = {v!r}: must be a list of numbers")
    return tuple(number(f"{path}[{i}]", x) for i, x in enumerate(v))


def choice(path: str, v, allowed) -> None:
    if v not in allowed:
        raise CaseError(f"{path} = {v!r}: unknown; allowed: {', '.join(map(repr, allowed))}")


def boolean(path: str, v) -> None:
    if not isinstance(v, bool):
        raise CaseError(f"{path} = {v!r}: must be true or false")
