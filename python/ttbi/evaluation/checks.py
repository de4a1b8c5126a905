"""Design checks of one passage against the limits of the codes, each with its clause.

``evaluate(result, references=references(case))`` returns ``{name: {"value", "limit", "passed",
"source", ...}}`` (SI units, named in ``"unit"``); ``passed`` is None where no limit is set or the
value cannot be computed from what was recorded or referenced (``"note"`` says why). The limits
are the fields of ``Checks`` (the ``[checks]`` table of a case file). ``evaluate`` computes from
what it is given only: the references two checks need (the deck frequencies, the quasi-static
passage of the train) are computed by the caller with ``references(case)``, once per model and
train (they do not depend on the speed), and passed in; without them those checks are "not
evaluated". ``ttbi.design.design_sweep`` runs the checks over speeds and trains.

What each check computes (docs/checks.md has the clauses and the derivations):

* ``deck_acceleration``: the peak |vertical deck acceleration| over the recorded sections after a
  zero-phase low-pass flat up to max(30 Hz, 1.5 f1, f3) of the deck and zero above
  (``flat_low_pass``, by FFT), EN 1990 A2.4.4.2.1(4)P; the unfiltered peak stays beside it.
* ``deflection_dynamic_amplification`` / ``moment_dynamic_amplification``: max midspan deflection
  and sagging moment over the same quantities of the quasi-static passage of the same train on
  the same model (``quasi_static_result``: the case at 1 km/h, smooth track), EN 1991-2
  6.4.6.5(3) (1 + φ'_dyn), beside 1 + φ' of EN 1991-2 Annex C for comparison.
* ``deck_end_rotation``, ``deck_end_vertical_step``: from the slope and displacement the core
  records at both ends of every deck; the step adds ``deck_end_overhang_m`` × slope.
* ``deflection_span_ratio``: L / δ_max per span against ``deflection_span_ratio_limit``.
* ``wheel_unloading``, ``contact_loss_on_bridge``: ΔQ/Q = (Q_static − Q(t)) / Q_static of the
  interacting wheelsets while on the bridge, and any zero contact force there.
* ``body_acceleration``: peak |car-body bounce acceleration| against EN 1990 A2 Table A2.9.
* ``sperling_ride_index``: W_z of the car-body bounce acceleration (Sperling's formula).
"""
from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from ttbi.codes.en1990 import (
    COMFORT_LEVELS_MPS2,
    acceleration_cutoff_hz,
    acceleration_pass_band_hz,
    deck_acceleration_limit_mps2,
)
from ttbi.codes.en1991 import deck_end_step_limit_m, deck_end_step_limits_text, phi_prime_annex_c
from ttbi.codes.en1991 import determinant_lengths_m as determinant_lengths
from ttbi.evaluation.catalogue import catalogue, catalogue_entry, stamp, verdict_word  # noqa: F401  (ttbi.checks.catalogue)
from ttbi.fe.deck import deck
from ttbi.fe.peaks import max_abs, refined_abs_peak
from ttbi.fe.result import note_evaluated_checks
from ttbi.fe.simulate import simulate
from ttbi.schema.case import Irregularity
from ttbi.schema.limits import Checks

if TYPE_CHECKING:
    import numpy.typing as npt

    from ttbi.fe.result import Result
    from ttbi.schema.case import Bridge, Case

# The quasi-static reference passage: crawl speed and distance travelled per time step.
QUASI_STATIC_SPEED_KMH = 1.0
# 0.05 m: the seed's quasi-static deck deflections differ from those at 0.025 m by 4.4e-6
# (1.7e-5 at 0.1 m), far below the 0.1 % the reference is tested to; half the steps of 0.025 m.
QUASI_STATIC_STEP_M = 0.05
# Sections the design sweep also records this far inside every support (with_check_sections).
END_SECTION_OFFSET_M = 0.05

def _check(value, limit, passed, source, **extra) -> dict:
    f = lambda v: None if v is None else float(v)
    # (unit, worse and clause: stamped from the check catalogue by ``evaluate``)
    d = {"value": f(value), "limit": f(limit), "passed": None if passed is None else bool(passed), "source": source}
    d.update(extra)
    return d


# ----------------------------------------------------------------------------- building blocks
def flat_low_pass(a: np.ndarray, dt_s: float, cutoff_hz: float) -> np.ndarray:
    """Keep every frequency up to ``cutoff_hz`` unchanged and remove those above, along axis 0:
    an ideal, zero-phase filter by FFT over the record extended by its mirror image (length 2n:
    the periodic signal the FFT sees is continuous where it wraps, so a record that ends while
    the deck still vibrates is not given a jump to zero, whose Gibbs ringing would add up to ~9 %
    of the last amplitude near the end; measured: +4.8 % on a 3 Hz record ending at a crest with
    zero padding, +0.05 % mirrored). This is the frequency content of EN 1990 A2.4.4.2.1(4)P, flat
    up to the cut-off (a Butterworth at the cut-off is not: −6 dB there). Returned unchanged when
    the cut-off is at or above Nyquist."""
    a = np.asarray(a, float)
    n = a.shape[0]
    if n < 4 or cutoff_hz >= 0.5 / dt_s:
        return a
    A = np.fft.rfft(np.concatenate([a, a[::-1]], axis=0), axis=0)
    A[np.fft.rfftfreq(2 * n, dt_s) > cutoff_hz] = 0.0
    return np.fft.irfft(A, 2 * n, axis=0)[:n]


def determinant_lengths_m(bridge: Bridge) -> List[float]:
    """L_φ per span of ``bridge`` (EN 1991-2 Table 6.2, ``ttbi.en1991.determinant_lengths_m``)."""
    return determinant_lengths(bridge.spans_m, bridge.continuous)


def deck_track_type(case: Case) -> str:
    """The track type of the deck-acceleration limit: ``checks.deck_track_type``, or for "auto"
    direct fastening on the ballastless preset and ballasted otherwise."""
    kind = case.checks.deck_track_type
    if kind == "auto":
        kind = "direct_fastening" if case.track.preset == "ballastless" else "ballasted"
    return kind


def deck_acceleration_limit(case: Case) -> Tuple[float, str]:
    """(limit m/s², track type) of the deck-acceleration check (EN 1990 A2.4.4.2.1(4)P) for
    ``case``, the project's values of ``checks.deck_acceleration_*``."""
    kind = deck_track_type(case)
    chk = case.checks
    return deck_acceleration_limit_mps2(kind, chk.deck_acceleration_ballasted_mps2,
                                        chk.deck_acceleration_direct_fastening_mps2), kind


def deck_end_step_limit(case: Case, speed_kmh: float) -> float:
    """The deck-end step limit (m): ``checks.deck_end_step_limit_m`` where given, else EN 1991-2
    §6.5.4.5.2(3) at ``speed_kmh``."""
    lim = case.checks.deck_end_step_limit_m
    return deck_end_step_limit_m(speed_kmh) if lim is None else lim


def sperling_weighting(f_hz: npt.ArrayLike) -> np.ndarray:
    """Sperling's vertical frequency weighting F(f): 0.325 f² (0.5-5.9 Hz), 400 / f² (5.9-20 Hz),
    1 (above 20 Hz); 0 below 0.5 Hz (Sperling & Betzhold 1956, as tabulated in Garg & Dukkipati,
    Dynamics of Railway Vehicle Systems, 1984)."""
    f = np.asarray(f_hz, float)
    return np.where(f < 0.5, 0.0, np.where(f <= 5.9, 0.325 * f**2, np.where(f <= 20.0, 400.0 / np.maximum(f, 1e-300)**2, 1.0)))


def sperling_index(a_mps2: npt.ArrayLike, dt_s: float) -> float:
    """Sperling ride index W_z = 0.896 (Σ A_i³ F(f_i) / f_i)^(1/10), A_i (cm/s²) the amplitude of
    the i-th harmonic of the acceleration (one-sided FFT of the whole record), i.e. the per-harmonic
    W_zi = 0.896 (A_i³ F(f_i) / f_i)^(1/10) combined as (Σ W_zi¹⁰)^(1/10). Depends on the record
    length for broadband signals, as the discrete formula does."""
    a = np.asarray(a_mps2, float) * 100.0  # cm/s²
    n = a.size
    if n < 4:
        return 0.0
    A = 2.0 * np.abs(np.fft.rfft(a - a.mean())) / n
    f = np.fft.rfftfreq(n, dt_s)
    keep = f >= 0.5
    s = float(np.sum(A[keep]**3 * sperling_weighting(f[keep]) / f[keep]))
    return 0.896 * s**0.1 if s > 0 else 0.0


def comfort_level(b_v_mps2: float) -> str:
    """EN 1990 A2 Table A2.9 level reached by a peak car-body acceleration (m/s²)."""
    for name, lim in COMFORT_LEVELS_MPS2.items():
        if b_v_mps2 <= lim:
            return name
    return "beyond acceptable"


def wheel_unloading(contact_force: np.ndarray, static_force: np.ndarray, mask: np.ndarray) -> Optional[float]:
    """max (Q_static − Q(t)) / Q_static over the (time, wheelset) entries where ``mask`` holds."""
    if not mask.any():
        return None
    q = np.broadcast_to(np.asarray(static_force, float)[None, :], contact_force.shape)
    r = (q - contact_force) / q
    return float(r[mask].max())


# ----------------------------------------------------------------------------- references
# Deck modes per span the references carry: f1, f3 for the cut-off, the rest for the filter's
# pass band (``acceleration_pass_band_hz``: the first mode above the cut-off).
N_DECK_MODES = 8


def deck_frequencies_hz(case: Case) -> List[tuple]:
    """(f1, f2, f3, …) of each span's deck on its supports (Hz), its first ``N_DECK_MODES``
    modes: one deck per span for decks in series, the whole beam for a continuous bridge. The
    deck beam as the FE model carries it (``ttbi.deck(case)``, mass "beam": the girder and any
    ballast smeared on it), the modes the Rayleigh fit reads."""
    return deck(case).span_frequencies_hz(N_DECK_MODES, mass="beam")


def span_cutoff_hz(span_freqs: Sequence[float], cutoff_min_hz: float) -> float:
    """A span's acceleration cut-off max(cutoff_min_hz, 1.5 f1, f3) (Hz) from its deck modes
    (f1, f2, f3, …), as ``deck_frequencies_hz`` and ``loaded_frequencies_hz`` give them."""
    return acceleration_cutoff_hz(span_freqs[0], span_freqs[2], cutoff_min_hz)


def track_mass_per_length_kg_per_m(case: Case, ballast_factor: float = 1.0) -> Dict[str, float]:
    """The permanent track mass riding on the deck per metre (kg/m), by component (rail,
    sleeper, ballast: what the track preset puts on the deck, the components it has), the
    ballast × ``ballast_factor`` (a mass bound). The deck's one formula
    (``ttbi.deck(case).mass_per_length_kg_per_m``), never re-typed."""
    parts = deck(case).mass_per_length_kg_per_m(bound=ballast_factor)
    return {k: v for k, v in parts.items() if k != "girder" and v > 0.0}


def loaded_frequencies_hz(case: Case, ballast_factor: float = 1.0) -> List[tuple]:
    """(f1, f2, f3, …) per span of the deck carrying its permanent track mass per length (Hz): the
    frequencies of §6.4.4 ('n0 … with permanent actions'), girder, rail, sleepers and ballast
    each counted once (``ttbi.deck(case)``, mass "loaded")."""
    return deck(case).span_frequencies_hz(N_DECK_MODES, mass="loaded", bound=ballast_factor)


def quasi_static_case(case: Case) -> Case:
    """The same train on the same model at 1 km/h on a smooth track, advancing 0.05 m per step,
    from the first deck's start to the last axle leaving the last deck, starting in static
    equilibrium: its response is the static influence-line response of the train (the dynamic
    part scales with the speed parameter v / (2 f1 L), 0.0014 for the seed deck; checked against
    P L³ / (48 EI) to 0.1 % in tests/test_checks.py)."""
    v = QUASI_STATIC_SPEED_KMH
    # The crawl's dt (0.09 s) does not resolve the deck's modes, on purpose: the dynamic part is
    # what the reference must leave out, so the core's resolution guard is off for it.
    solver = dataclasses.replace(case.solver, dt_s=QUASI_STATIC_STEP_M / (v / 3.6), approach_m=0.0, departure_m=0.0,
                                 free_vibration_s=0.0, record_every=1, initial_state="quasi_static",
                                 min_steps_per_deck_period=0.0)
    return case.replace(train=dataclasses.replace(case.train, speed_kmh=v), solver=solver, irregularity=Irregularity())


def quasi_static_result(case: Case) -> Result:
    """The quasi-static passage of ``case``'s train (the same for every speed: compute it once)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the crawl's coarse dt under-resolves contact on purpose
        return simulate(quasi_static_case(case))


@dataclass(frozen=True)
class References:
    """What two checks compare a passage with: the bare deck frequencies (f1, f2, f3) per span
    (the acceleration cut-off), n0 per span with the permanent load (Annex C's φ': the first
    natural frequency of the loaded bridge, ``loaded_frequencies_hz``, nominal ballast; the same
    n0 as ``ttbi.assess``'s flowchart) and the quasi-static passage of the same train on the same
    model (the dynamic amplification). None depends on the speed. A reference that is None is
    not available; ``notes`` says why (a failed computation)."""
    deck_frequencies_hz: Optional[List[tuple]] = None
    quasi_static: Optional[Any] = None  # a ttbi.Result
    notes: Dict[str, str] = field(default_factory=dict)
    n0_hz: Optional[List[float]] = None


def references(case: Case, frequencies_hz: Optional[List[tuple]] = None) -> References:
    """The references of ``case`` (any speed of its train): the deck frequencies (or the ones
    given, e.g. computed once for several trains on one bridge) and the quasi-static passage.
    A reference that fails to compute is left out with a note, so the other checks still run."""
    notes = {}
    freqs = frequencies_hz
    if freqs is None:
        try:
            freqs = deck_frequencies_hz(case)
        except Exception as e:  # a failed reference must not hide the other checks
            notes["deck_frequencies_hz"] = f"deck frequencies failed: {e}"
    n0 = None
    try:
        n0 = [float(f[0]) for f in loaded_frequencies_hz(case)]
    except Exception as e:
        notes["n0_hz"] = f"n0 with the permanent load failed: {e}"
    try:
        st = quasi_static_result(case)
    except Exception as e:
        st = None
        notes["quasi_static"] = f"quasi-static reference run failed: {e}"
    return References(deck_frequencies_hz=freqs, quasi_static=st, notes=notes, n0_hz=n0)


_STUDY_REFERENCES: Dict[Any, References] = {}  # per process: references by model and train


def evaluate_with_references(result: Result, frequencies_hz: Optional[List[tuple]] = None) -> Dict[str, dict]:
    """``evaluate`` with ``references(result.case, frequencies_hz)``, computed once per model and
    train in this process and reused for every speed (``ttbi.sweep(...,
    assess=evaluate_with_references)``: each worker computes the references of the trains and
    models it meets, once each). ``frequencies_hz``: the deck frequencies of the acceleration
    cut-off when the caller analyses the deck with other frequencies than the bare deck's (the
    assessment: the deck with its permanent track mass at the run's mass bound);
    ``functools.partial`` it."""
    fkey = None if frequencies_hz is None else tuple(tuple(float(x) for x in f) for f in frequencies_hz)
    key = (quasi_static_case(result.case), fkey)
    refs = _STUDY_REFERENCES.get(key)
    if refs is None:
        if len(_STUDY_REFERENCES) >= 32:
            _STUDY_REFERENCES.clear()
        refs = _STUDY_REFERENCES[key] = references(result.case, frequencies_hz=frequencies_hz)
    return evaluate(result, references=refs)


def with_check_sections(case: Case) -> Case:
    """``case`` also recording the sections 0.05 m inside every support, as probe sections
    (``output.probe_sections_m``): read through the deck elements' shape functions of the mesh as
    built, never added to it, so the analysed model is the case's own (the same DOFs as
    ``ttbi run``). The deck acceleration is checked over the recorded sections (the case's, by
    default quarter points and midspans, and these), and these see the near-support response
    (the design sweep and ``ttbi check`` run with them; the end rotations come from the core's
    deck-end records)."""
    b = case.bridge
    xs = set(case.output.probe_sections_m or ())
    for x0, L in zip(b.span_starts_m, b.spans_m):
        xs.update((round(x0 + END_SECTION_OFFSET_M, 9), round(x0 + L - END_SECTION_OFFSET_M, 9)))
    return case.replace(output=dataclasses.replace(case.output, probe_sections_m=tuple(sorted(xs))))


def nyquist_note(dt_s: float, cutoff_hz: float) -> Optional[str]:
    """The one Nyquist guard of the recorded deck acceleration: why a record sampled every
    ``dt_s`` cannot hold the content up to ``cutoff_hz`` (the cut-off at or above its Nyquist
    frequency 1 / (2 dt)), else None. A check it stops is "not evaluated", never a pass."""
    nyq = 0.5 / dt_s
    if cutoff_hz >= nyq:
        return (f"the recorded step {dt_s:g} s cannot hold the cut-off {cutoff_hz:.4g} Hz (Nyquist {nyq:.4g} Hz; "
                "lower solver.record_every or solver.dt_s)")
    return None


def filtered_deck_acceleration(case: "Case", histories: Sequence[Tuple[float, Any]], freqs: Sequence[Sequence[float]],
                               cutoff_min_hz: float) -> dict:
    """The deck acceleration of EN 1990 A2.4.4.2.1(4)P from recorded histories: each section's
    record ``histories`` = [(x, a or None)] low-passed at its span's pass band (the modes up to
    the cut-off max(cutoff_min_hz, 1.5 f1, f3) of ``freqs[span]`` whole,
    ``en1990.acceleration_pass_band_hz``), its peak refined by the parabola through the extreme
    sample and its neighbours (``ttbi.fe.peaks``). The one filter of the checks and the
    assessment's tiers: {"value", "cutoff_hz", "pass_band_hz", "section_m", "note"}; "value" None
    with a "note" when a section has no history or a record cannot hold its cut-off
    (``nyquist_note``)."""
    dt = case.solver.dt_s * case.solver.record_every
    out: Dict[str, Any] = dict(value=None, cutoff_hz=None, pass_band_hz=None, section_m=None, note=None)
    best = None
    d = deck(case)  # (asked once: the spans of every section)
    for x, a in histories:
        if a is None or not hasattr(a, "__len__"):
            out["note"] = f"no acceleration history at x = {x:g} m"
            continue
        fr = freqs[d.span_at(x)]
        fc = span_cutoff_hz(fr, cutoff_min_hz)
        why = nyquist_note(dt, fc)
        if why is not None:
            out.update(note=why, cutoff_hz=fc)
            continue
        band = acceleration_pass_band_hz(fc, fr)
        p = refined_abs_peak(flat_low_pass(np.asarray(a, float), dt, band))
        if best is None or p > best[0]:
            best = (p, fc, band, float(x))
    if out["note"] is None and best is not None:
        out.update(value=best[0], cutoff_hz=best[1], pass_band_hz=best[2], section_m=best[3])
    return out


# ----------------------------------------------------------------------------- the checks
def _deck_acceleration(res, chk, freqs, freq_note: str = "") -> dict:
    c = res.case
    limit, kind = deck_acceleration_limit(c)
    src = f"EN 1990 A2.4.4.2.1(4): {'direct fastening' if kind == 'direct_fastening' else 'ballasted track'}, " \
          f"low-pass at max(30 Hz, 1.5 f1, f3), the modes up to it whole"
    a = res.bridge._a
    unfiltered = max_abs(res.peaks.section_acceleration)  # every step's, refined (ttbi.fe.peaks)
    if freqs is None:
        return _check(None, limit, None, src, unfiltered_mps2=unfiltered, track_type=kind,
                      note=f"not evaluated: {freq_note}; the filtered peak needs the deck frequencies")
    f = filtered_deck_acceleration(c, [(x, a[:, k]) for k, x in enumerate(res.bridge.sections_m)], freqs,
                                   chk.acceleration_cutoff_min_hz)
    v = f["value"]
    if v is None:  # the record cannot hold the content up to the cut-off: never a pass
        return _check(None, limit, None, src, unfiltered_mps2=unfiltered, track_type=kind, cutoff_hz=f["cutoff_hz"],
                      note=f"not evaluated: {f['note']}")
    return _check(v, limit, v <= limit, src, unfiltered_mps2=unfiltered, cutoff_hz=f["cutoff_hz"],
                  pass_band_hz=f["pass_band_hz"], section_m=f["section_m"], track_type=kind, utilisation=v / limit)


def _amplification(res, st, n0_hz, note: str = "") -> Dict[str, dict]:
    """1 + φ'dyn per span beside 1 + φ' of Annex C (C.2) with K = v / (2 L_φ n0), n0 the span's
    first natural frequency with the permanent load (``References.n0_hz``)."""
    c = res.case
    src = "EN 1991-2 6.4.6.5(3): 1 + phi'_dyn = max dynamic / max static response of the same train; " \
          "limit shown: 1 + phi' of EN 1991-2 Annex C (C.2) with n0 of the deck with its permanent load, for comparison"
    if st is None:
        return {k: _check(None, None, None, src, note=f"not evaluated: {note}")
                for k in ("deflection_dynamic_amplification", "moment_dynamic_amplification")}
    out = {}
    Lphi = determinant_lengths_m(c.bridge)
    # Every step's extremes (ttbi.fe.peaks): column 0 the least deflection (downward), 1 the largest moment.
    for name, get, sign in (("deflection_dynamic_amplification", "section_displacement", -1.0), ("moment_dynamic_amplification", "section_moment", 1.0)):
        best = None
        for i, (x0, L) in enumerate(zip(c.bridge.span_starts_m, c.bridge.spans_m)):
            xm = x0 + L / 2
            pick = 0 if sign < 0 else 1
            dyn = float(sign * getattr(res.peaks, get)[res.bridge._col(xm), pick])
            sta = float(sign * getattr(st.peaks, get)[st.bridge._col(xm), pick])
            if sta <= 0:
                continue
            daf = dyn / sta
            phi = phi_prime_annex_c(c.train.speed_mps, Lphi[i], n0_hz[i]) if n0_hz is not None else None
            lim = None if phi is None else 1.0 + phi
            cand = _check(daf, lim, None if lim is None else daf <= lim, src, dynamic=dyn, static=sta,
                          span_index=i, phi_prime_annex_c=phi, determinant_length_m=Lphi[i],
                          n0_Hz=None if n0_hz is None else n0_hz[i],
                          quantity=("downward midspan deflection (m)" if sign < 0 else "sagging midspan moment (N m)"))
            if best is None or daf > best["value"]:
                best = cand
        out[name] = best if best is not None else _check(None, None, None, src, note="no static response at midspan")
    return out


def _end_rotation_and_step(res, chk) -> Dict[str, dict]:
    c = res.case
    b = c.bridge
    src_r = "EN 1990 A2.4.4.2.3(3): end rotation limits are set for the project (no default)"
    step_lim = deck_end_step_limit(c, c.train.speed_kmh)
    src_s = f"EN 1991-2 6.5.4.5.2(3): vertical deck-end step vs adjacent deck/abutment, {deck_end_step_limits_text()}" \
        if chk.deck_end_step_limit_m is None else "checks.deck_end_step_limit_m"
    br = res.bridge
    if br.end_x_m.size and np.isfinite(br.end_rotation).all():
        # The core records w and the slope at both ends of every deck (rigid or elastic bearings).
        theta = np.abs(res.peaks.deck_end_rotation).max(axis=1)  # every step's (ttbi.fe.peaks)
        k = int(np.argmax(theta))
        th = float(theta[k])
        lim = chk.deck_end_rotation_limit_rad
        out = {"deck_end_rotation": _check(th, lim, None if lim is None else th <= lim, src_r, support_m=float(br.end_x_m[k]))}
        # The step between the ends that meet at a joint (or an end and the abutment): their
        # displacement difference, plus the overhang times their rotations (bearing axis to end).
        a = chk.deck_end_overhang_m
        steps = []
        ends = list(zip(br.end_x_m, br.end_displacement.T, br.end_rotation.T))
        for j, (x, w, r) in enumerate(ends):
            right_end = j % 2 == 1
            tip = w + (a * r if right_end else -a * r)
            partner = None
            if right_end and j + 1 < len(ends) and abs(ends[j + 1][0] - x) < 1e-6:
                _, w2, r2 = ends[j + 1]
                partner = w2 - a * r2
            step_j = np.abs(tip - (partner if partner is not None else 0.0)).max()
            if partner is None and not w.any():  # a rigid bearing: a × |slope|, from every step's slope (ttbi.fe.peaks)
                step_j = max(step_j, a * float(np.abs(res.peaks.deck_end_rotation[j]).max()))
            steps.append(step_j)
        step = float(max(steps)) if steps else 0.0
        if b.support_vertical_stiffness_N_per_m is None and a == 0.0:
            # Rigid bearings at the deck ends and no overhang: the model has no step by
            # construction; a pass would only hide the overhang the user has not given.
            out["deck_end_vertical_step"] = _check(None, step_lim, None, src_s,
                                                   note="rigid supports at the deck ends: set checks.deck_end_overhang_m "
                                                        "(bearing axis to deck end) to evaluate the step")
        else:
            out["deck_end_vertical_step"] = _check(step, step_lim, step <= step_lim, src_s,
                                                   method="deck ends' w ± deck_end_overhang_m × slope, against the adjacent deck end or the abutment (0); "
                                                          "at a rigid bearing from every step's slope, elsewhere from the recorded samples")
        return out
    note = "not evaluated: this result has no deck-end histories (the core records w and the slope at every deck end)"
    return {"deck_end_rotation": _check(None, chk.deck_end_rotation_limit_rad, None, src_r, note=note),
            "deck_end_vertical_step": _check(None, step_lim, None, src_s, note=note)}


def _deflection(res, chk) -> dict:
    c = res.case
    worst = None
    for i, (x0, L) in enumerate(zip(c.bridge.span_starts_m, c.bridge.spans_m)):
        on = (res.bridge.sections_m >= x0 - 1e-9) & (res.bridge.sections_m <= x0 + L + 1e-9)
        d = float(max(0.0, -res.peaks.section_displacement[on, 0].min()))  # every step's (ttbi.fe.peaks)
        ratio = L / d if d > 0 else math.inf
        if worst is None or ratio < worst[0]:
            worst = (ratio, i, d)
    assert worst is not None  # a bridge has at least one span
    ratio, i, d = worst
    lim = chk.deflection_span_ratio_limit
    return _check(ratio if math.isfinite(ratio) else None, lim, ratio >= lim,
                  "EN 1990 A2.4.4.2.3(1) L/600 unless checks.deflection_span_ratio_limit is set (passenger comfort: "
                  "EN 1990 A2.4.4.3.2 Fig. A2.3, L/delta for the span and speed; not typed in ttbi)", max_deflection_m=d, span_index=i, utilisation=(lim / ratio) if ratio > 0 else None)


def _wheels(res, chk) -> Dict[str, dict]:
    L = res.case.bridge.length_m
    on = (res.wheel_x >= 0.0) & (res.wheel_x <= L) & res.interacting[None, :]
    src_q = "GB 5599-85: wheel unloading ratio dQ/Q <= 0.6 (allowable; 0.65 dangerous), interacting wheelsets on the bridge"
    src_c = "no loss of wheel-rail contact on the bridge (dQ/Q = 1)"
    if not on.any():
        note = "no interacting wheelset on the bridge (moving forces only)"
        return {"wheel_unloading": _check(None, chk.wheel_unloading_limit, None, src_q, note=note),
                "contact_loss_on_bridge": _check(None, 0.0, None, src_c, note=note)}
    r = wheel_unloading(res.contact_force, res.static_contact_force, on)
    fmin = res.peaks.contact_force_on_deck
    if fmin is not None:  # every step's least on-deck force (ttbi.fe.peaks)
        q = np.asarray(res.static_contact_force, float)
        seen = res.interacting & np.isfinite(fmin[:, 0]) & (q > 0)
        if seen.any():
            r = float(((q[seen] - fmin[seen, 0]) / q[seen]).max())
    lost = ((res.contact_force <= 0.0) & on).any(axis=1)
    dt = res.case.solver.dt_s * res.case.solver.record_every
    t_lost = float(lost.sum() * dt)
    return {"wheel_unloading": _check(r, chk.wheel_unloading_limit, r <= chk.wheel_unloading_limit, src_q,
                                      utilisation=r / chk.wheel_unloading_limit),
            "contact_loss_on_bridge": _check(t_lost, 0.0, t_lost == 0.0, src_c)}


def _body(res, chk) -> Dict[str, dict]:
    body = res.vehicle.body_acceleration
    lim = COMFORT_LEVELS_MPS2[chk.comfort_level]
    src_a = f"EN 1990 A2.4.4.3.1 Table A2.9: b_v {lim:g} m/s2 ({chk.comfort_level.replace('_', ' ')}); bounce at the body centre"
    src_w = "Sperling ride index W_z (Sperling & Betzhold 1956), vertical; limit 2.5 'more pronounced but not unpleasant'"
    if body.size == 0:
        note = "no car body (moving forces or masses only)"
        return {"body_acceleration": _check(None, lim, None, src_a, note=note),
                "sperling_ride_index": _check(None, chk.sperling_limit, None, src_w, note=note)}
    peak = max_abs(res.peaks.vehicle_acceleration[res.vehicle.body_dofs])  # every step's (ttbi.fe.peaks)
    dt = res.case.solver.dt_s * res.case.solver.record_every
    w = max(sperling_index(body[:, j], dt) for j in range(body.shape[1]))
    return {"body_acceleration": _check(peak, lim, peak <= lim, src_a, level=comfort_level(peak), utilisation=peak / lim),
            "sperling_ride_index": _check(w, chk.sperling_limit, w <= chk.sperling_limit, src_w,
                                          utilisation=w / chk.sperling_limit)}


_NOT_GIVEN = "no references given (ttbi.checks.references(case), computed once per model and train)"


def evaluate(result: Result, checks: Optional[Checks] = None, references: Optional[References] = None) -> Dict[str, dict]:
    """Every design check of one passage, from ``result`` and ``references`` only (nothing is
    run here). ``checks`` (the limits) defaults to the case's; ``references`` is
    ``references(result.case)``: without it the deck acceleration (filtered) and the dynamic
    amplifications are "not evaluated", with a note."""
    chk = checks if checks is not None else getattr(result.case, "checks", Checks())
    refs = references
    notes = refs.notes if refs is not None else {}
    freqs = refs.deck_frequencies_hz if refs is not None else None
    st = refs.quasi_static if refs is not None else None
    out = {"deck_acceleration": _deck_acceleration(result, chk, freqs, notes.get("deck_frequencies_hz", _NOT_GIVEN))}
    n0 = refs.n0_hz if refs is not None else None
    out.update(_amplification(result, st, n0, notes.get("quasi_static", _NOT_GIVEN)))
    out.update(_end_rotation_and_step(result, chk))
    out["deflection_span_ratio"] = _deflection(result, chk)
    out.update(_wheels(result, chk))
    out.update(_body(result, chk))
    _not_evaluated_on_too_few_samples(result, out)
    for name, c in out.items():
        stamp(name, c)
    note_evaluated_checks(result, out)  # for the result's notebook repr only; never read back here
    return out


# A record with fewer samples cannot show a passage: no check is evaluated on it.
MIN_RECORDED_SAMPLES = 10
SPERLING_BAND_MAX_HZ = 20.0  # Sperling's weighting is defined to 20 Hz and beyond (docs/checks.md)


def _not_evaluated(c: dict, why: str) -> dict:
    return {**c, "value": None, "passed": None, **({"utilisation": None} if "utilisation" in c else {}),
            "note": f"not evaluated: {why}"}


def _not_evaluated_on_too_few_samples(result, out: Dict[str, dict]) -> None:
    """A check on too little data is "not evaluated", never "pass": every check when the record
    holds fewer than ``MIN_RECORDED_SAMPLES`` samples; the deck acceleration when the recorded
    step cannot represent its cut-off (Nyquist frequency below it); the Sperling index when it
    cannot represent Sperling's band."""
    n = int(np.asarray(result.t).size)
    dt = result.case.solver.dt_s * result.case.solver.record_every
    if n < MIN_RECORDED_SAMPLES:
        why = f"the record holds {n} samples (fewer than {MIN_RECORDED_SAMPLES}; solver.record_every = {result.case.solver.record_every})"
        for k in out:
            out[k] = _not_evaluated(out[k], why)
        return
    nyq = 0.5 / dt
    d = out.get("deck_acceleration", {})
    fc = d.get("cutoff_hz") or result.case.checks.acceleration_cutoff_min_hz
    aliased = nyquist_note(dt, fc)
    if d.get("value") is not None and aliased is not None:
        out["deck_acceleration"] = _not_evaluated(d, aliased)
    w = out.get("sperling_ride_index", {})
    if w.get("value") is not None and nyq < SPERLING_BAND_MAX_HZ:
        out["sperling_ride_index"] = _not_evaluated(w, f"a sample every {dt:g} s resolves up to {nyq:.3g} Hz, short of "
                                                       f"Sperling's band (to {SPERLING_BAND_MAX_HZ:g} Hz)")


def table(checks: Dict[str, dict]) -> str:
    """The checks as aligned text rows: name, value, limit, verdict (in the words of
    ``catalogue.VERDICT_WORDS``, as the web page shows the same passage's checks)."""
    rows = []
    for name, c in checks.items():
        v = "n/a" if c["value"] is None else f"{c['value']:.4g}"
        lim = "-" if c["limit"] is None else f"{c['limit']:.4g}"
        verdict = verdict_word(name, c)
        extra = (f"  (unfiltered {c['unfiltered_mps2']:.4g}, cut-off {c.get('cutoff_hz', float('nan')):.1f} Hz, content to "
                 f"{c.get('pass_band_hz', float('nan')):.1f} Hz)") if name == "deck_acceleration" and "unfiltered_mps2" in c else ""
        unit = "" if c["unit"] == "1" else " " + c["unit"]
        rows.append((name, f"{v}{unit}", lim, verdict + extra))
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    return "\n".join(f"  {a:<{w[0]}}  {b:>{w[1]}}  limit {c:>{w[2]}}  {d}" for a, b, c, d in rows)
