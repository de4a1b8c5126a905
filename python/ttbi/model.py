"""The model as pure data: frozen dataclasses, picklable, validated on construction.

Every field carries its SI unit in its name. A ``Case`` holds one table per TOML section
(``train``, ``track``, ``bridge``, ``irregularity``, ``solver``, ``output``); every field has a
default from the seed case, so ``Case()`` is the Cat Linh – Ha Dong case of the seed paper.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Optional, Tuple, Union

from . import presets
from .checks import Checks


class CaseError(ValueError):
    """A case field has a value outside what is allowed; the message names the field."""


def _num(path: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise CaseError(f"{path} = {v!r}: must be a number")
    v = float(v)
    if not math.isfinite(v):
        raise CaseError(f"{path} = {v}: must be finite")
    return v


def _positive(path: str, v) -> None:
    if _num(path, v) <= 0.0:
        raise CaseError(f"{path} = {v}: must be > 0")


def _non_negative(path: str, v) -> None:
    if _num(path, v) < 0.0:
        raise CaseError(f"{path} = {v}: must be >= 0")


def _int_at_least(path: str, v, lo: int) -> None:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise CaseError(f"{path} = {v!r}: must be an integer >= {lo}")


def _numbers(path: str, v) -> Tuple[float, ...]:
    """A list of numbers (TOML array or Python sequence) as a tuple of floats."""
    if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__"):
        raise CaseError(f"{path} = {v!r}: must be a list of numbers")
    return tuple(_num(f"{path}[{i}]", x) for i, x in enumerate(v))


def _choice(path: str, v, allowed) -> None:
    if v not in allowed:
        raise CaseError(f"{path} = {v!r}: unknown; allowed: {', '.join(map(repr, allowed))}")


# ----------------------------------------------------------------------------- vehicles
@dataclass(frozen=True)
class Car:
    """The 10-DOF car (seed Table 1): body and two bogies (bounce, pitch), four wheelsets."""
    body_mass_kg: float = presets.CAT_LINH_HA_DONG_CAR["body_mass_kg"]
    body_pitch_inertia_kgm2: float = presets.CAT_LINH_HA_DONG_CAR["body_pitch_inertia_kgm2"]
    bogie_mass_kg: float = presets.CAT_LINH_HA_DONG_CAR["bogie_mass_kg"]
    bogie_pitch_inertia_kgm2: float = presets.CAT_LINH_HA_DONG_CAR["bogie_pitch_inertia_kgm2"]
    wheelset_mass_kg: float = presets.CAT_LINH_HA_DONG_CAR["wheelset_mass_kg"]
    bogie_distance_m: float = presets.CAT_LINH_HA_DONG_CAR["bogie_distance_m"]
    end_length_m: float = presets.CAT_LINH_HA_DONG_CAR["end_length_m"]
    wheelbase_m: float = presets.CAT_LINH_HA_DONG_CAR["wheelbase_m"]
    primary_stiffness_N_per_m: float = presets.CAT_LINH_HA_DONG_CAR["primary_stiffness_N_per_m"]
    primary_damping_Ns_per_m: float = presets.CAT_LINH_HA_DONG_CAR["primary_damping_Ns_per_m"]
    secondary_stiffness_N_per_m: float = presets.CAT_LINH_HA_DONG_CAR["secondary_stiffness_N_per_m"]
    secondary_damping_Ns_per_m: float = presets.CAT_LINH_HA_DONG_CAR["secondary_damping_Ns_per_m"]
    type: str = field(default="car", init=False)

    def validate(self, path: str) -> None:
        for f in dataclasses.fields(self):
            if f.name == "type":
                continue
            v = getattr(self, f.name)
            if "damping" in f.name or f.name == "end_length_m":
                _non_negative(f"{path}.{f.name}", v)
            else:
                _positive(f"{path}.{f.name}", v)
        if self.wheelbase_m > self.bogie_distance_m:
            raise CaseError(f"{path}.wheelbase_m = {self.wheelbase_m}: must not exceed bogie_distance_m = {self.bogie_distance_m}")
        if self.end_length_m < self.wheelbase_m / 2:
            raise CaseError(f"{path}.end_length_m = {self.end_length_m}: must be >= wheelbase_m / 2 = {self.wheelbase_m / 2} (axles inside the car)")

    @property
    def length_m(self) -> float:
        return self.bogie_distance_m + 2 * self.end_length_m

    @property
    def axle_offsets_m(self) -> Tuple[float, ...]:
        """Axle positions behind the car's front end (m)."""
        b1, b2, h = self.end_length_m, self.end_length_m + self.bogie_distance_m, self.wheelbase_m / 2
        return (b1 - h, b1 + h, b2 - h, b2 + h)

    @property
    def total_mass_kg(self) -> float:
        return self.body_mass_kg + 2 * self.bogie_mass_kg + 4 * self.wheelset_mass_kg

    @property
    def wheel_masses_kg(self) -> Tuple[float, ...]:
        return (self.wheelset_mass_kg,) * 4


@dataclass(frozen=True)
class SprungMass:
    """A mass on a spring–damper on one wheel (quarter car); the wheel mass may be zero."""
    mass_kg: float = 5750.0
    stiffness_N_per_m: float = 1.595e6
    damping_Ns_per_m: float = 0.0
    wheel_mass_kg: float = 0.0
    length_m: float = 0.0
    type: str = field(default="sprung_mass", init=False)

    def validate(self, path: str) -> None:
        _positive(f"{path}.mass_kg", self.mass_kg)
        _positive(f"{path}.stiffness_N_per_m", self.stiffness_N_per_m)
        _non_negative(f"{path}.damping_Ns_per_m", self.damping_Ns_per_m)
        _non_negative(f"{path}.wheel_mass_kg", self.wheel_mass_kg)
        _non_negative(f"{path}.length_m", self.length_m)

    axle_offsets_m = (0.0,)

    @property
    def total_mass_kg(self) -> float:
        return self.mass_kg + self.wheel_mass_kg

    @property
    def wheel_masses_kg(self) -> Tuple[float, ...]:
        return (self.wheel_mass_kg,)


@dataclass(frozen=True)
class MovingMass:
    """A rigid mass rolling on one wheel."""
    mass_kg: float = 1000.0
    length_m: float = 0.0
    type: str = field(default="moving_mass", init=False)

    def validate(self, path: str) -> None:
        _positive(f"{path}.mass_kg", self.mass_kg)
        _non_negative(f"{path}.length_m", self.length_m)

    axle_offsets_m = (0.0,)

    @property
    def total_mass_kg(self) -> float:
        return self.mass_kg

    @property
    def wheel_masses_kg(self) -> Tuple[float, ...]:
        return (self.mass_kg,)


@dataclass(frozen=True)
class MovingForce:
    """Constant downward axle loads (N) at offsets behind the vehicle front (m); no interaction."""
    axle_loads_N: Tuple[float, ...] = (1.0e5,)
    axle_offsets_m: Tuple[float, ...] = (0.0,)
    length_m: Optional[float] = None
    type: str = field(default="moving_force", init=False)

    def __post_init__(self):
        object.__setattr__(self, "axle_loads_N", _numbers("axle_loads_N", self.axle_loads_N))
        object.__setattr__(self, "axle_offsets_m", _numbers("axle_offsets_m", self.axle_offsets_m))

    def validate(self, path: str) -> None:
        if len(self.axle_loads_N) == 0 or len(self.axle_loads_N) != len(self.axle_offsets_m):
            raise CaseError(f"{path}.axle_loads_N: {len(self.axle_loads_N)} loads for {len(self.axle_offsets_m)} axle_offsets_m; need the same number, at least one")
        for i, f in enumerate(self.axle_loads_N):
            _num(f"{path}.axle_loads_N[{i}]", f)
        for i, o in enumerate(self.axle_offsets_m):
            _non_negative(f"{path}.axle_offsets_m[{i}]", o)
        if self.length_m is not None:
            _non_negative(f"{path}.length_m", self.length_m)

    @property
    def resolved_length_m(self) -> float:
        return max(self.axle_offsets_m) if self.length_m is None else self.length_m


Vehicle = Union[Car, SprungMass, MovingMass, MovingForce]
VEHICLE_TYPES = {"car": Car, "sprung_mass": SprungMass, "moving_mass": MovingMass, "moving_force": MovingForce}


def vehicle_length_m(v: Vehicle) -> float:
    return v.resolved_length_m if isinstance(v, MovingForce) else v.length_m


# ----------------------------------------------------------------------------- tables
@dataclass(frozen=True)
class Train:
    """``preset`` names the car; ``cars`` of them run end to end unless ``vehicles`` lists
    explicit vehicles (front first), which then replace the preset convoy."""
    preset: str = "cat_linh_ha_dong"
    cars: int = 4
    speed_kmh: float = 35.0
    car: Car = field(default_factory=Car)
    vehicles: Optional[Tuple[Vehicle, ...]] = None

    def __post_init__(self):
        if self.vehicles is not None:
            object.__setattr__(self, "vehicles", tuple(self.vehicles))

    def validate(self, path: str = "train") -> None:
        _choice(f"{path}.preset", self.preset, tuple(presets.TRAINS))
        _int_at_least(f"{path}.cars", self.cars, 1)
        _positive(f"{path}.speed_kmh", self.speed_kmh)
        self.car.validate(f"{path}.car")
        if self.vehicles is not None:
            if len(self.vehicles) == 0:
                raise CaseError(f"{path}.vehicles: empty; give at least one vehicle or leave it out to use the preset")
            for i, v in enumerate(self.vehicles):
                if not isinstance(v, tuple(VEHICLE_TYPES.values())):
                    raise CaseError(f"{path}.vehicles[{i}] = {v!r}: must be one of {', '.join(VEHICLE_TYPES)}")
                v.validate(f"{path}.vehicles[{i}]")

    @property
    def resolved_vehicles(self) -> Tuple[Vehicle, ...]:
        return self.vehicles if self.vehicles is not None else (self.car,) * self.cars

    @property
    def speed_mps(self) -> float:
        return self.speed_kmh / 3.6


@dataclass(frozen=True)
class Track:
    """Rail on discrete supports. ``preset`` selects the support chain on the bridge:
    ``ballasted`` (seed Fig. 2), ``ballastless`` (seed Fig. 4), ``ballast_mass_on_deck``
    (TTB-2D's variant) or ``none`` (wheels on the bridge beam). Off the bridge the chain is
    always the ballasted embankment: pad → sleeper → ballast → ballast mass → sub-ballast → ground."""
    preset: str = "ballasted"
    rail_E_Pa: float = presets.SEED_TRACK["rail_E_Pa"]
    rail_I_m4: float = presets.SEED_TRACK["rail_I_m4"]
    rail_mass_per_length_kg_per_m: float = presets.SEED_TRACK["rail_mass_per_length_kg_per_m"]
    rail_damping_ratio: float = presets.SEED_TRACK["rail_damping_ratio"]
    rail_elements_per_sleeper: int = 2
    sleeper_spacing_m: float = presets.SEED_TRACK["sleeper_spacing_m"]
    pad_stiffness_N_per_m: float = presets.SEED_TRACK["pad_stiffness_N_per_m"]
    pad_damping_Ns_per_m: float = presets.SEED_TRACK["pad_damping_Ns_per_m"]
    sleeper_mass_kg: float = presets.SEED_TRACK["sleeper_mass_kg"]
    ballast_mass_kg: float = presets.SEED_TRACK["ballast_mass_kg"]
    ballast_stiffness_N_per_m: float = presets.SEED_TRACK["ballast_stiffness_N_per_m"]
    ballast_damping_Ns_per_m: float = presets.SEED_TRACK["ballast_damping_Ns_per_m"]
    subballast_stiffness_N_per_m: float = presets.SEED_TRACK["subballast_stiffness_N_per_m"]
    subballast_damping_Ns_per_m: float = presets.SEED_TRACK["subballast_damping_Ns_per_m"]
    under_sleeper_pad_stiffness_N_per_m: float = presets.SEED_TRACK["under_sleeper_pad_stiffness_N_per_m"]
    under_sleeper_pad_damping_Ns_per_m: float = presets.SEED_TRACK["under_sleeper_pad_damping_Ns_per_m"]
    extension_m: float = 10.0

    def validate(self, path: str = "track") -> None:
        _choice(f"{path}.preset", self.preset, tuple(presets.TRACKS))
        _int_at_least(f"{path}.rail_elements_per_sleeper", self.rail_elements_per_sleeper, 1)
        for f in dataclasses.fields(self):
            if f.name in ("preset", "rail_elements_per_sleeper"):
                continue
            v = getattr(self, f.name)
            if "damping" in f.name or f.name == "extension_m":
                _non_negative(f"{path}.{f.name}", v)
            else:
                _positive(f"{path}.{f.name}", v)


@dataclass(frozen=True)
class Bridge:
    """Decks in series, each simply supported (``continuous = false``), or one continuous beam
    over all spans (``continuous = true``). Supports are rigid unless
    ``support_vertical_stiffness_N_per_m`` is given; ``support_rotational_stiffness_Nm_per_rad``
    restrains rotation (0 = free)."""
    preset: str = "cat_linh_ha_dong_30m"
    spans_m: Tuple[float, ...] = presets.BRIDGES["cat_linh_ha_dong_30m"]["spans_m"]
    E_Pa: float = presets.BRIDGES["cat_linh_ha_dong_30m"]["E_Pa"]
    I_m4: float = presets.BRIDGES["cat_linh_ha_dong_30m"]["I_m4"]
    mass_per_length_kg_per_m: float = presets.BRIDGES["cat_linh_ha_dong_30m"]["mass_per_length_kg_per_m"]
    damping_ratio: float = presets.BRIDGES["cat_linh_ha_dong_30m"]["damping_ratio"]
    elements_per_sleeper: int = 2
    continuous: bool = False
    support_vertical_stiffness_N_per_m: Optional[float] = None
    support_rotational_stiffness_Nm_per_rad: float = 0.0

    def __post_init__(self):
        if isinstance(self.spans_m, (list, tuple)):
            object.__setattr__(self, "spans_m", tuple(self.spans_m))

    def validate(self, path: str = "bridge") -> None:
        _choice(f"{path}.preset", self.preset, tuple(presets.BRIDGES))
        if not isinstance(self.spans_m, tuple) or len(self.spans_m) == 0:
            raise CaseError(f"{path}.spans_m = {self.spans_m!r}: must be a non-empty list of span lengths in m")
        for i, s in enumerate(self.spans_m):
            _positive(f"{path}.spans_m[{i}]", s)
        _positive(f"{path}.E_Pa", self.E_Pa)
        _positive(f"{path}.I_m4", self.I_m4)
        _positive(f"{path}.mass_per_length_kg_per_m", self.mass_per_length_kg_per_m)
        _non_negative(f"{path}.damping_ratio", self.damping_ratio)
        if self.damping_ratio >= 1.0:
            raise CaseError(f"{path}.damping_ratio = {self.damping_ratio}: must be < 1 (a ratio, 0.01 = 1 %)")
        _int_at_least(f"{path}.elements_per_sleeper", self.elements_per_sleeper, 1)
        if not isinstance(self.continuous, bool):
            raise CaseError(f"{path}.continuous = {self.continuous!r}: must be true or false")
        if self.support_vertical_stiffness_N_per_m is not None:
            _positive(f"{path}.support_vertical_stiffness_N_per_m", self.support_vertical_stiffness_N_per_m)
        _non_negative(f"{path}.support_rotational_stiffness_Nm_per_rad", self.support_rotational_stiffness_Nm_per_rad)

    @property
    def length_m(self) -> float:
        return float(sum(self.spans_m))

    @property
    def span_starts_m(self) -> Tuple[float, ...]:
        out, x = [], 0.0
        for s in self.spans_m:
            out.append(x)
            x += s
        return tuple(out)


IRREGULARITY_TYPES = ("smooth", "samples", "fra", "fra_rad", "german", "sncf", "chinese_hsr")
RANDOM_TYPES = ("fra", "fra_rad", "german", "sncf", "chinese_hsr")
LEVELS = {"german": ("low", "high"), "sncf": ("good", "poor")}
SHAPE_FIELDS = {"dip": ("x0_m", "length_m", "depth_m"), "bump": ("x0_m", "length_m", "height_m"),
                "joint": ("x0_m", "step_m", "ramp_m"), "corrugation": ("wavelength_m", "amplitude_m", "x_start_m", "x_end_m")}


@dataclass(frozen=True)
class Irregularity:
    """Vertical rail-surface profile r(x) (m, rail higher = positive), x from the first deck's
    start, read by every wheel at its own position.

    ``type``: ``smooth`` (r = 0); ``samples`` (``x_m``/``r_m``, or a two-column ``file``); or a
    random profile from a spectrum: ``fra``/``fra_rad`` (``fra_class`` 1..6), ``german``
    (``level`` low/high), ``sncf`` (``level`` good/poor), ``chinese_hsr``; generated from ``seed``
    at ``dx_m`` over the wavelength band of the spectrum unless ``wavelength_min_m``/
    ``wavelength_max_m`` are given. ``shapes``: deterministic defects added on top, tables like
    ``{type = "dip", x0_m = 14.0, length_m = 0.5, depth_m = 0.003}`` (also ``bump``: height_m;
    ``joint``: step_m, ramp_m; ``corrugation``: wavelength_m, amplitude_m, x_start_m, x_end_m)."""
    type: str = "smooth"
    x_m: Tuple[float, ...] = ()
    r_m: Tuple[float, ...] = ()
    file: Optional[str] = None
    fra_class: int = 6
    level: Optional[str] = None
    seed: int = 0
    dx_m: float = 0.05
    wavelength_min_m: Optional[float] = None
    wavelength_max_m: Optional[float] = None
    shapes: Tuple[dict, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "x_m", _numbers("irregularity.x_m", self.x_m))
        object.__setattr__(self, "r_m", _numbers("irregularity.r_m", self.r_m))
        if isinstance(self.shapes, dict) or isinstance(self.shapes, str) or not hasattr(self.shapes, "__iter__"):
            raise CaseError(f"irregularity.shapes = {self.shapes!r}: must be a list of tables, e.g. [{{ type = \"dip\", ... }}]")
        object.__setattr__(self, "shapes", tuple(dict(s) if isinstance(s, dict) else s for s in self.shapes))

    def __hash__(self):
        return hash((self.type, self.x_m, self.r_m, self.file, self.fra_class, self.level, self.seed, self.dx_m,
                     self.wavelength_min_m, self.wavelength_max_m, tuple(tuple(sorted(s.items())) for s in self.shapes)))

    def validate(self, path: str = "irregularity") -> None:
        _choice(f"{path}.type", self.type, IRREGULARITY_TYPES)
        if self.file is not None and not isinstance(self.file, str):
            raise CaseError(f"{path}.file = {self.file!r}: must be a path (a string)")
        if self.type == "samples" and self.file is None:
            if len(self.x_m) < 2 or len(self.x_m) != len(self.r_m):
                raise CaseError(f"{path}: type 'samples' needs x_m and r_m of equal length >= 2 (got {len(self.x_m)} and {len(self.r_m)}), or a file")
        if self.type in ("fra", "fra_rad"):
            _choice(f"{path}.fra_class", self.fra_class, (1, 2, 3, 4, 5, 6))
        if self.level is not None:
            _choice(f"{path}.level", self.level, LEVELS.get(self.type, ()))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise CaseError(f"{path}.seed = {self.seed!r}: must be an integer >= 0")
        _positive(f"{path}.dx_m", self.dx_m)
        for f in ("wavelength_min_m", "wavelength_max_m"):
            if getattr(self, f) is not None:
                _positive(f"{path}.{f}", getattr(self, f))
        if self.wavelength_min_m is not None and self.wavelength_max_m is not None and self.wavelength_min_m >= self.wavelength_max_m:
            raise CaseError(f"{path}.wavelength_min_m = {self.wavelength_min_m}: must be < wavelength_max_m = {self.wavelength_max_m}")
        if self.type in RANDOM_TYPES:
            lo = self.wavelength_min_m if self.wavelength_min_m is not None else 0.5
            if lo < 2 * self.dx_m:
                raise CaseError(f"{path}.dx_m = {self.dx_m}: must be <= half the shortest wavelength ({lo} m)")
        for i, sh in enumerate(self.shapes):
            p = f"{path}.shapes[{i}]"
            if not isinstance(sh, dict):
                raise CaseError(f"{p}: must be a table with a 'type' key")
            kind = sh.get("type")
            _choice(f"{p}.type", kind, tuple(SHAPE_FIELDS))
            fields = SHAPE_FIELDS[kind]
            for k in sh:
                if k != "type" and k not in fields:
                    raise CaseError(f"{p}.{k}: unknown key; known keys for {kind!r}: {', '.join(fields)}")
            required = [f for f in fields if f not in ("ramp_m", "x_start_m", "x_end_m")]
            for f in required:
                if f not in sh:
                    raise CaseError(f"{p}.{f}: required for a {kind!r}")
            for k in fields:
                if k in sh:
                    _num(f"{p}.{k}", sh[k])
            for k in ("length_m", "wavelength_m"):
                if k in sh:
                    _positive(f"{p}.{k}", sh[k])
            if "ramp_m" in sh:
                _non_negative(f"{p}.ramp_m", sh["ramp_m"])


CONTACT_LAWS = ("hertz", "linear", "bonded")
# quasi_static: static equilibrium at the start, with the velocities of that equilibrium moving
# with the train (no start-up jolt); rest: zero velocities (TTB-2D, DESIGN §2's minimum).
INITIAL_STATES = ("quasi_static", "rest")


@dataclass(frozen=True)
class Solver:
    """Time integration (Newmark-β, average acceleration by default) and contact law.
    ``approach_m``: distance of the front axle before the first deck at t = 0 (negative: on it)."""
    dt_s: float = 0.001
    contact: str = "hertz"
    contact_stiffness_N_per_m: Optional[float] = None
    wheel_radius_m: float = 0.42
    approach_m: float = 30.0
    departure_m: float = 30.0
    free_vibration_s: float = 0.0
    newmark_beta: float = 0.25
    newmark_gamma: float = 0.5
    record_every: int = 1
    initial_state: str = "quasi_static"

    def validate(self, path: str = "solver") -> None:
        _choice(f"{path}.initial_state", self.initial_state, INITIAL_STATES)
        _positive(f"{path}.dt_s", self.dt_s)
        _choice(f"{path}.contact", self.contact, CONTACT_LAWS)
        if self.contact_stiffness_N_per_m is not None:
            _positive(f"{path}.contact_stiffness_N_per_m", self.contact_stiffness_N_per_m)
        _positive(f"{path}.wheel_radius_m", self.wheel_radius_m)
        _num(f"{path}.approach_m", self.approach_m)
        _non_negative(f"{path}.departure_m", self.departure_m)
        _non_negative(f"{path}.free_vibration_s", self.free_vibration_s)
        _positive(f"{path}.newmark_beta", self.newmark_beta)
        _positive(f"{path}.newmark_gamma", self.newmark_gamma)
        if self.newmark_gamma < 0.5 or self.newmark_beta < 0.25 * (0.5 + self.newmark_gamma) ** 2 - 1e-12:
            raise CaseError(f"{path}.newmark_beta = {self.newmark_beta}, newmark_gamma = {self.newmark_gamma}: "
                            "allowed are gamma >= 0.5 and beta >= (gamma + 0.5)^2 / 4 (unconditionally stable)")
        _int_at_least(f"{path}.record_every", self.record_every, 1)


@dataclass(frozen=True)
class Output:
    """``sections_m``: deck sections (m from the first deck's start) recorded every step; the
    default is every span's quarter points and midspan. Midspans are always recorded."""
    sections_m: Optional[Tuple[float, ...]] = None
    full_field: bool = False

    def __post_init__(self):
        if self.sections_m is not None:
            object.__setattr__(self, "sections_m", _numbers("output.sections_m", self.sections_m))

    def validate(self, path: str = "output", bridge: Optional[Bridge] = None) -> None:
        if not isinstance(self.full_field, bool):
            raise CaseError(f"{path}.full_field = {self.full_field!r}: must be true or false")
        if self.sections_m is not None:
            for i, x in enumerate(self.sections_m):
                _num(f"{path}.sections_m[{i}]", x)
                if bridge is not None and not (0.0 <= x <= bridge.length_m):
                    raise CaseError(f"{path}.sections_m[{i}] = {x}: must lie on the bridge, 0 .. {bridge.length_m} m")


@dataclass(frozen=True)
class Case:
    """One simulation: train, track, bridge, irregularity, solver, output. Pure data."""
    train: Train = field(default_factory=Train)
    track: Track = field(default_factory=Track)
    bridge: Bridge = field(default_factory=Bridge)
    irregularity: Irregularity = field(default_factory=Irregularity)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)
    checks: Checks = field(default_factory=Checks)

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        for name, typ in (("train", Train), ("track", Track), ("bridge", Bridge), ("irregularity", Irregularity),
                          ("solver", Solver), ("output", Output)):
            if not isinstance(getattr(self, name), typ):
                raise CaseError(f"{name}: must be a ttbi.{typ.__name__}, got {type(getattr(self, name)).__name__}")
        self.train.validate("train")
        self.track.validate("track")
        self.bridge.validate("bridge")
        self.irregularity.validate("irregularity")
        self.solver.validate("solver")
        self.output.validate("output", self.bridge)
        if not isinstance(self.checks, Checks):
            raise CaseError(f"checks: must be a ttbi.Checks, got {type(self.checks).__name__}")
        self.checks.validate("checks")
        if self.solver.approach_m < -self.bridge.length_m:
            raise CaseError(f"solver.approach_m = {self.solver.approach_m}: must be >= -{self.bridge.length_m} "
                            "(the bridge length; negative values start the front axle on the bridge)")

    def with_speed_kmh(self, speed_kmh: float) -> "Case":
        """A new Case, identical but for the train speed (km/h)."""
        return dataclasses.replace(self, train=dataclasses.replace(self.train, speed_kmh=speed_kmh))

    def replace(self, **tables) -> "Case":
        return dataclasses.replace(self, **tables)

    @classmethod
    def from_dict(cls, d: dict) -> "Case":
        from .config import case_from_dict
        return case_from_dict(d)

    def to_dict(self) -> dict:
        from .config import case_to_dict
        return case_to_dict(self)
