"""The case schema: frozen dataclasses (pure data, picklable), validated on construction, and
their conversion to and from plain dicts (the content of a TOML case file).

Every field carries its SI unit in its name. A ``Case`` holds one table per TOML section
(``train``, ``track``, ``bridge``, ``irregularity``, ``solver``, ``output``); every field has a
default from the seed case, so ``Case()`` is the Cat Linh – Ha Dong case of the seed paper.
A table's ``preset`` fills the fields not given (``Train(preset="x", speed_kmh=80)``).
Rules about how the numbers fit together physically (vehicle geometry, Newmark stability, the
wheels' travel, the run's size) belong to the core and are checked by it before any computation.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

from ttbi.codes import en1991
from ttbi.errors import CaseError
from ttbi.schema import presets, trains
from ttbi.schema.case_display import flat as _flat
from ttbi.schema.case_display import short as _short
from ttbi.schema.limits import Checks  # the [checks] table: limits of the design checks
from ttbi.schema.report_table import Report  # the [report] table: the report's title block
from ttbi.schema.shapes import SHAPE_TYPES, Bump, Corrugation, Dip, Joint, Shape, shape_from_dict  # noqa: F401
from ttbi.schema.validation import build_table as _build
from ttbi.schema.validation import check_fields, checked, choice, normalise_fields, numbers, shown
from ttbi.schema.validation import check_keys as _check_keys
from ttbi.schema.validation import init_names as _init_names
from ttbi.schema.vehicles import VEHICLE_TYPES, Car, MovingForce, MovingMass, SprungMass, Vehicle, vehicle_from_dict  # noqa: F401
from ttbi.schema.window import WindowMargins

__all__ = ["Bridge", "Bump", "Car", "Case", "CaseError", "Checks", "Corrugation", "Dip", "Irregularity", "Joint",
           "MovingForce", "MovingMass", "Output", "Solver", "SprungMass", "Track", "Train", "case_from_dict", "case_to_dict"]


# ----------------------------------------------------------------------------- train
@dataclass(frozen=True)
class Train:
    """``preset`` names a train (``ttbi presets``): either ``cars`` copies of a ``car`` end to
    end, or a fixed list of vehicles. Fields not given come from the preset; ``vehicles``
    (front first) replaces the preset's convoy."""
    preset: str = "cat_linh_ha_dong"
    cars: Optional[int] = checked(None, "integer", at_least=1)
    speed_kmh: float = checked(None, "positive")  # (filled from ``preset`` on construction)
    car: Optional[Car] = None
    vehicles: Optional[Tuple[Vehicle, ...]] = None

    def __post_init__(self):
        known = trains.train_presets()
        p = known.get(self.preset) if isinstance(self.preset, str) else None
        if p is None:
            choice("train.preset", self.preset, tuple(known))  # refuses it: the one "unknown" message
        if self.vehicles is not None:
            if isinstance(self.vehicles, (str, bytes, dict)) or not hasattr(self.vehicles, "__iter__"):
                raise CaseError(f"train.vehicles = {shown(self.vehicles)}: must be a list of vehicles")
            object.__setattr__(self, "vehicles", tuple(self.vehicles))
        elif "vehicles" in p:
            object.__setattr__(self, "vehicles", tuple(vehicle_from_dict(f"presets.TRAINS[{self.preset!r}].vehicles[{i}]", v)
                                                       for i, v in enumerate(p["vehicles"])))
        if self.speed_kmh is None:
            object.__setattr__(self, "speed_kmh", float(p["speed_kmh"]))
        if self.cars is None:
            object.__setattr__(self, "cars", int(p.get("cars", 1)))
        if self.car is None and "car" in p:
            object.__setattr__(self, "car", Car(**p["car"]))
        normalise_fields(self)

    def validate(self, path: str = "train") -> None:
        check_fields(self, path)
        if self.car is not None:
            if not isinstance(self.car, Car):
                raise CaseError(f"{path}.car = {shown(self.car)}: must be a ttbi.Car")
            self.car.validate(f"{path}.car")
        if self.vehicles is not None:
            if len(self.vehicles) == 0:
                raise CaseError(f"{path}.vehicles: empty; give at least one vehicle or leave it out to use the preset")
            for i, v in enumerate(self.vehicles):
                if not isinstance(v, tuple(VEHICLE_TYPES.values())):
                    raise CaseError(f"{path}.vehicles[{i}] = {shown(v)}: must be one of {', '.join(VEHICLE_TYPES)}")
                v.validate(f"{path}.vehicles[{i}]")
        elif self.car is None:
            raise CaseError(f"{path}: preset {shown(self.preset)} has no car; give train.vehicles")

    @property
    def resolved_vehicles(self) -> Tuple[Vehicle, ...]:
        """The convoy, front first."""
        # (validate() refuses a train with neither vehicles nor a car)
        return self.vehicles if self.vehicles is not None else (self.car,) * self.cars  # type: ignore[operator,return-value]

    @property
    def speed_mps(self) -> float:
        return self.speed_kmh / 3.6


# ----------------------------------------------------------------------------- track
@dataclass(frozen=True)
class Track:
    """Rail on discrete supports. ``preset`` selects the support chain on the bridge:
    ``ballasted`` (seed Fig. 2), ``ballastless`` (seed Fig. 4), ``ballast_mass_on_deck``
    (TTB-2D's variant) or ``none`` (wheels on the bridge beam). Off the bridge the chain is
    always the ballasted embankment: pad → sleeper → ballast → ballast mass → sub-ballast → ground.
    ``sleeper_offset_m``: distance of the first sleeper from each deck's left support (m); the
    default (None) is half a spacing, so no sleeper stands on a support; TTB-2D's layout is 0.
    ``max_train_length_m``: the longest train (first to last axle, m) the track is laid for
    (default None: the case's own); trains up to it then share one mesh (docs/model.md §6).
    ``laid_beyond_decks_m``: moving forces only, the track laid this far (m) beyond the decks
    instead of under the whole train; axles off it carry no load (docs/model.md §6).
    ``ballast_from_geometry``: a table of the ballast pyramid model's inputs (``ttbi.ballast``,
    the seed's eqs. 5–8); when given, its mass and stiffness replace ``ballast_mass_kg`` and
    ``ballast_stiffness_N_per_m``."""
    preset: str = checked("ballasted", "choice", allowed=tuple(presets.TRACKS))
    rail_E_Pa: float = checked(presets.SEED_TRACK["rail_E_Pa"], "positive")
    rail_I_m4: float = checked(presets.SEED_TRACK["rail_I_m4"], "positive")
    rail_mass_per_length_kg_per_m: float = checked(presets.SEED_TRACK["rail_mass_per_length_kg_per_m"], "positive")
    rail_damping_ratio: float = checked(presets.SEED_TRACK["rail_damping_ratio"], "non_negative")
    rail_elements_per_sleeper: int = checked(2, "integer", at_least=1)
    sleeper_spacing_m: float = checked(presets.SEED_TRACK["sleeper_spacing_m"], "positive")
    sleeper_offset_m: Optional[float] = checked(None, "non_negative", optional=True)
    pad_stiffness_N_per_m: float = checked(presets.SEED_TRACK["pad_stiffness_N_per_m"], "positive")
    pad_damping_Ns_per_m: float = checked(presets.SEED_TRACK["pad_damping_Ns_per_m"], "non_negative")
    sleeper_mass_kg: float = checked(presets.SEED_TRACK["sleeper_mass_kg"], "positive")
    ballast_mass_kg: float = checked(presets.SEED_TRACK["ballast_mass_kg"], "positive")
    ballast_stiffness_N_per_m: float = checked(presets.SEED_TRACK["ballast_stiffness_N_per_m"], "positive")
    ballast_damping_Ns_per_m: float = checked(presets.SEED_TRACK["ballast_damping_Ns_per_m"], "non_negative")
    subballast_stiffness_N_per_m: float = checked(presets.SEED_TRACK["subballast_stiffness_N_per_m"], "positive")
    subballast_damping_Ns_per_m: float = checked(presets.SEED_TRACK["subballast_damping_Ns_per_m"], "non_negative")
    under_sleeper_pad_stiffness_N_per_m: float = checked(presets.SEED_TRACK["under_sleeper_pad_stiffness_N_per_m"], "positive")
    under_sleeper_pad_damping_Ns_per_m: float = checked(presets.SEED_TRACK["under_sleeper_pad_damping_Ns_per_m"], "non_negative")
    extension_m: float = checked(10.0, "non_negative")
    max_train_length_m: Optional[float] = checked(None, "positive", optional=True)  # the extent is the core's rule
    laid_beyond_decks_m: Optional[float] = checked(None, "positive", optional=True)  # the least is the core's rule
    ballast_from_geometry: Optional[Any] = None

    def __post_init__(self):
        normalise_fields(self)
        g = self.ballast_from_geometry
        if isinstance(g, dict):
            from ttbi.schema.ballast import BallastGeometry
            object.__setattr__(self, "ballast_from_geometry", _build(BallastGeometry, "track.ballast_from_geometry", g))

    @property
    def ballast_mass_and_stiffness(self) -> Tuple[float, float]:
        """(ballast mass kg, ballast stiffness N/m) per sleeper: from ``ballast_from_geometry``
        (Zhai's pyramid model) when given, else the two fields."""
        if self.ballast_from_geometry is not None:
            return self.ballast_from_geometry.per_sleeper(self.sleeper_spacing_m)
        return self.ballast_mass_kg, self.ballast_stiffness_N_per_m

    def validate(self, path: str = "track") -> None:
        check_fields(self, path)
        if self.ballast_from_geometry is not None:
            from ttbi.schema.ballast import BallastGeometry
            if not isinstance(self.ballast_from_geometry, BallastGeometry):
                raise CaseError(f"{path}.ballast_from_geometry = {shown(self.ballast_from_geometry)}: must be a table of the pyramid model's inputs")
            self.ballast_from_geometry.validate(f"{path}.ballast_from_geometry", self.sleeper_spacing_m)
        if self.sleeper_offset_m is not None:  # the core's rule (rust/spec/), asked at construction
            from ttbi import _core
            msg = _core.sleeper_offset_error(float(self.sleeper_offset_m), float(self.sleeper_spacing_m))
            if msg:
                raise CaseError(msg)  # the core names it track.sleeper_offset_m, the case's key


# ----------------------------------------------------------------------------- bridge
DAMPING_FITS = ("deck", "bare_girder", "with_track_mass")


@dataclass(frozen=True)
class Bridge:
    """Decks in series, each simply supported (``continuous = false``), or one continuous beam
    (``continuous = true``). Supports are rigid unless ``support_vertical_stiffness_N_per_m`` is
    given; ``support_rotational_stiffness_Nm_per_rad`` restrains rotation (0 = free).
    ``damping_fit``: the mass of the deck's damping (Rayleigh fit or modes): the deck beam as
    modelled, girder plus any smeared track mass (``deck``); the bare girder (``bare_girder``,
    TTB-2D); or with all track mass on it (``with_track_mass``; docs/model.md). Fields not given
    come from ``preset``."""
    preset: str = "cat_linh_ha_dong_30m"
    # (None in the declaration only: filled from ``preset`` on construction, never None after)
    spans_m: Tuple[float, ...] = checked(None, "positives", non_empty=True)
    E_Pa: float = checked(None, "positive")
    I_m4: float = checked(None, "positive")
    mass_per_length_kg_per_m: float = checked(None, "positive")
    damping_ratio: float = checked(None, "ratio")
    elements_per_sleeper: int = checked(2, "integer", at_least=1)
    continuous: bool = checked(False, "boolean")
    support_vertical_stiffness_N_per_m: Optional[float] = checked(None, "positive", optional=True)
    support_rotational_stiffness_Nm_per_rad: float = checked(0.0, "non_negative")
    damping_fit: str = checked("deck", "choice", allowed=DAMPING_FITS)
    # Rayleigh anchors (Hz) instead of damping_fit's first two modes (modes between get less).
    rayleigh_frequencies_hz: Optional[Tuple[float, ...]] = checked(None, "positives", optional=True)
    # Modal damping instead (docs/model.md): deck modes up to this frequency (Hz) at damping_ratio.
    modal_damping_cutoff_hz: Optional[float] = checked(None, "positive", optional=True)
    # Read by the EN 1991-2 assessment only (ttbi.assess), never sent to the core: the deck type
    # of Table 6.6 and the ballast bounds of §6.4.6.3.2(3) (docs/checks.md).
    deck_type: str = checked("prestressed_concrete", "choice", allowed=en1991.DECK_TYPES)
    ballast_density_min_kg_per_m3: float = checked(1700.0, "positive")
    ballast_density_max_kg_per_m3: float = checked(2100.0, "positive")
    ballast_depth_tolerance: float = checked(0.30, "ratio")  # 0.30 = ±30 %
    future_track_lift_m: float = checked(0.0, "non_negative")

    def __post_init__(self):
        p = presets.BRIDGES.get(self.preset) if isinstance(self.preset, str) else None
        if p is None:
            choice("bridge.preset", self.preset, tuple(presets.BRIDGES))
        for k in ("spans_m", "E_Pa", "I_m4", "mass_per_length_kg_per_m", "damping_ratio"):
            if getattr(self, k) is None:
                object.__setattr__(self, k, p[k])
        normalise_fields(self)

    def validate(self, path: str = "bridge") -> None:
        check_fields(self, path)
        r = self.rayleigh_frequencies_hz
        if r is not None and (len(r) != 2 or not r[0] < r[1]):
            raise CaseError(f"{path}.rayleigh_frequencies_hz = {list(r)!r}: must be two frequencies [f_a, f_b] in Hz, "
                            "0 < f_a < f_b (or absent: damping_fit's first two modes)")
        if r is not None and self.modal_damping_cutoff_hz is not None:
            raise CaseError(f"{path}.modal_damping_cutoff_hz = {self.modal_damping_cutoff_hz!r}: excludes "
                            f"{path}.rayleigh_frequencies_hz = {list(r)!r}; give one of the two")
        if self.ballast_density_max_kg_per_m3 < self.ballast_density_min_kg_per_m3:
            raise CaseError(f"{path}.ballast_density_max_kg_per_m3 = {self.ballast_density_max_kg_per_m3}: must be >= "
                            f"ballast_density_min_kg_per_m3 = {self.ballast_density_min_kg_per_m3}")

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


# ----------------------------------------------------------------------------- irregularity
IRREGULARITY_TYPES = ("smooth", "samples", "fra", "fra_rad", "german", "sncf", "chinese_hsr")
RANDOM_TYPES = ("fra", "fra_rad", "german", "sncf", "chinese_hsr")
LEVELS = {"german": ("low", "high"), "sncf": ("good", "poor")}
INTERPOLATIONS = ("linear", "pchip", "cubic")


@dataclass(frozen=True)
class Irregularity:
    """Vertical rail-surface profile r(x) (m, rail higher = positive), x from the first deck's
    start, read by every wheel at its own position.

    ``type``: ``smooth`` (r = 0); ``samples`` (``x_m``/``r_m``, or a two-column ``file``); or a
    random profile from a spectrum: ``fra``/``fra_rad`` (``fra_class`` 1..6), ``german``
    (``level`` low/high), ``sncf`` (``level`` good/poor), ``chinese_hsr``; generated from ``seed``
    at ``dx_m`` over the wavelength band of the spectrum unless ``wavelength_min_m``/
    ``wavelength_max_m`` are given. ``shapes``: deterministic defects added on top (``Dip``,
    ``Bump``, ``Joint``, ``Corrugation``, or tables like ``{type = "dip", x0_m = 14.0,
    length_m = 0.5, depth_m = 0.003}``). ``interpolation`` between samples: ``linear`` (the
    default), ``pchip`` or ``cubic`` (scipy's PchipInterpolator / CubicSpline; smooth samples
    avoid the kinks of linear interpolation, which excite the contact at the sample-passing
    frequency v/dx)."""
    type: str = checked("smooth", "choice", allowed=IRREGULARITY_TYPES)
    x_m: Tuple[float, ...] = ()
    r_m: Tuple[float, ...] = ()
    file: Optional[str] = None
    fra_class: int = checked(6, "choice", allowed=(1, 2, 3, 4, 5, 6))
    level: Optional[str] = None
    seed: int = checked(0, "integer", at_least=0)
    dx_m: float = checked(0.05, "positive")
    wavelength_min_m: Optional[float] = checked(None, "positive", optional=True)
    wavelength_max_m: Optional[float] = checked(None, "positive", optional=True)
    shapes: Tuple[Shape, ...] = ()
    interpolation: str = checked("linear", "choice", allowed=INTERPOLATIONS)

    def __post_init__(self):
        normalise_fields(self)
        object.__setattr__(self, "x_m", numbers("irregularity.x_m", self.x_m))
        object.__setattr__(self, "r_m", numbers("irregularity.r_m", self.r_m))
        if isinstance(self.shapes, (dict, str, bytes)) or not hasattr(self.shapes, "__iter__"):
            raise CaseError(f"irregularity.shapes = {shown(self.shapes)}: must be a list of tables, e.g. [{{ type = \"dip\", ... }}]")
        object.__setattr__(self, "shapes", tuple(shape_from_dict(f"irregularity.shapes[{i}]", s) for i, s in enumerate(self.shapes)))

    def unused_fields(self) -> Tuple[str, ...]:
        """The fields this profile's type does not read (``seed`` of a smooth track, ``level``
        of an FRA spectrum, ...): they do not change the run, so they are not part of its
        identity (``Case.identity``)."""
        random, samples = self.type in RANDOM_TYPES, self.type == "samples"
        sampled = samples or bool(self.shapes) or random  # a profile handed to the core at all
        unused = []
        if not random:
            unused += ["seed", "wavelength_min_m", "wavelength_max_m"]
        if self.type not in ("fra", "fra_rad"):
            unused.append("fra_class")
        if self.type not in LEVELS:
            unused.append("level")
        if samples or not sampled:
            unused.append("dx_m")
        if not samples:
            unused.append("file")
        if not samples or self.file is not None:
            unused += ["x_m", "r_m"]
        if not sampled:
            unused.append("interpolation")
        return tuple(unused)

    def validate(self, path: str = "irregularity") -> None:
        # Every declared rule is checked whatever the type: a value read back from a file must be the value written.
        check_fields(self, path)
        if self.file is not None and not isinstance(self.file, str):
            raise CaseError(f"{path}.file = {shown(self.file)}: must be a path (a string)")
        if self.type == "samples" and self.file is None:
            if len(self.x_m) < 2 or len(self.x_m) != len(self.r_m):
                raise CaseError(f"{path}: type 'samples' needs x_m and r_m of equal length >= 2 (got {len(self.x_m)} and {len(self.r_m)}), or a file")
        if self.level is not None:
            choice(f"{path}.level", self.level, LEVELS.get(self.type, ()))
        if self.wavelength_min_m is not None and self.wavelength_max_m is not None and self.wavelength_min_m >= self.wavelength_max_m:
            raise CaseError(f"{path}.wavelength_min_m = {self.wavelength_min_m}: must be < wavelength_max_m = {self.wavelength_max_m}")
        if self.type in RANDOM_TYPES:
            lo = self.wavelength_min_m if self.wavelength_min_m is not None else 0.5
            if lo < 2 * self.dx_m:
                raise CaseError(f"{path}.dx_m = {self.dx_m}: must be <= half the shortest wavelength ({lo} m)")
        for i, sh in enumerate(self.shapes):
            sh.validate(f"{path}.shapes[{i}]")


# ----------------------------------------------------------------------------- solver, output
CONTACT_LAWS = ("hertz", "linear", "bonded")
# quasi_static: static equilibrium at the start, with the velocities of that equilibrium moving
# with the train (no start-up jolt); rest: zero velocities (TTB-2D).
INITIAL_STATES = ("quasi_static", "rest")
# solver.window: "auto" (a moving window where it pays: rust/fe/stepper/window, docs/model.md), "off"
# (always the full model, for checking), or its margins, a table (schema/window.py, for checking).
WINDOW_MODES = ("auto", "off")


def _core_default(name: str, kind, rule: str, **args):
    """A field whose default the core owns (rust/spec/), read from it, with its declared check."""
    def default():
        from ttbi import _core
        return kind(getattr(_core, name))
    return checked(rule=rule, default_factory=default, **args)


@dataclass(frozen=True)
class Solver:
    """Time integration (Newmark-β, average acceleration by default) and contact law.
    ``approach_m``: distance of the front axle before the first deck at t = 0 (negative: on it).
    ``contact_stiffness_N_per_m``: the linear/bonded law's stiffness (default: the Hertz tangent
    at each wheel's static load). ``max_steps``: a run needing more time steps is refused before
    it starts (a guard against a dt or speed typo); raise it to run such a case anyway.
    ``min_steps_per_deck_period``: a dt resolving the lowest deck mode with fewer steps is refused
    (0 turns the check off, e.g. for a static check on a deliberately rigid deck).
    ``window``: "auto" (a moving window of whole decks on a line long enough for it to pay; the
    result's ``attrs["window"]`` says what ran), "off" (the full model) or its margins (schema/window.py)."""
    dt_s: float = checked(0.001, "positive")
    contact: str = checked("hertz", "choice", allowed=CONTACT_LAWS)
    contact_stiffness_N_per_m: Optional[float] = checked(None, "positive", optional=True)
    wheel_radius_m: float = checked(0.42, "positive")
    approach_m: float = checked(30.0, "number")
    departure_m: float = checked(30.0, "non_negative")
    free_vibration_s: float = checked(0.0, "non_negative")
    newmark_beta: float = _core_default("DEFAULT_NEWMARK_BETA", float, "positive")
    newmark_gamma: float = _core_default("DEFAULT_NEWMARK_GAMMA", float, "positive")
    record_every: int = _core_default("DEFAULT_RECORD_EVERY", int, "integer", at_least=1)
    initial_state: str = checked("quasi_static", "choice", allowed=INITIAL_STATES)
    max_steps: int = _core_default("DEFAULT_MAX_STEPS", int, "integer", at_least=1)
    min_steps_per_deck_period: float = _core_default("DEFAULT_MIN_STEPS_PER_DECK_PERIOD", float, "non_negative")
    window: Any = checked("auto", "choice", allowed=WINDOW_MODES)

    def __post_init__(self):
        normalise_fields(self)
        if isinstance(self.window, dict):
            object.__setattr__(self, "window", _build(WindowMargins, "solver.window", self.window))

    def validate(self, path: str = "solver") -> None:
        from ttbi import _core
        check_fields(self, path, skip=("window",) if isinstance(self.window, WindowMargins) else ())
        if isinstance(self.window, WindowMargins):
            self.window.validate(f"{path}.window")
        msg = _core.newmark_stability_error(float(self.newmark_beta), float(self.newmark_gamma))
        if msg:
            raise CaseError(msg)


@dataclass(frozen=True)
class Output:
    """``sections_m``: deck sections (m from the first deck's start) recorded every step; the
    default is every span's quarter points and midspan. Midspans are always recorded. Each is a
    node of the deck mesh (the core adds it). ``probe_sections_m``: more sections recorded every
    step but never added to the mesh: read through the beam elements' shape functions (Hermite
    cubics) of the mesh as built, so recording them does not change the answer (the design
    checks' near-support sections). ``full_field``: also record every infrastructure DOF's
    displacement and velocity."""
    sections_m: Optional[Tuple[float, ...]] = checked(None, "numbers", optional=True)
    full_field: bool = checked(False, "boolean")
    probe_sections_m: Optional[Tuple[float, ...]] = checked(None, "numbers", optional=True)

    def __post_init__(self):
        for f in ("sections_m", "probe_sections_m"):
            if getattr(self, f) is not None:
                object.__setattr__(self, f, numbers(f"output.{f}", getattr(self, f)))

    def validate(self, path: str = "output", bridge: Optional[Bridge] = None) -> None:
        check_fields(self, path)
        for f in ("sections_m", "probe_sections_m"):
            if getattr(self, f) is not None and bridge is not None:
                for i, x in enumerate(getattr(self, f)):
                    if not (0.0 <= x <= bridge.length_m):
                        raise CaseError(f"{path}.{f}[{i}] = {x}: must lie on the bridge, 0 .. {bridge.length_m} m")


# ----------------------------------------------------------------------------- case
TABLES = ("train", "track", "bridge", "irregularity", "solver", "output", "checks", "report")


@dataclass(frozen=True)
class Case:
    """One simulation: train, track, bridge, irregularity, solver, output, and the limits of the
    design checks judged after the run. Pure data."""
    train: Train = field(default_factory=Train)
    track: Track = field(default_factory=Track)
    bridge: Bridge = field(default_factory=Bridge)
    irregularity: Irregularity = field(default_factory=Irregularity)
    solver: Solver = field(default_factory=Solver)
    output: Output = field(default_factory=Output)
    checks: Checks = field(default_factory=Checks)
    report: Report = field(default_factory=Report)

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        for name, typ in (("train", Train), ("track", Track), ("bridge", Bridge), ("irregularity", Irregularity),
                          ("solver", Solver), ("output", Output), ("checks", Checks), ("report", Report)):
            if not isinstance(getattr(self, name), typ):
                raise CaseError(f"{name}: must be a ttbi.{typ.__name__}, got {type(getattr(self, name)).__name__}")
        self.train.validate("train")
        self.track.validate("track")
        self.bridge.validate("bridge")
        self.irregularity.validate("irregularity")
        self.solver.validate("solver")
        self.output.validate("output", self.bridge)
        self.checks.validate("checks")
        self.report.validate("report")
        from ttbi import _core  # the core's rule (rust/spec/), asked at construction
        msg = _core.approach_error(float(self.solver.approach_m), float(self.bridge.length_m))
        laid = self.track.laid_beyond_decks_m
        if not msg and laid is not None:
            moving = [isinstance(v, MovingForce) for v in self.train.resolved_vehicles]
            msg = _core.laid_beyond_decks_error(float(laid), self.track.preset, self.track.max_train_length_m is not None,
                                                moving.index(False) if False in moving else None)
        if msg:
            raise CaseError(msg)

    def identity(self) -> "Case":
        """The case with every field it does not use reset to its default (e.g. the seed of a
        smooth track): two cases that run the same passage have equal identities, so a study
        runs and reports them once (the run id is a hash of the identity's TOML)."""
        irr, base = self.irregularity, self if self.report == Report() else dataclasses.replace(self, report=Report())
        unused = irr.unused_fields()
        if not unused:
            return base
        defaults = {f.name: (f.default if f.default is not dataclasses.MISSING else f.default_factory())  # type: ignore[operator]
                    for f in dataclasses.fields(Irregularity) if f.name in unused}
        return dataclasses.replace(base, irregularity=dataclasses.replace(irr, **defaults))

    # ------------------------------------------------------------------ notebook display
    def differences_from_seed(self) -> Dict[str, Tuple[Any, Any]]:
        """{dotted field: (this case's value, the seed case's value)} for every field that
        differs from ``Case()`` (a field absent on one side shows as None)."""
        mine, seed = _flat(case_to_dict(self)), _flat(case_to_dict(_seed_case()))
        return {k: (mine.get(k), seed.get(k)) for k in list(mine) + [k for k in seed if k not in mine]
                if mine.get(k) != seed.get(k)}

    def __repr__(self) -> str:
        diff = self.differences_from_seed()
        if not diff:
            return "Case(the seed case: Cat Linh - Ha Dong, 30 m span)"
        diff = {k: vs for k, vs in diff.items() if vs[0] is not None}  # fields this case does not set: in the HTML table
        shown = [f"{k}={_short(v)}" for k, (v, _) in list(diff.items())[:8]]
        more = f", ... {len(diff) - 8} more" if len(diff) > 8 else ""
        return f"Case({', '.join(shown)}{more})"

    def _repr_html_(self) -> str:
        import html
        diff = self.differences_from_seed()
        if not diff:
            return "<b>ttbi.Case</b>: the seed case (Cat Linh &ndash; Ha Dong, 30 m span)"
        rows = "".join(f"<tr><td><code>{html.escape(k)}</code></td><td>{html.escape(_short(v))}</td>"
                       f"<td>{html.escape(_short(s))}</td></tr>" for k, (v, s) in diff.items())
        return (f"<b>ttbi.Case</b>: {len(diff)} field(s) differ from the seed case"
                f"<table><thead><tr><th>field</th><th>value</th><th>seed</th></tr></thead><tbody>{rows}</tbody></table>")

    def with_speed_kmh(self, speed_kmh: float) -> "Case":
        """A new Case, identical but for the train speed (km/h)."""
        return dataclasses.replace(self, train=dataclasses.replace(self.train, speed_kmh=speed_kmh))

    def replace(self, **tables: Any) -> "Case":
        return dataclasses.replace(self, **tables)

    @classmethod
    def from_dict(cls, d: dict) -> "Case":
        return case_from_dict(d)

    def to_dict(self) -> dict:
        return case_to_dict(self)


@functools.lru_cache(maxsize=1)
def _seed_case() -> "Case":
    return Case()


# ----------------------------------------------------------------------------- dict conversion
def train_from_dict(t: Dict[str, Any]) -> Train:
    _check_keys("train", t, _init_names(Train))
    kw = {k: v for k, v in t.items() if k in ("preset", "cars", "speed_kmh")}
    if "car" in t:
        name = t.get("preset", "cat_linh_ha_dong")
        preset = trains.train_presets().get(name, {}) if isinstance(name, str) else {}  # a bad name: Train says so
        preset = preset if isinstance(preset, dict) else {}
        kw["car"] = _build(Car, "train.car", {**preset.get("car", {}), **_checked_table("train.car", t["car"])})
    if "vehicles" in t:
        if not isinstance(t["vehicles"], (list, tuple)):
            raise CaseError(f"train.vehicles: must be a list of tables, got {shown(t['vehicles'])}")
        kw["vehicles"] = tuple(vehicle_from_dict(f"train.vehicles[{i}]", v) for i, v in enumerate(t["vehicles"]))
    return _build(Train, "train", kw)


def _checked_table(path, t):
    if not isinstance(t, dict):
        raise CaseError(f"{path}: must be a table, got {type(t).__name__} {shown(t)}")
    return t


def irregularity_from_dict(t: Dict[str, Any]) -> Irregularity:
    _check_keys("irregularity", t, _init_names(Irregularity))
    shapes = t.get("shapes", ())
    if isinstance(shapes, (dict, str)) or not hasattr(shapes, "__iter__"):
        raise CaseError(f"irregularity.shapes = {shown(shapes)}: must be a list of tables, e.g. [{{ type = \"dip\", ... }}]")
    kw = dict(t)
    kw["shapes"] = tuple(shape_from_dict(f"irregularity.shapes[{i}]", s) for i, s in enumerate(shapes))
    return _build(Irregularity, "irregularity", {k: v for k, v in kw.items() if k != "shapes"}, shapes=kw["shapes"])


def case_from_dict(d: Dict[str, Any]) -> Case:
    """Build a Case from the content of a case file (a dict of tables)."""
    try:
        return _case_from_dict(d)
    except RecursionError:
        raise CaseError("case: arrays or tables nested too deep to be a case") from None


def _case_from_dict(d: Dict[str, Any]) -> Case:
    _check_keys("case", d, TABLES)
    return Case(
        train=train_from_dict(d.get("train", {})),
        track=_build(Track, "track", d.get("track", {})),
        bridge=_build(Bridge, "bridge", d.get("bridge", {})),
        irregularity=irregularity_from_dict(d.get("irregularity", {})),
        solver=_build(Solver, "solver", d.get("solver", {})),
        output=_build(Output, "output", d.get("output", {})),
        checks=_build(Checks, "checks", d.get("checks", {})),
        report=_build(Report, "report", d.get("report", {})),
    )


def _plain(v):
    """Plain data (dicts, lists, numbers, strings) of a schema value; None fields left out
    (they mean 'default'); tables with a ``type`` (vehicles, shapes) carry it first."""
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if dataclasses.is_dataclass(v):
        d = {n: _plain(getattr(v, n)) for n in _init_names(type(v)) if getattr(v, n) is not None}
        if hasattr(v, "type") and not isinstance(v, Irregularity):
            d = {"type": v.type, **d}
        return d
    return v


def case_to_dict(case: Case) -> Dict[str, Any]:
    """The fully resolved case as plain data; ``case_from_dict`` reads it back to an equal Case."""
    out = {name: _plain(getattr(case, name)) for name in TABLES if name != "report" or case.report != Report()}
    if "car" in out["train"]:
        out["train"]["car"].pop("type", None)
    return out
