"""Typed stub of the compiled core ``ttbi._core`` (rust/python/). Specs are the resolved model as
JSON text (rust/spec/, schema ``SPEC_SCHEMA_VERSION``); all quantities in SI units; every call
releases the GIL, and a Rust panic is raised as RuntimeError."""
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
# (x_m, r_m, slope): irregularity samples; slope empty for linear interpolation.
Profile = Tuple[F64, F64, F64]
Progress = Optional[Callable[[int, int], object]]
# A spec path: field names and list indices, e.g. ("vehicles", 2, "wheelbase_m").
CorePath = Tuple[Union[str, int], ...]
# (data, indices, indptr) of a CSC matrix.
CscParts = Tuple[F64, I64, I64]

__version__: str
SPEC_SCHEMA_VERSION: int
GRAVITY_MPS2: float
DEFAULT_MIN_STEPS_PER_DECK_PERIOD: float
DEFAULT_MAX_STEPS: int
DEFAULT_NEWMARK_BETA: float
DEFAULT_NEWMARK_GAMMA: float
DEFAULT_RECORD_EVERY: int
EN_ACCELERATION_CUTOFF_FLOOR_HZ: float
MAX_ENSEMBLE: int
WINDOW_MIN_MARGIN_M: float
SIMD: str


class CaseError(ValueError):
    """A case field has a value outside what is allowed (named ``ttbi.errors.CaseError``)."""
    core_path: Optional[CorePath]
    detail: Optional[str]


class DivergenceError(RuntimeError):
    """A run diverged (named ``ttbi.errors.DivergenceError``)."""


class FactorizationError(RuntimeError):
    """A matrix that must be positive definite is not (named ``ttbi.errors.FactorizationError``)."""


class RunInfo(TypedDict):
    n_dof: int
    n_steps: int
    factor_nnz: int
    columns_computed: int
    columns_max_live: int
    newton_iterations_total: int
    newton_iterations_max: int
    setup_s: float
    stepping_s: float
    ensemble_size: int


class _RunRecordsBase(TypedDict):
    """One run's records (rust/python/run.rs ``output_dict``): arrays of (recorded steps, ...)
    unless noted; positions in m, time in s, SI units."""
    t: F64
    contact_force: F64
    rail_displacement: F64
    irregularity: F64
    wheel_x: F64
    section_x: F64
    section_displacement: F64
    section_velocity: F64
    section_acceleration: F64
    section_moment: F64
    section_shear: F64
    section_rotation: F64
    deck_end_x: F64
    deck_end_displacement: F64
    deck_end_rotation: F64
    vehicle_displacement: F64
    vehicle_velocity: F64
    vehicle_acceleration: F64
    vehicle_dof_names: List[str]
    body_dofs: List[int]
    wheel_offsets: F64
    static_contact_force: F64
    loss_of_contact_steps: I64
    loss_of_contact_time_s: float
    # Every step's extremes (not only the recorded ones), (n, 2) = (min, max) per section, deck
    # end, wheelset or vehicle DOF; the on-deck contact force also with its time (s) and x (m).
    peak_section_displacement: F64
    peak_section_rotation: F64
    peak_section_moment: F64
    peak_section_acceleration: F64
    peak_deck_end_displacement: F64
    peak_deck_end_rotation: F64
    peak_contact_force: F64
    peak_contact_force_on_deck: F64
    peak_contact_force_on_deck_t: F64
    peak_contact_force_on_deck_x: F64
    peak_vehicle_acceleration: F64
    info: RunInfo


class WindowReport(TypedDict):
    """What the moving window did in one passage (rust/fe/stepper/window): margins (m), counts,
    the three measured truncation ratios and their maximum, the estimate."""
    used: bool
    ahead_m: float
    behind_m: float
    note: str
    estimated_error: float
    ahead_static_ratio: float
    rear_cut_force_ratio: float
    tail_projection_error: float
    jumps: int
    factors_built: int
    factors_reused: int
    mode_sets_built: int
    mode_sets_reused: int
    decks_continued: int
    decks_settled: int
    max_continued: int
    max_window_dofs: int
    max_modes_kept: int
    max_tail_coords: int
    modes_pruned: int
    columns_kept_at_jumps: int


class RunRecords(_RunRecordsBase, total=False):
    """One run's records; the full-field arrays (recorded steps, DOFs) only with ``full_field``;
    ``window`` for every model run with ``window`` or ``window_margins``."""
    full_displacement: F64
    full_velocity: F64
    window: WindowReport


class Matrices(TypedDict):
    M: CscParts
    K: CscParts
    C: CscParts
    dof_x: F64
    dof_kind: List[str]


class ScreenDeck(TypedDict):
    freqs_Hz: List[float]
    cutoff_Hz: float
    n_acceleration_modes: int
    n_modes: int
    mass_per_length_kg_per_m: float
    first_span: int
    n_spans: int


class ScreenRows(TypedDict):
    """One entry per (train, damping, speed, span) row; peaks in m, m/s², N m, rad, positions in m."""
    train: I64
    damping: I64
    speed: I64
    span: I64
    n_steps: I64
    step_s: F64
    free_vibration_s: F64
    midspan_max_deflection_m: F64
    max_deflection_m: F64
    max_deflection_x_m: F64
    max_acceleration_mps2: F64
    max_acceleration_x_m: F64
    max_moment_Nm: F64
    max_moment_x_m: F64
    end_rotation_rad: F64
    end_rotation_x_m: F64
    static_max_deflection_m: F64
    static_midspan_max_deflection_m: F64
    static_max_moment_Nm: F64
    decks: List[ScreenDeck]


class Model:
    """A model built once from its spec (validated, size-guarded)."""

    def __init__(self, spec_json: str) -> None: ...
    def facts(self) -> str:
        """The resolved model's facts as JSON text (as ``resolve``)."""
    def set_profile(self, x: F64, r: F64, slope: F64) -> None: ...
    def matrices(self, system: str = "coupled") -> Matrices: ...
    def frequencies(self, n: int) -> List[List[float]]:
        """The ``n`` lowest natural frequencies (Hz) of every bare deck, one list per deck."""
    @property
    def n_steps(self) -> int: ...


class InfluenceLine(TypedDict):
    """A piecewise cubic over every deck element: η = Σ coef[k] t^k on [x0, x0 + h]."""
    section_m: float
    x0_m: F64
    h_m: F64
    coef: F64


class Deck:
    """The deck of a spec, built once (rust/fe/deck): masses by component, modes (cached),
    cut-off, pass band, static influence lines; nothing depends on the train or solver.dt_s."""

    def __init__(self, spec_json: str) -> None: ...
    @property
    def n_decks(self) -> int: ...
    def spans(self) -> List[Tuple[int, float, float]]:
        """Every span: (deck, start x, end x), m from the first deck's start."""
    def nodes_x(self, deck: int) -> F64: ...
    def free_dofs(self, deck: int) -> List[int]:
        """The free DOFs in the deck's local numbering (node k: w = 2k, rotation = 2k + 1)."""
    def ei_Nm2(self, deck: int) -> float: ...
    def mass_parts(self, deck: int = 0, ballast_factor: float = 1.0) -> List[Tuple[str, float]]:
        """(component, kg/m): girder, rail, sleeper, ballast (× ballast_factor)."""
    def mass_per_length(self, deck: int = 0, mass: str = "loaded", ballast_factor: float = 1.0) -> float: ...
    def frequencies_hz(self, deck: int, n: int, mass: str = "loaded", ballast_factor: float = 1.0) -> List[float]: ...
    def modes(self, deck: int, n: int, mass: str = "loaded",
              ballast_factor: float = 1.0) -> Tuple[List[float], F64, F64]:
        """(frequencies Hz, w at every node (n_nodes, n), rotation at every node), φᵀMφ = 1."""
    def cutoff_hz(self, span: int, mass: str = "loaded", ballast_factor: float = 1.0,
                  minimum_hz: Optional[float] = None) -> float: ...
    def pass_band_hz(self, span: int, mass: str = "loaded", ballast_factor: float = 1.0,
                     minimum_hz: Optional[float] = None) -> float: ...
    def influence_line(self, quantity: str, section_m: float) -> InfluenceLine: ...
    def influence_line_of(self, terms: Sequence[Tuple[int, int, str, float]]) -> InfluenceLine: ...


def build_counts() -> dict:
    """{"model": models built in this process, "deck": decks built (a model builds its own)}."""
def train_facts(spec_json: str) -> dict:
    """The train alone, no model built: {"wheel_offset_m", "wheel_static_load_N", "vehicle_length_m"}."""
def run(models: Sequence[Model], full_field: bool = False, progress: Progress = None, window: Optional[str] = None,
        window_margins: Optional[Tuple[float, float]] = None) -> List[RunRecords]: ...
def run_streamed(model: Model, sink: Callable[[Dict[str, Any]], Any], full_field: bool = False,
                 progress: Progress = None, window: Optional[str] = None,
                 window_margins: Optional[Tuple[float, float]] = None) -> RunRecords:
    """``run`` of one model, every chunk of records (a few MB) handed to ``sink(histories)`` during the run;
    the records returned are those after the last chunk. An exception of ``sink`` stops the run and is raised.
    ``window``/``window_margins`` as ``run``'s: the same plan (the moving window where the held run steps it)."""
def simulate(spec_json: str, full_field: bool = False, progress: Progress = None,
             profile: Optional[Profile] = None) -> RunRecords: ...
def simulate_many(spec_jsons: Sequence[str], full_field: bool = False, progress: Progress = None,
                  profiles: Optional[Sequence[Profile]] = None) -> List[RunRecords]: ...
def resolve(spec_json: str) -> str:
    """The resolved model's facts as JSON text: wheels, vehicles, contact, support chains,
    sleepers, ``deck_added_mass_kg_per_m``, ``track_mass_per_length_kg_per_m`` (a list of
    [component, kg/m] pairs: rail, sleeper, ballast), decks and their frequencies, run size,
    ``load_zone_m`` (on a track laid beyond the decks: its running surface's ends, m; else None)
    and ``load_ramp_m`` (over which an axle takes up and gives back its load there)."""
def matrices(spec_json: str, system: str = "coupled") -> Matrices: ...
def timing_references(spec_json: str, solve_reps: int = 2000, rebuild_steps: int = 60) -> Tuple[float, float]: ...
def screen(spec_json: str, trains: Sequence[str], speeds_mps: Sequence[float], dampings: Sequence[Optional[float]],
           section_spacing_m: float = 0.5, steps_per_period: float = 20.0, extra_modes: int = 2,
           cutoff_hz: Optional[float] = None, threads: Optional[int] = None) -> ScreenRows: ...
def newmark_stability_error(beta: float, gamma: float) -> Optional[str]: ...
def sleeper_offset_error(offset_m: float, spacing_m: float) -> Optional[str]: ...
def approach_error(approach_m: float, total_deck_length_m: float) -> Optional[str]: ...
def laid_beyond_decks_error(laid_m: float, track_preset: str, max_train_length_set: bool, not_moving: Optional[int]) -> Optional[str]: ...
def vehicle_error(vehicle_json: str) -> Optional[Tuple[CorePath, str]]: ...
def hertz_coefficient(wheel_radius_m: float) -> float:
    """Hertz coefficient C_H (N/m^1.5) of a wheel of radius R (m)."""
def acceleration_cutoff_hz(f1_hz: float, f3_hz: float, minimum_hz: Optional[float] = None) -> float:
    """EN 1990 A2.4.4.2.1(4)P: max(minimum_hz, 1.5 f1, f3) (Hz); minimum_hz None is 30 Hz
    (``EN_ACCELERATION_CUTOFF_FLOOR_HZ``)."""
def acceleration_pass_band_hz(cutoff_hz: float, mode_frequencies_hz: Sequence[float]) -> float:
    """The deck-acceleration filter's band (Hz): halfway between the highest mode at or below the
    cut-off and the next, never below the cut-off."""

