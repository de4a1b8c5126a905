"""Field checks of the schema, declared per field: ``x: float = checked(1.0, "positive")`` puts
the rule in the field's metadata; ``check_fields(obj, path)`` applies every declared rule and
``normalise_fields(obj)`` stores numbers as plain Python floats and ints (so ``50`` and ``50.0``,
``np.float32(50)`` or a 0-d array make the same case, the same TOML text and the same run id).
Each check raises ``CaseError`` naming the field, its value and what is allowed.

Numbers are accepted as Python users have them: any real number type (``int``, ``float``,
numpy scalars, 0-d arrays) where a number goes, any integer type (``int``, ``np.int64``, ...)
where an integer goes; ``bool`` is refused for both (``True`` is not a stiffness)."""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Dict, Tuple

from ttbi._numbers import as_integer, as_real, why_not
from ttbi._numbers import is_bool as _is_bool
from ttbi._numbers import scalar as _scalar
from ttbi.errors import CaseError
from ttbi.schema import names as _names

__all__ = ["as_integer", "as_real", "check_keys", "checked", "shown", "unknown_key"]

_RULE = "ttbi_rule"


# A value longer than this is shown in a message by its start and its length: a 10 MB string given
# as a name must not come back as a 10 MB error line.
SHOWN_CHARS = 80


def shown(v) -> str:
    """``repr(v)`` for an error message, cut to about ``SHOWN_CHARS`` characters."""
    try:
        r = repr(v)
    except Exception:  # noqa: BLE001  (a broken __repr__ must not hide the error being reported)
        r = f"<{type(v).__name__}>"
    if len(r) <= SHOWN_CHARS:
        return r
    n = len(v) if isinstance(v, (str, bytes, list, tuple, dict)) else None
    size = f"{n:,} {'characters' if isinstance(v, (str, bytes)) else 'items'}" if n is not None else f"{len(r):,} characters shown"
    return f"{r[:SHOWN_CHARS - 20]}… ({type(v).__name__} of {size})"


def number(path: str, v) -> float:
    x = as_real(v)
    if x is None:
        raise CaseError(f"{path} = {shown(v)}: must be a number ({why_not(v)})")
    if not math.isfinite(x):
        raise CaseError(f"{path} = {x}: must be finite")
    return x


def positive(path: str, v) -> None:
    if number(path, v) <= 0.0:
        raise CaseError(f"{path} = {v}: must be > 0")


def non_negative(path: str, v) -> None:
    if number(path, v) < 0.0:
        raise CaseError(f"{path} = {v}: must be >= 0")


def ratio(path: str, v) -> None:
    """A fraction in [0, 1): damping ratios (0.01 = 1 %)."""
    non_negative(path, v)
    if number(path, v) >= 1.0:
        raise CaseError(f"{path} = {v}: must be < 1 (a ratio, 0.01 = 1 %)")


def integer_at_least(path: str, v, lo: int) -> None:
    i = as_integer(v)
    if i is None or i < lo:
        raise CaseError(f"{path} = {shown(v)}: must be an integer >= {lo}")


def numbers(path: str, v) -> Tuple[float, ...]:
    """A list of numbers (TOML array or Python sequence) as a tuple of floats."""
    v = _scalar(v)
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__"):
        raise CaseError(f"{path} = {shown(v)}: must be a list of numbers")
    return tuple(number(f"{path}[{i}]", x) for i, x in enumerate(v))


def choice(path: str, v, allowed) -> None:
    if _is_bool(v) and not any(_is_bool(a) for a in allowed):
        raise CaseError(f"{path} = {shown(v)}: unknown; allowed: {', '.join(map(repr, allowed))}")
    try:
        ok = bool(v in allowed)
    except (TypeError, ValueError):  # unhashable, incomparable, an array (no single truth value)
        ok = False
    if not ok:
        raise CaseError(f"{path} = {shown(v)}: unknown; allowed: {', '.join(map(repr, allowed))}{_names.hint(v, allowed)}")


def boolean(path: str, v) -> None:
    if not isinstance(v, bool):
        raise CaseError(f"{path} = {shown(v)}: must be true or false")


# ----------------------------------------------------------------------------- declared rules
# rule name -> (check(path, value, **args), how the value is stored once valid)
_FLOAT, _INT, _KEEP, _FLOATS = "float", "int", "keep", "floats"
RULES = {
    "number": (lambda p, v: number(p, v), _FLOAT),
    "positive": (positive, _FLOAT),
    "non_negative": (non_negative, _FLOAT),
    "ratio": (ratio, _FLOAT),
    "integer": (lambda p, v, at_least=0: integer_at_least(p, v, at_least), _INT),
    "choice": (lambda p, v, allowed: choice(p, v, allowed), _KEEP),
    "boolean": (boolean, _KEEP),
    "positives": (lambda p, v, non_empty=True: _each(p, v, positive, non_empty), _FLOATS),
    "numbers": (lambda p, v, non_empty=False: _each(p, v, number, non_empty), _FLOATS),
    "non_negatives": (lambda p, v, non_empty=False: _each(p, v, non_negative, non_empty), _FLOATS),
}


def _each(path, v, check, non_empty):
    xs = numbers(path, v)
    if non_empty and not xs:
        raise CaseError(f"{path} = {shown(v)}: must be a non-empty list")
    for i, x in enumerate(xs):
        check(f"{path}[{i}]", x)


def checked(default=dataclasses.MISSING, rule: str = "number", *, optional: bool = False,
            default_factory=dataclasses.MISSING, **args):
    """A dataclass field with its check declared: ``rule`` names an entry of ``RULES``
    (``args`` its parameters, e.g. ``at_least=1`` or ``allowed=(...)``); ``optional``: None is
    allowed (it means "from the preset" or "default")."""
    if rule not in RULES:
        raise ValueError(f"unknown rule {rule!r}")
    md = {_RULE: (rule, args, optional)}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=md)
    return dataclasses.field(default=default, metadata=md)


def check_fields(obj, path: str, skip: Tuple[str, ...] = ()) -> None:
    """Apply every rule ``obj``'s fields declare, in field order (but those named in ``skip``,
    checked by their owner)."""
    for f in dataclasses.fields(obj):
        spec = f.metadata.get(_RULE)
        if spec is None or f.name in skip:
            continue
        rule, args, optional = spec
        v = getattr(obj, f.name)
        if v is None and optional:
            continue
        check: Any = RULES[rule][0]
        check(f"{path}.{f.name}", v, **args)


def _stored(kind: str, v):
    if kind == _FLOAT:
        x = as_real(v)
        return v if x is None else x
    if kind == _INT:
        i = as_integer(v)
        return v if i is None else i
    if kind == _FLOATS:
        v = _scalar(v)
        if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__"):
            return v
        try:
            items = list(v)
        except TypeError:
            return v
        xs = [as_real(x) for x in items]
        return tuple(items) if any(x is None for x in xs) else tuple(xs)
    if kind == _KEEP:
        i = as_integer(v)  # e.g. fra_class = np.int64(6) stored as 6
        return i if i is not None and not isinstance(v, bool) else v
    return v


def normalise_fields(obj) -> None:
    """Store each declared field's value as plain Python data (float, int, tuple of floats) when
    it is of an accepted type; values of the wrong type are left for ``check_fields`` to name."""
    for f in dataclasses.fields(obj):
        spec = f.metadata.get(_RULE)
        if spec is None:
            continue
        v = getattr(obj, f.name)
        if v is None:
            continue
        new = _stored(RULES[spec[0]][1], v)
        if new is not v:
            object.__setattr__(obj, f.name, new)
# ----------------------------------------------------------------------------- tables
def init_names(cls):
    return [f.name for f in dataclasses.fields(cls) if f.init]


def unknown_key(path: str, key, allowed) -> CaseError:
    """The one message of an unknown key, for every table (the case's, a vehicle's, a defect's,
    ``[checks]``, a grid's dotted path, a function's options): the key as given — its repr when
    it does not show as it is (a space at an end, an invisible or look-alike character) — the
    known keys, the near match and the difference that does not show (``schema.names``)."""
    known = ", ".join(map(str, allowed))
    if _names.plain(key) and len(key) <= SHOWN_CHARS:
        return CaseError(f"{path}.{key}: unknown key; known keys: {known}{_names.hint(key, allowed)}")
    if not isinstance(key, str):
        return CaseError(f"{path}.{shown(key)}: unknown key (keys are names); known keys: {known}")
    k, diff = _names.unknown_name(key, allowed)
    near = "" if k is None else (f" ({diff}); did you mean {k!r}?" if diff else f"; did you mean {k!r}?")
    return CaseError(f"{path}: unknown key {shown(key)}{near} known keys: {known}" if near else
                     f"{path}: unknown key {shown(key)}; known keys: {known}")


def check_keys(path: str, table, allowed) -> None:
    if not isinstance(table, dict):
        raise CaseError(f"{path}: must be a table, got {type(table).__name__} {shown(table)}")
    for k in table:
        if k not in allowed:
            raise unknown_key(path, k, allowed)


def typed_keys(path: str, table, types, what: str) -> None:
    """A table whose ``type`` key picks its class among ``types`` ({name: dataclass}: a vehicle,
    a defect): a misspelt key is named as given with its near match (``typ``: did you mean
    'type'?) before the missing type is; then the type among the allowed ones; then every other
    key among that type's fields."""
    def fields(cls):
        return [f.name for f in dataclasses.fields(cls) if f.init]
    if "type" not in table:
        every = ["type"] + list(dict.fromkeys(n for cls in types.values() for n in fields(cls)))
        check_keys(path, table, every)
        raise CaseError(f"{path}.type: missing; give the {what}, one of: {', '.join(map(repr, types))}")
    typ = table["type"]
    if not isinstance(typ, str) or typ not in types:
        raise CaseError(f"{path}.type = {shown(typ)}: unknown {what}; allowed: {', '.join(map(repr, types))}"
                        f"{_names.hint(typ, types)}")
    check_keys(path, {k: v for k, v in table.items() if k != "type"}, ["type"] + fields(types[typ]))


def _coerce(v):
    return tuple(_coerce(x) for x in v) if isinstance(v, list) else v


def build_table(cls, path: str, table: Dict[str, Any], **fixed):
    """``cls(**table)`` with unknown keys refused and field errors given the table's path."""
    names = [n for n in init_names(cls) if n not in fixed]
    check_keys(path, table, names)
    kwargs = {}
    for k, v in table.items():
        try:
            kwargs[k] = _coerce(v)
        except RecursionError:
            raise CaseError(f"{path}.{k}: arrays nested too deep to be a value") from None
    kwargs.update(fixed)
    required = [f.name for f in dataclasses.fields(cls) if f.init and f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING]
    missing = [k for k in required if k not in kwargs]
    if missing:
        raise CaseError(f"{path}: missing {', '.join(missing)} (required keys: {', '.join(required)})")
    try:
        return cls(**kwargs)
    except CaseError as e:
        # Checks inside a dataclass know the field, not where the table sits.
        msg = str(e)
        root = path.split(".")[0]
        raise CaseError(msg if msg.startswith(root) or msg.startswith("presets") else f"{path}.{msg}") from None
