"""The moving-force tiers of the EN 1991-2 assessment (``ttbi.assess``), one row per passage:
the FE model through ``ttbi.sweep`` (run store, resumable) or the modal screening
(``ttbi.screen``), and the interaction runs' tier-2 checks. Each row: train, speed, mass bound,
status, and the values the assessment's checks read (deck acceleration with the content up to
the cut-off, φ′dyn, L/δ, end rotation and step)."""
from __future__ import annotations

import dataclasses
import math
import os
import warnings
from typing import Dict, List

import numpy as np

from ttbi.assessment.inputs import loaded_frequencies_hz, modally_damped, with_ballast_factor
from ttbi.codes import en1991
from ttbi.evaluation.checks import filtered_deck_acceleration, span_cutoff_hz
from ttbi.modal import screening

SCREEN_STEPS_PER_PERIOD = 40.0
TIER2_ONLY = ("body_acceleration", "wheel_unloading", "contact_loss_on_bridge")
# The deck acceleration "anywhere on the deck": sections at most 1/8 of the half-wavelength of the
# highest mode in the pass band apart (a mode's peak between two sections is then read at least
# cos(π/16) = 98.1 % of it); the screening's default 0.5 m where that is finer.
SECTIONS_PER_HALF_WAVE = 8
SCREEN_SECTION_SPACING_M = 0.5
# The screening's FE cross-check runs its moving forces on a track laid this far (m) beyond the
# decks (track.laid_beyond_decks_m), not under the whole train: the axles farther out move the
# deck by less than 3e-8 of its peak acceleration (measured against the whole track on the seed's
# governing passages, HSLM-A6 at 87.6 km/h: 2.3e-8, HSLM-A10 at 300 km/h: 6.9e-9; the suite
# asserts 1e-6 at the least 60 m, tests/test_laid_track.py), and its model is a quarter of the
# size (8 958 DOFs to 2 514: the passage 2.2 s to 0.65 s on this machine kind; docs/model.md §6).
FE_CROSS_CHECK_LAID_BEYOND_DECKS_M = 100.0


def laid_beyond_decks(case, beyond_m: float = FE_CROSS_CHECK_LAID_BEYOND_DECKS_M):
    """``case`` with its track laid beyond the decks (``track.laid_beyond_decks_m``: the case's own
    value if it sets one, else ``beyond_m``; ``max_train_length_m`` dropped, as a single passage
    shares no track) where the core's rule allows it (moving forces on a rail); else ``case``
    under the whole train."""
    from ttbi.errors import CaseError
    laid = case.track.laid_beyond_decks_m or beyond_m
    try:
        return case.replace(track=dataclasses.replace(case.track, laid_beyond_decks_m=laid, max_train_length_m=None))
    except CaseError:  # (the rule refused it: a vehicle in contact, no rail)
        return under_whole_train(case)


def under_whole_train(case):
    """``case`` with its track under the whole train (``track.laid_beyond_decks_m`` unset): what a
    run of vehicles in contact, or of the bare deck, needs."""
    if case.track.laid_beyond_decks_m is None:
        return case
    return case.replace(track=dataclasses.replace(case.track, laid_beyond_decks_m=None))


def acceleration_spacing_m(case, freqs, cutoff_min_hz=None) -> List[float]:
    """Per span the section spacing (m) that finds the deck acceleration's maximum: the span over
    n · ``SECTIONS_PER_HALF_WAVE``, n the order of the highest mode in the pass band
    (``en1990.acceleration_pass_band_hz``), n = ⌊√(f_band / f1)⌋ (a uniform simply supported span's
    f_n = n² f1, half-wavelength L/n; on continuous decks the span's share of the same rule).
    ``freqs``: per span (f1, f2, f3) of the deck as analysed."""
    cmin = case.checks.acceleration_cutoff_min_hz if cutoff_min_hz is None else cutoff_min_hz
    out = []
    for L, fr in zip(case.bridge.spans_m, freqs):
        band = en1991.acceleration_pass_band_hz(span_cutoff_hz(fr, cmin), fr)
        n = max(1, int(math.floor(math.sqrt(band / fr[0]) + 1e-9)))
        out.append(L / (n * SECTIONS_PER_HALF_WAVE))
    return out


def with_acceleration_sections(case, freqs, cutoff_min_hz=None):
    """``case`` also recording the deck every ``acceleration_spacing_m`` along each span as probe
    sections (``output.probe_sections_m``: read through the elements' shape functions, the mesh
    unchanged), so that the deck acceleration's check, over every recorded section, finds the
    maximum between the quarter points."""
    from ttbi.fe.simulate import recorded_sections
    b = case.bridge
    xs = set(case.output.probe_sections_m or ())
    have = set(recorded_sections(case))
    for x0, L, h in zip(b.span_starts_m, b.spans_m, acceleration_spacing_m(case, freqs, cutoff_min_hz)):
        k = int(math.ceil(L / h - 1e-9))
        xs.update(round(x0 + L * i / k, 9) for i in range(1, k))
    xs -= have
    return case.replace(output=dataclasses.replace(case.output, probe_sections_m=tuple(sorted(xs)) or None))

# ----------------------------------------------------------------------------- tier 1
def _tier1_rows(df, name, bound, freqs, checks_cfg, case, tier="moving_forces") -> List[dict]:
    from ttbi.fe.simulate import probe_sections, recorded_sections
    rows = []
    xs = recorded_sections(case) + probe_sections(case)
    b = case.bridge
    for r in _records(df):
        row = dict(train=name, speed_kmh=float(r["train.speed_kmh"]), bound=bound if isinstance(bound, str) else r.get("bound"),
                   tier=tier, engine="fe", status=r["status"], run_id=r["run_id"], error=r.get("error"))
        if r["status"] != "ok":
            rows.append(row)
            continue
        g = r.get
        if "checks.deck_acceleration.value" in r:
            # Filtered once, by the run's own checks, at the cut-off of the deck as analysed
            # (run_sweep hands the worker this bound's frequencies).
            peak, cut, sec = (g("checks.deck_acceleration.value"), g("checks.deck_acceleration.cutoff_hz"),
                              g("checks.deck_acceleration.section_m"))
            band = g("checks.deck_acceleration.pass_band_hz")
            peak = None if peak is None or peak != peak else float(peak)
            if peak is None:
                row["deck_acceleration_note"] = g("checks.deck_acceleration.note") or "not evaluated"
        else:  # a run without design checks (the screening's FE cross-check): filtered here, once
            peak, cut, sec, band = _filtered_peak(r, xs, b, freqs, case, checks_cfg, row)
        amp = g("checks.deflection_dynamic_amplification.value")
        row.update(deck_acceleration_mps2=peak, acceleration_cutoff_Hz=cut, acceleration_pass_band_Hz=band,
                   acceleration_section_m=sec,
                   phi_dyn=None if amp is None or amp != amp else amp - 1.0,
                   deflection_dynamic_m=g("checks.deflection_dynamic_amplification.dynamic"),
                   deflection_static_m=g("checks.deflection_dynamic_amplification.static"),
                   moment_dynamic_Nm=g("checks.moment_dynamic_amplification.dynamic"),
                   moment_static_Nm=g("checks.moment_dynamic_amplification.static"),
                   span_over_deflection=g("checks.deflection_span_ratio.value"),
                   end_rotation_rad=g("checks.deck_end_rotation.value"), end_step_m=g("checks.deck_end_vertical_step.value"))
        for k in TIER2_ONLY:
            row[k] = g(f"checks.{k}.value")
        rows.append(row)
    return rows


def _filtered_peak(r, xs, b, freqs, case, checks_cfg, row):
    """(peak, cut-off, section, pass band) of a run's kept acceleration histories, low-passed at
    each span's pass band (``freqs``; ``en1990.acceleration_pass_band_hz``). A section without its history, or recorded too coarsely to hold the
    content up to the cut-off, leaves the deck acceleration not evaluated (never a 0 that can
    only pass)."""
    hist = [(x, r.get(f"bridge.acceleration@{x}")) for x in xs]
    f = filtered_deck_acceleration(case.replace(solver=dataclasses.replace(case.solver, dt_s=float(r["dt_s"]))), hist,
                                   freqs, checks_cfg.acceleration_cutoff_min_hz)
    if f["note"] is not None:
        row["deck_acceleration_note"] = f"not evaluated: {f['note']}"
    return f["value"], f["cutoff_hz"], f["section_m"], f["pass_band_hz"]


def moving_force_tier(mf_case, name: str, train, speeds, factors: Dict[str, float], freqs: Dict[str, list], *,
                      out=None, executor=None, workers=None, progress=None, checks: bool = True) -> List[dict]:
    """Tier 1 for one train: ``train`` (moving forces) on ``mf_case`` (its damping already the
    design value + Δζ) at every speed and ballast-mass factor (``{bound: factor}``), through
    ``ttbi.sweep`` (run store ``out/store/moving_forces/<train>/<bound>``). One row per run:
    deck acceleration with the content up to the cut-off (``freqs[bound]`` per span), φ′dyn,
    L/δ, end rotation and step, tagged with train, speed and bound. ``checks=False``: the deck
    acceleration only (no design checks, so no quasi-static reference passage: the screening's
    FE cross-check), in its own store ``out/store/fe_cross_check/<train>/<bound>``."""
    rows = []
    for bnd, factor in factors.items():
        base = with_ballast_factor(mf_case.replace(train=dataclasses.replace(train, speed_kmh=float(speeds[0]))), factor)
        base = modally_damped(base, freqs[bnd], mf_case.checks.acceleration_cutoff_min_hz)
        # The deck acceleration read wherever its maximum is (sections from the pass band's highest mode).
        base = with_acceleration_sections(base, freqs[bnd], mf_case.checks.acceleration_cutoff_min_hz)
        if not checks:  # (the screening's cross-check: the deck's acceleration only)
            base = laid_beyond_decks(base)
        # The histories kept: the case's sections (the report's figures); without the run's own
        # checks (the screening's cross-check) every section, filtered here.
        keep = _keep_names(mf_case) if checks else _keep_names(base, probes=True)
        sub = f"{'moving_forces' if checks else 'fe_cross_check'}/{_slug(name)}/{bnd}"
        df = run_sweep(base, {"train.speed_kmh": [float(v) for v in speeds]}, out, sub, keep, executor, workers, progress,
                       checks=checks, frequencies_hz=freqs[bnd])
        new = _tier1_rows(df, name, bnd, freqs[bnd], mf_case.checks, base)
        for r in new:
            r["store"] = sub
            if not checks:  # (the cross-check's track, in its note)
                r["track_laid_beyond_decks_m"] = base.track.laid_beyond_decks_m
        rows += new
    return rows


def _screen_available() -> bool:
    """The compiled core has the modal engine (a core built without it falls back to the FE tier)."""
    from ttbi import _core
    return hasattr(_core, "screen")


def screen_tier(mf_case, name: str, train, speeds, factors: Dict[str, float], freqs=None, **_) -> List[dict]:
    """Tier 1 for one train by modal superposition (``ttbi.screen``: modes up to the cut-off for
    the accelerations, every mode damped at ``mf_case.bridge.damping_ratio``, the track mass
    smeared on the deck, the forces on the deck beam; the cut-off per span as the FE tier takes it,
    max(checks.acceleration_cutoff_min_hz, 1.5 f1, f3) from ``freqs[bound]``). One row per speed
    and bound, the worst span."""
    screen = screening.screen
    import pandas as pd
    rows = []
    for bnd, factor in factors.items():
        c = with_ballast_factor(mf_case, factor)
        # The cut-off the FE tier uses, per span from that bound's loaded f1, f3 and the case's
        # floor checks.acceleration_cutoff_min_hz: one screening per distinct cut-off.
        fr = (freqs or {}).get(bnd) or loaded_frequencies_hz(c, 1.0)
        fcs = [span_cutoff_hz(f, mf_case.checks.acceleration_cutoff_min_hz) for f in fr]
        parts = []
        for fc in sorted(set(fcs)):
            # 40 steps per cut-off period: the step-sampled peak is low by <= 1 − cos(π/40) = 0.31 %.
            # Sections close enough to find the acceleration's maximum (acceleration_spacing_m).
            h = min([SCREEN_SECTION_SPACING_M] + acceleration_spacing_m(c, fr, mf_case.checks.acceleration_cutoff_min_hz))
            d = screen(c, {name: train}, [float(v) for v in speeds], cutoff_hz=fc, steps_per_period=SCREEN_STEPS_PER_PERIOD,
                       section_spacing_m=h)
            d.attrs = {}  # (the decks' facts, not read here: each selection below would deep-copy them)
            parts.append(d[d["span"].isin([j for j, x in enumerate(fcs) if x == fc])])
        df = pd.concat(parts, ignore_index=True)
        rows += _screen_rows(df, name, bnd, c.bridge.spans_m)
    return rows


def _screen_rows(df, name, bnd, spans_m) -> List[dict]:
    """One row per speed (the worst span) of a screening table, on its columns as arrays: a
    DataFrame row or group per speed would copy the table's attrs each time (most of the
    assessment's time before)."""
    col = {k: df[k].to_numpy() for k in ("speed_kmh", "span", "max_acceleration_mps2", "cutoff_Hz", "phi_dyn",
                                         "max_deflection_m", "static_max_deflection_m", "midspan_max_deflection_m",
                                         "max_moment_Nm", "static_max_moment_Nm", "end_rotation_rad")}
    span_len = np.asarray(spans_m, float)[col["span"].astype(int)]
    speeds, group = np.unique(col["speed_kmh"], return_inverse=True)
    order = np.argsort(group, kind="stable")  # each speed's rows in table order
    if len(speeds) == len(group) and not np.isnan(col["max_acceleration_mps2"]).any() and \
            not np.isnan(col["max_deflection_m"]).any():
        return _one_row_per_speed(col, order, span_len, name, bnd)
    starts = np.searchsorted(group[order], np.arange(len(speeds)))
    rows = []
    for v, idx in zip(speeds, np.split(order, starts[1:])):
        k = idx[np.nanargmax(col["max_acceleration_mps2"][idx])]  # the first of the largest, as idxmax
        d = idx[np.nanargmax(col["max_deflection_m"][idx])]
        rows.append(dict(train=name, speed_kmh=float(v), bound=bnd, tier="moving_forces", engine="screen", status="ok",
                         run_id=None, error=None, deck_acceleration_mps2=float(col["max_acceleration_mps2"][k]),
                         acceleration_cutoff_Hz=float(col["cutoff_Hz"][k]), acceleration_section_m=None,
                         phi_dyn=float(np.nanmax(col["phi_dyn"][idx])),
                         deflection_dynamic_m=float(col["max_deflection_m"][d]),
                         deflection_static_m=float(col["static_max_deflection_m"][d]),
                         midspan_deflection_m=float(np.nanmax(col["midspan_max_deflection_m"][idx])),
                         moment_dynamic_Nm=float(col["max_moment_Nm"][d]), moment_static_Nm=float(col["static_max_moment_Nm"][d]),
                         span_over_deflection=float(np.min(span_len[idx] / col["max_deflection_m"][idx])),
                         end_rotation_rad=float(np.nanmax(np.abs(col["end_rotation_rad"][idx]))), end_step_m=None,
                         **{t: None for t in TIER2_ONLY}))
    return rows


def _one_row_per_speed(col, order, span_len, name, bnd) -> List[dict]:
    """``_screen_rows`` where each speed has one row (one span), column by column: the maxima of
    one value are that value, so the rows are the table's own numbers in speed order."""
    c = {k: v[order].tolist() for k, v in col.items()}
    c["span_over_deflection"] = (span_len[order] / col["max_deflection_m"][order]).tolist()
    c["end_rotation_rad"] = np.abs(col["end_rotation_rad"][order]).tolist()
    none = {t: None for t in TIER2_ONLY}
    return [dict(train=name, speed_kmh=v, bound=bnd, tier="moving_forces", engine="screen", status="ok", run_id=None, error=None,
                 deck_acceleration_mps2=acc, acceleration_cutoff_Hz=cut, acceleration_section_m=None, phi_dyn=phi,
                 deflection_dynamic_m=dy, deflection_static_m=ds, midspan_deflection_m=mid, moment_dynamic_Nm=md,
                 moment_static_Nm=ms, span_over_deflection=r, end_rotation_rad=rot, end_step_m=None, **none)
            for v, acc, cut, phi, dy, ds, mid, md, ms, r, rot in zip(
                c["speed_kmh"], c["max_acceleration_mps2"], c["cutoff_Hz"], c["phi_dyn"], c["max_deflection_m"],
                c["static_max_deflection_m"], c["midspan_max_deflection_m"], c["max_moment_Nm"], c["static_max_moment_Nm"],
                c["span_over_deflection"], c["end_rotation_rad"])]


def run_sweep(base, grid, out, sub, keep, executor, workers, progress=None, checks: bool = True, frequencies_hz=None):
    """One ``ttbi.sweep`` into ``out/store/<sub>`` (or in memory), warnings of the runs kept in the
    run store, not printed; each run's design checks evaluated unless ``checks`` is False, the
    deck acceleration's cut-off from ``frequencies_hz`` (per span: the deck as analysed) when
    given."""
    import functools

    from ttbi.evaluation.checks import evaluate_with_references
    from ttbi.studies.sweep import sweep
    path = None if out is None else os.path.join(out, "store", sub)
    if executor is None and math.prod(len(v) for v in grid.values()) == 1:
        executor = "serial"  # one passage: in this process (a worker pool costs more than the run)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # A failed passage is retried on a re-run: a hole in the envelope must not persist.
        return sweep(base, grid, out=path, executor=executor, workers=workers, keep=keep, progress=progress,
                     assess=functools.partial(evaluate_with_references, frequencies_hz=frequencies_hz) if checks else None,
                     retry_failed=True)


def _keep_names(case, probes: bool = False) -> List[str]:
    from ttbi.fe.simulate import probe_sections, recorded_sections
    return [f"bridge.acceleration@{x}" for x in recorded_sections(case) + (probe_sections(case) if probes else [])]


def _tier2_extras(df, rows):
    by_id = {r["run_id"]: r for r in rows}
    for r in _records(df):
        row = by_id.get(r["run_id"])
        if row is None or r["status"] != "ok":
            continue
        for k in TIER2_ONLY:
            row[k] = r.get(f"checks.{k}.value")
            row[f"{k}_limit"] = r.get(f"checks.{k}.limit")
            row[f"{k}_passed"] = r.get(f"checks.{k}.passed")
            row[f"{k}_source"] = r.get(f"checks.{k}.source")
            row[f"{k}_note"] = r.get(f"checks.{k}.note")


def _records(df) -> List[dict]:
    """The rows of a sweep table as dicts (``iterrows`` builds a Series per row and copies the
    table's attrs each time)."""
    return df.to_dict(orient="records")


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_").lower()


# What the discretization study reads of each governing passage (summary names, as ttbi.sweep's).
DISCRETIZATION_OUTPUTS = ("spans.*.midspan_max_deflection_m", "spans.*.midspan_max_abs_acceleration_mps2",
                          "contact.bridge.max_force_N", "contact.bridge.min_force_N",
                          "vehicles.max_abs_body_acceleration_mps2")


def governing_discretization(checks, models, mf_case, it_case, all_bounds) -> List[dict]:
    """The discretization error of every governing FE passage: dt halved twice (``ttbi.convergence``),
    one row per (passage, output) with the checks it governs."""
    from ttbi.studies.convergence import convergence
    passages: Dict[tuple, list] = {}
    for ck, g in checks.items():
        if g.get("speed_kmh") is None or g.get("train") not in models:
            continue
        m = models[g["train"]]
        if g.get("tier") == "interaction":
            if m["cars"] is None:
                continue
            base, tier = it_case.replace(train=dataclasses.replace(m["cars"], speed_kmh=float(g["speed_kmh"]))), "interaction"
            base = modally_damped(base, loaded_frequencies_hz(base, all_bounds[g["bound"]]["factor"]))
        elif ck == "deck_acceleration":
            base, tier = mf_case.replace(train=dataclasses.replace(m["train"], speed_kmh=float(g["speed_kmh"]))), "moving_forces"
            # Damped as the FE tier ran it: modally, up to that bound's cut-off.
            base = modally_damped(base, loaded_frequencies_hz(base, all_bounds[g["bound"]]["factor"]))
        else:
            continue
        key = (g["train"], float(g["speed_kmh"]), g["bound"], tier)
        passages.setdefault(key, [with_ballast_factor(base, all_bounds[g["bound"]]["factor"]), []])[1].append(ck)
    rows = []
    for (train, v, bnd, tier), (case, governs) in passages.items():
        df = convergence(case, refine="dt", levels=3, outputs=DISCRETIZATION_OUTPUTS)
        for name, r in df.iterrows():
            rows.append(dict(train=train, speed_kmh=v, bound=bnd, tier=tier, governs=governs, output=name,
                             dt_s=[case.solver.dt_s / 2 ** i for i in range(3)], values=list(r["values"]),
                             value=r["value"], extrapolated=r["extrapolated"], observed_order=r["observed_order"],
                             gci_percent=r["gci_percent"], case_gci_percent=r.get("case_gci_percent"),
                             asymptotic=r["asymptotic"], note=r["note"]))
    return rows
