"""Turn a ``Case`` into the core's model spec, run the Rust stepper, wrap the ``Result``.

The core owns every physical fact it computes (axle positions, static wheel loads, the Hertz
coefficient, support chains, deck frequencies, the wheels' travel, the run's size);
``resolve(case)`` reads them. This module only translates the schema and generates the
irregularity samples over the travel the core reports."""
from __future__ import annotations

import json
import time
import warnings
from typing import TYPE_CHECKING, Callable, Optional, Union

import numpy as np

from ttbi import _core
from ttbi.codes.en1990 import acceleration_cutoff_hz
from ttbi.errors import CaseError, path_text
from ttbi.excitation.irregularity import excitation_max_frequency_Hz, profile_for, slopes_for
from ttbi.fe.result import Result
from ttbi.schema.case import Case
from ttbi.schema.vehicles import spec_dict
from ttbi.schema.window import WindowMargins

if TYPE_CHECKING:
    import os


class ResolutionWarning(UserWarning):
    """The time step resolves a physical frequency of the model that the excitation reaches
    with few steps."""


def recorded_sections(case: Case):
    """Deck sections recorded: the user's, or every span's quarter points; midspans always."""
    b = case.bridge
    mids = [x0 + s / 2 for x0, s in zip(b.span_starts_m, b.spans_m)]
    if case.output.sections_m is None:
        xs = [x0 + s * q for x0, s in zip(b.span_starts_m, b.spans_m) for q in (0.25, 0.5, 0.75)]
    else:
        xs = list(case.output.sections_m) + mids
    return sorted(set(round(float(x), 9) for x in xs))


def _decks(case: Case):
    b = case.bridge
    sup = lambda x: dict(x_m=x, vertical_stiffness_N_per_m=b.support_vertical_stiffness_N_per_m,
                         rotational_stiffness_Nm_per_rad=b.support_rotational_stiffness_Nm_per_rad)
    common = dict(E_Pa=b.E_Pa, I_m4=b.I_m4, mass_per_length_kg_per_m=b.mass_per_length_kg_per_m,
                  damping_ratio=b.damping_ratio, damping_fit=b.damping_fit, elements_per_sleeper=b.elements_per_sleeper)
    if b.rayleigh_frequencies_hz is not None:
        common["rayleigh_frequencies_hz"] = [float(f) for f in b.rayleigh_frequencies_hz]
    if b.modal_damping_cutoff_hz is not None:
        common["modal_damping_cutoff_hz"] = float(b.modal_damping_cutoff_hz)
    if b.continuous:
        xs = [0.0] + list(np.cumsum(b.spans_m))
        return [dict(length_m=b.length_m, supports=[sup(float(x)) for x in xs], **common)]
    return [dict(length_m=s, supports=[sup(0.0), sup(s)], **common) for s in b.spans_m]


def _base_spec(case: Case) -> dict:
    """The spec without irregularity samples (those depend on the travel the core resolves)."""
    case.validate()
    t, s = case.track, case.solver
    track = {f: getattr(t, f) for f in t.__dataclass_fields__ if f != "ballast_from_geometry"}
    track["ballast_mass_kg"], track["ballast_stiffness_N_per_m"] = t.ballast_mass_and_stiffness
    for optional in ("sleeper_offset_m", "max_train_length_m", "laid_beyond_decks_m"):
        if track[optional] is None:
            track.pop(optional)
    solver = dict(dt_s=s.dt_s, newmark_beta=s.newmark_beta, newmark_gamma=s.newmark_gamma, contact=s.contact,
                  wheel_radius_m=s.wheel_radius_m, approach_m=s.approach_m, departure_m=s.departure_m,
                  free_vibration_s=s.free_vibration_s, record_every=s.record_every, initial_state=s.initial_state,
                  max_steps=s.max_steps, min_steps_per_deck_period=s.min_steps_per_deck_period)
    if s.contact_stiffness_N_per_m is not None:
        solver["contact_stiffness_N_per_m"] = s.contact_stiffness_N_per_m
    return dict(
        schema_version=_core.SPEC_SCHEMA_VERSION,
        vehicles=[spec_dict(v) for v in case.train.resolved_vehicles],
        speed_mps=case.train.speed_mps,
        track=track,
        decks=_decks(case),
        solver=solver,
        output=_output_spec(case),
    )


def probe_sections(case: Case):
    """The probe sections recorded besides ``recorded_sections`` (read through the shape
    functions, never added to the mesh), in the order the core records them, after those."""
    return sorted({round(float(x), 9) for x in case.output.probe_sections_m or ()} - set(recorded_sections(case)))


def _output_spec(case: Case) -> dict:
    """The core's output spec: the mesh's sections, and the probe sections not among them (the
    key only when there are some)."""
    out = dict(sections_m=recorded_sections(case), full_field=case.output.full_field)
    probes = probe_sections(case)
    if probes:
        out["probe_sections_m"] = probes
    return out


def case_path(case: Case, core_path) -> str:
    """The case's key path of a core spec path (``CaseError.core_path``): the spec's
    ``vehicles[i]`` is ``train.car`` (a convoy of the preset car) or ``train.vehicles[i]``; a
    deck's fields are the bridge's (its length ``bridge.spans_m[i]``, a support's stiffness the
    bridge's support stiffness); other spec paths are the case's own."""
    head: tuple
    rest: tuple
    head, rest = (tuple(core_path[:2]), tuple(core_path[2:])) if len(core_path) >= 2 and isinstance(core_path[1], int) \
        else (tuple(core_path), ())
    if head and head[0] == "vehicles" and len(head) == 2:
        base = "train.car" if case.train.vehicles is None else f"train.vehicles[{head[1]}]"
        return base + (("." if isinstance(rest[0], str) else "") + path_text(rest) if rest else "")
    if head and head[0] == "decks" and len(head) == 2:
        b, i = case.bridge, head[1]
        field = rest[0] if rest else None
        if field == "length_m":
            return "bridge.spans_m" if b.continuous else f"bridge.spans_m[{i}]"
        if field == "supports":
            sub = str(rest[2]) if len(rest) > 2 else ""
            return {"vertical_stiffness_N_per_m": "bridge.support_vertical_stiffness_N_per_m",
                    "rotational_stiffness_Nm_per_rad": "bridge.support_rotational_stiffness_Nm_per_rad"}.get(sub, "bridge.spans_m")
        return "bridge" + ("." + path_text(rest) if rest else "")
    return path_text(core_path)


def _core_call(case: Case, fn, *args):
    """``fn(*args)``; a core error about one spec field names the case's key instead."""
    try:
        return fn(*args)
    except CaseError as e:  # the core raises ttbi.errors types itself
        if e.core_path is None:
            raise
        err = CaseError(case_path(case, e.core_path) + (e.detail or ""))
        err.core_path, err.detail = e.core_path, e.detail
        raise err from None


def resolve(case: Optional[Case] = None) -> dict:
    """The model as the core resolves it, without running: a dict with the wheels
    (``wheel_offset_m`` behind the front axle, ``wheel_x0_m`` at t = 0, ``wheel_interacts``,
    ``wheel_vehicle``, ``wheel_static_load_N`` on a rigid rail), ``vehicles`` (front at t = 0,
    length), ``wheel_travel_m``, ``hertz_coefficient_N_per_m1_5``, ``contact_stiffness_N_per_m``,
    ``contact_frequency_Hz``, the support chains (``embankment_chain``, ``bridge_chain``),
    ``sleeper_x_m`` and ``sleeper_deck``, ``decks`` (supports, first two frequencies in Hz,
    Rayleigh coefficients), ``n_dof``, ``n_steps``, ``record_bytes`` and ``gravity_mps2``.
    Raises ``CaseError`` for inputs the core refuses (geometry, stability, size guards)."""
    case = Case() if case is None else case
    if not isinstance(case, Case):
        raise CaseError(f"expected a ttbi.Case, got {type(case).__name__}")
    return json.loads(model_of(case).facts())


def model_of(case: Case, spec: Optional[dict] = None):
    """The core's model of ``case`` (``_core.Model``, built once: its facts, matrices and deck
    frequencies), on a smooth track until ``set_profile`` gives it the irregularity samples."""
    spec = _base_spec(case) if spec is None else spec
    return _core_call(case, _core.Model, json.dumps(spec))


def irregularity_samples(case: Case, facts: dict):
    """(x_m, r_m, slope) arrays of the profile over the wheels' travel the core resolved (slope
    empty for linear interpolation); empty arrays for a smooth track."""
    x, r = profile_for(case.irregularity, tuple(facts["wheel_travel_m"]))
    f = lambda a: np.ascontiguousarray(a, dtype=np.float64)
    return f(x), f(r), f(slopes_for(case.irregularity, x, r))


def build_spec(case: Case, facts: Optional[dict] = None) -> dict:
    """The resolved model as the Rust core reads it (rust/spec/), irregularity samples included
    as JSON lists — for callers of the core without the Python layer (benches/make_fixtures.py);
    ``simulate`` passes the samples as arrays instead."""
    spec = _base_spec(case)
    facts = json.loads(model_of(case, spec).facts()) if facts is None else facts
    x, r, m = irregularity_samples(case, facts)
    spec["irregularity"] = dict(x_m=x.tolist(), r_m=r.tolist(), slope=m.tolist())
    return spec


def check_time_step(case: Case, facts: dict) -> None:
    """Warn where the excitation reaches the linearized wheel-on-rail contact frequency and dt
    resolves that frequency with fewer than 10 steps. On a smooth or random (FRA-type) track
    at these speeds the excitation stays far below it and no warning is given."""
    freqs = [f for f in facts["contact_frequency_Hz"] if f]
    if not freqs:
        return
    f_c = min(freqs)
    steps = 1.0 / (f_c * case.solver.dt_s)
    f_exc = excitation_max_frequency_Hz(case.irregularity, case.train.speed_mps)
    if steps < 10 and f_exc >= 0.5 * f_c:
        warnings.warn(
            f"solver.dt_s = {case.solver.dt_s} s resolves the contact frequency {f_c:.0f} Hz with {steps:.1f} steps "
            f"per period, and the irregularity excites up to {f_exc:.0f} Hz at this speed (short defects, joints or "
            f"short sample spacing): the contact force near that frequency is not resolved. "
            f"dt_s <= {1 / (10 * f_c):.1e} s resolves it.", ResolutionWarning, stacklevel=3)


# Recorded samples per period of the acceleration cut-off below which a warning is given: a
# sinusoid sampled N times per period reads its peak low by up to 1 - cos(pi / N) (4.9 % at 10).
MIN_RECORDED_SAMPLES_PER_CUTOFF_PERIOD = 10


def check_recording(case: Case, facts: dict) -> None:
    """``solver.record_every`` against what the summary and the checks read from the record.
    Refused (``CaseError``) when the record cannot show the passage at all: fewer than 3
    samples, or fewer than 2 per period of the first deck mode (its Nyquist limit). Warned
    (``sampling_warning``) when the recorded step resolves the acceleration cut-off
    f_c = ``ttbi.codes.en1990.acceleration_cutoff_hz`` of the decks' f1 and f3 (the core's) with
    fewer than ``MIN_RECORDED_SAMPLES_PER_CUTOFF_PERIOD`` samples."""
    k = case.solver.record_every
    n_rec = facts["n_steps"] // k + 1
    dt_rec = case.solver.dt_s * k
    f1 = min(d["frequencies_Hz"][0] for d in facts["decks"])
    if k > 1 and (n_rec < 3 or dt_rec * f1 > 0.5):  # (every step recorded: the core's own dt rules)
        raise CaseError(f"solver.record_every = {k}: records {n_rec} samples of the {facts['n_steps']} steps, one every "
                        f"{dt_rec:.3g} s, {1 / (dt_rec * f1):.2g} per period of the first deck mode ({f1:.3g} Hz): the "
                        f"record cannot show the response (peaks, checks). Use record_every <= {max(1, int(0.1 / (case.solver.dt_s * f1)))} "
                        "(10 samples per period of the first mode) or 1")
    fc = max(acceleration_cutoff_hz(d["frequencies_Hz"][0], d["f3_Hz"], float(case.checks.acceleration_cutoff_min_hz))
             for d in facts["decks"])
    sampling_warning(case, fc, stacklevel=4)


def sampling_warning(case: Case, cutoff_hz: float, where: str = "", stacklevel: int = 3) -> None:
    """The one warning of a record too coarse for the acceleration cut-off: ``ResolutionWarning``
    when one sample every dt_s × record_every gives fewer than
    ``MIN_RECORDED_SAMPLES_PER_CUTOFF_PERIOD`` per period of ``cutoff_hz`` (Hz), stating the
    bound 1 - cos(pi / N) on how low a peak at the cut-off can read in the filtered deck
    acceleration and what to change; ``where`` names the runs (e.g. " in the FE passages")."""
    k = case.solver.record_every
    dt_rec = case.solver.dt_s * k
    fc = float(cutoff_hz)
    n = 1.0 / (dt_rec * fc)
    if n < MIN_RECORDED_SAMPLES_PER_CUTOFF_PERIOD:
        import math
        low = 1.0 - math.cos(math.pi / n) if n > 1 else 1.0
        k_ok = max(1, int(1.0 / (MIN_RECORDED_SAMPLES_PER_CUTOFF_PERIOD * fc * case.solver.dt_s)))
        # The same sampling, whether record_every or a coarse time step makes it: the same warning,
        # naming what to change (record_every where the time step alone would resolve the cut-off).
        dt_ok = 1.0 / (MIN_RECORDED_SAMPLES_PER_CUTOFF_PERIOD * fc)
        if k > 1 and case.solver.dt_s <= dt_ok:
            what, fix = f"solver.record_every = {k}", f"record_every <= {k_ok}"
        else:
            what = f"solver.dt_s = {case.solver.dt_s:g} s" + (f" with solver.record_every = {k}" if k > 1 else "")
            fix = f"dt_s <= {dt_ok:.2e} s" + (" and record_every = 1" if k > 1 else "")
        warnings.warn(
            f"{what}: one sample every {dt_rec * 1e3:.3g} ms{where}, {n:.1f} per period of the {fc:.0f} Hz "
            f"acceleration cut-off: a peak at that frequency can read up to {100 * low:.0f} % low in the filtered deck "
            f"acceleration check, which reads the record (the summary's peaks are tracked on every step). {fix} keeps it "
            f"within {100 * (1 - math.cos(math.pi / MIN_RECORDED_SAMPLES_PER_CUTOFF_PERIOD)):.0f} %.",
            ResolutionWarning, stacklevel=stacklevel)


def prepare(case: Case, streamed: bool = False):
    """(model, profile, facts) of a case: validated, built once by the core (``model_of``), its
    irregularity generated over the wheels' travel the model reports and handed to it; nothing
    run. ``profile`` is the (x, r, slope) arrays, ``facts`` the resolved model (``resolve``).
    ``streamed``: a model for ``_core.run_streamed`` only (its records are not held, so the
    run-size guard does not count them against the memory; ``ttbi.fe.stream``)."""
    if not isinstance(case, Case):
        raise CaseError(f"expected a ttbi.Case, got {type(case).__name__}")
    spec = _base_spec(case)
    if streamed:
        spec["output"]["streamed"] = True
    model = model_of(case, spec)
    facts = json.loads(model.facts())
    profile = irregularity_samples(case, facts)
    _core_call(case, model.set_profile, *profile)
    check_time_step(case, facts)
    check_recording(case, facts)
    return model, profile, facts


# What the core's window report carries besides the public keys (counts of what the window did).
WINDOW_DETAILS = ("jumps", "factors_built", "factors_reused", "mode_sets_built", "mode_sets_reused",
                  "decks_continued", "decks_settled", "max_continued", "max_window_dofs", "max_modes_kept",
                  "max_tail_coords", "modes_pruned", "columns_kept_at_jumps", "ahead_static_ratio", "rear_cut_force_ratio",
                  "tail_projection_error")


def window_args(case: Case) -> tuple:
    """(window, window_margins) of the core's run for ``case.solver.window``: "auto" or "off" and
    None, or "auto" and the (ahead_m, behind_m) of its margins (``ttbi.schema.window``)."""
    w = case.solver.window
    return ("auto", w.core_margins()) if isinstance(w, WindowMargins) else (w, None)


def window_report(case: Case, core: Optional[dict] = None) -> dict:
    """``res.attrs["window"]`` of a run of ``case``: whether a moving window was used, its margins
    ahead of the front axle and behind the rear one (m), the estimated truncation error (relative
    to the peaks; 0 for the full model), the mode asked for and a note saying why. ``core``: the
    core's report of the run (rust/fe/stepper/window); None for a run the core stepped without
    a window mode (the full model: the note says so). ``mode``: "auto", "off" or the margins
    asked for, ``{"ahead_m", "behind_m"}``."""
    mode = case.solver.window
    if isinstance(mode, WindowMargins):
        mode = {"ahead_m": mode.ahead_m, "behind_m": mode.behind_m}
    if core is None:
        why = ("solver.window = 'off': the full model" if mode == "off" else
               "run without a window mode (several passages in lockstep): the full model")
        return {"used": False, "ahead_m": None, "behind_m": None, "estimated_error": 0.0, "mode": mode, "note": why}
    used = bool(core["used"])
    note = str(core["note"])
    if used and not core.get("decks_continued"):  # behind_m is then the rule's margin, not a cut made behind a deck
        note += "; no deck left it in this run (every deck the train reached stayed in the window to the end)"
    out: dict = {"used": used, "ahead_m": float(core["ahead_m"]) if used else None,
           "behind_m": float(core["behind_m"]) if used else None,
           "estimated_error": float(core["estimated_error"]) if used else 0.0, "mode": mode, "note": note}
    if used:
        out.update({k: core[k] for k in WINDOW_DETAILS if k in core})
    return out


def wrap_result(case: Case, profile, facts: dict, raw: dict, wall_time_s: float) -> Result:
    """The Result of one run from the core's raw output."""
    raw["window"] = window_report(case, raw.get("window"))
    raw["profile_x"], raw["profile_r"] = profile[0], profile[1]
    raw["wheel_interacts"] = np.asarray(facts["wheel_interacts"], dtype=bool)
    return Result(case=case, raw=raw, wall_time_s=wall_time_s, facts=facts)


def simulate(case: Optional[Case] = None, *, progress: Optional[Callable[[int, int], None]] = None,
             on_prepared: Optional[Callable[[dict, tuple], None]] = None,
             stream_to: Optional[Union[str, "os.PathLike[str]"]] = None) -> Result:
    """Run one passage. ``case`` defaults to the seed case (``Case()``). ``progress(step, total)``
    is called about every 256 steps. ``on_prepared(facts, profile)`` is called once the model is
    built and its irregularity generated, before the run (``ttbi run`` hands them to its figure
    process, which draws the model sketch while this one runs). Raises ``CaseError`` for bad
    input (before any computation), ``DivergenceError`` (a ``RuntimeError``) when the run
    diverges, naming the time, step and wheelset, ``KeyboardInterrupt`` on Ctrl-C.
    ``stream_to``: a ``.nc`` path; the records are then written to that netCDF file as the run
    makes them instead of being held (``ttbi.fe.stream``: peak memory a constant whatever the
    run's length), and the Result reads its histories from the file. A streamed run steps what
    the held run steps (the moving window where ``solver.window`` runs it: the same rule, the same
    histories); ``attrs["window"]`` says what ran, ``attrs["stream"]`` that it streamed."""
    case = Case() if case is None else case
    if stream_to is not None:  # (checked before any computation)
        from ttbi.fe.stream import check_stream_to, stream_run
        if not isinstance(case, Case):
            raise CaseError(f"expected a ttbi.Case, got {type(case).__name__}")
        path = check_stream_to(stream_to, case.output.full_field)
    model, profile, facts = prepare(case, streamed=stream_to is not None)
    if on_prepared is not None:
        on_prepared(facts, profile)
    t0 = time.perf_counter()
    if stream_to is not None:
        def wrap_streamed(raw: dict) -> Result:
            return wrap_result(case, profile, facts, raw, time.perf_counter() - t0)
        return stream_run(path, lambda sink: _core_call(case, _core.run_streamed, model, sink, False, progress,
                                                        *window_args(case)), wrap_streamed)
    raw = _core_call(case, _core.run, [model], case.output.full_field, progress, *window_args(case))[0]
    return wrap_result(case, profile, facts, raw, time.perf_counter() - t0)
