"""Case files: TOML (or a dict of the same content) to ``Case`` and back.

Unknown keys and wrong types are errors that name the key path and list what is allowed;
presets are chosen by name and then overridden field by field.
"""
from __future__ import annotations

import dataclasses
import os
import sys
from typing import Any, Dict

from . import presets
from .checks import Checks
from .model import (Bridge, Car, Case, CaseError, Irregularity, Output, Solver, Track, Train,
                    VEHICLE_TYPES)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TABLES = ("train", "track", "bridge", "irregularity", "solver", "output", "checks")


def _init_fields(cls):
    return [f for f in dataclasses.fields(cls) if f.init]


def _check_keys(path: str, table: Dict[str, Any], allowed) -> None:
    if not isinstance(table, dict):
        raise CaseError(f"{path}: must be a table, got {type(table).__name__} {table!r}")
    for k in table:
        if k not in allowed:
            raise CaseError(f"{path}.{k}: unknown key; known keys: {', '.join(allowed)}")


def _coerce(v):
    return tuple(_coerce(x) for x in v) if isinstance(v, list) else v


def _build(cls, path: str, table: Dict[str, Any], base: Dict[str, Any] = None, skip=()):
    names = [f.name for f in _init_fields(cls) if f.name not in skip]
    _check_keys(path, table, names + list(skip))
    kwargs = dict(base or {})
    for k, v in table.items():
        if k in skip:
            continue
        kwargs[k] = _coerce(v)
    try:
        obj = cls(**kwargs)
    except TypeError as e:  # pragma: no cover - guarded by _check_keys
        raise CaseError(f"{path}: {e}") from None
    except CaseError as e:
        # Field checks inside a dataclass know the field, not where the table sits.
        msg = str(e)
        root = path.split(".")[0]
        raise CaseError(msg if msg.startswith(root) else f"{path}.{msg}") from None
    return obj


def _vehicle(path: str, t: Dict[str, Any]):
    if not isinstance(t, dict):
        raise CaseError(f"{path}: must be a table with a 'type' key, got {t!r}")
    typ = t.get("type")
    if typ not in VEHICLE_TYPES:
        raise CaseError(f"{path}.type = {typ!r}: unknown vehicle type; allowed: {', '.join(map(repr, VEHICLE_TYPES))}")
    rest = {k: v for k, v in t.items() if k != "type"}
    return _build(VEHICLE_TYPES[typ], path, rest)


def train_from_dict(t: Dict[str, Any]) -> Train:
    _check_keys("train", t, [f.name for f in _init_fields(Train)])
    preset = t.get("preset", "cat_linh_ha_dong")
    if preset not in presets.TRAINS:
        raise CaseError(f"train.preset = {preset!r}: unknown; allowed: {', '.join(map(repr, presets.TRAINS))}")
    p = presets.TRAINS[preset]
    car = _build(Car, "train.car", t.get("car", {}), base=p["car"])
    vehicles = None
    if "vehicles" in t:
        if not isinstance(t["vehicles"], list):
            raise CaseError(f"train.vehicles: must be a list of tables, got {t['vehicles']!r}")
        vehicles = tuple(_vehicle(f"train.vehicles[{i}]", v) for i, v in enumerate(t["vehicles"]))
    return Train(preset=preset, cars=t.get("cars", p["cars"]), speed_kmh=t.get("speed_kmh", p["speed_kmh"]),
                 car=car, vehicles=vehicles)


def bridge_from_dict(t: Dict[str, Any]) -> Bridge:
    _check_keys("bridge", t, [f.name for f in _init_fields(Bridge)])
    preset = t.get("preset", "cat_linh_ha_dong_30m")
    if preset not in presets.BRIDGES:
        raise CaseError(f"bridge.preset = {preset!r}: unknown; allowed: {', '.join(map(repr, presets.BRIDGES))}")
    base = {k: v for k, v in presets.BRIDGES[preset].items() if k != "note"}
    base["preset"] = preset
    return _build(Bridge, "bridge", t, base=base)


def case_from_dict(d: Dict[str, Any]) -> Case:
    """Build a Case from the content of a case file (a dict of tables)."""
    _check_keys("case", d, TABLES)
    try:
        return Case(
            train=train_from_dict(d.get("train", {})),
            track=_build(Track, "track", d.get("track", {})),
            bridge=bridge_from_dict(d.get("bridge", {})),
            irregularity=_build(Irregularity, "irregularity", d.get("irregularity", {})),
            solver=_build(Solver, "solver", d.get("solver", {})),
            output=_build(Output, "output", d.get("output", {})),
            checks=_build(Checks, "checks", d.get("checks", {})),
        )
    except CaseError:
        raise


def load_case(path) -> Case:
    """Read a TOML case file. Relative file paths inside it are relative to the file."""
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            d = tomllib.load(fh)
    except FileNotFoundError:
        raise CaseError(f"case file {path!r} not found") from None
    except tomllib.TOMLDecodeError as e:
        raise CaseError(f"case file {path!r} is not valid TOML: {e}") from None
    irr = d.get("irregularity")
    if isinstance(irr, dict) and isinstance(irr.get("file"), str) and not os.path.isabs(irr["file"]):
        irr["file"] = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), irr["file"]))
    return case_from_dict(d)


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if dataclasses.is_dataclass(v):
        d = {f.name: _plain(getattr(v, f.name)) for f in _init_fields(type(v)) if getattr(v, f.name) is not None}
        if type(v) in VEHICLE_TYPES.values() and type(v) is not Car:
            d = {"type": v.type, **d}
        return d
    return v


def case_to_toml(case: Case) -> str:
    """The fully resolved case as TOML text; ``load_case`` reads it back to an equal Case."""
    import tomli_w
    return tomli_w.dumps(case_to_dict(case))


def case_from_toml(text: str) -> Case:
    try:
        return case_from_dict(tomllib.loads(text))
    except tomllib.TOMLDecodeError as e:
        raise CaseError(f"case TOML is not valid: {e}") from None


def case_to_dict(case: Case) -> Dict[str, Any]:
    """The fully resolved case as plain data (None values left out: they mean 'default')."""
    out = {name: _plain(getattr(case, name)) for name in TABLES}
    vehicles = case.train.vehicles
    if vehicles is not None:
        out["train"]["vehicles"] = [{"type": v.type, **_plain(v)} if isinstance(v, Car) else _plain(v) for v in vehicles]
    return out
