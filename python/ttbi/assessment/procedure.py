"""The EN 1991-2 dynamic assessment of a railway bridge, one call and one report.

    a = ttbi.assess(case, line_speed_kmh=250.0, out="assessment")
    a.flowchart["dynamic_analysis_required"], a.passed, a.checks["deck_acceleration"]

What it does (docs/checks.md has every clause and what is not covered):

1. Fig. 6.9: n0 of the deck with its permanent load (track masses riding on it) against the
   Fig. 6.10 limits, each decision with its clause and numbers (``ttbi.en1991.flowchart``).
2. Load models (Table 6.4): HSLM-A1 … A10 (HSLM-B for each simply supported span < 7 m,
   decks in series included), real
   trains (the case's own train when it has cars, or those named), each as moving forces.
3. Speeds (§6.4.6.2): from ``speed_min_kmh`` to 1.2 × the line speed in coarse steps, refined
   around every resonance v = n_j · λ / i of the loaded deck's modes and the trains' spacings.
4. Damping (§6.4.6.3.1, Table 6.6) for the deck type and span, + Δζ (eq. 6.13) for the moving
   force tier; the ballast mass at its lower and upper bound (§6.4.6.3.2(3)): every run is tagged.
5. Tier 1, moving forces for every train × speed × bound; tier 2, the full interaction model
   (cars, track, contact) for every real train at the governing speed and bound of every check;
   both tiers run through ``ttbi.sweep`` (run store under ``out``, resumable).
6. Checks: deck acceleration (EN 1990 A2.4.4.2.1(4)P, frequency content up to
   max(30 Hz, 1.5 f1, f3), the modes up to it whole: ``en1990.acceleration_pass_band_hz``; the FE
   tier damps the deck modally, ``inputs.modally_damped``), φ′dyn and the §6.4.6.5(3) design
   moment with φ″ (``design_moment``), deflection L/δ, end rotation, vertical deck-end step under
   LM71 × Φ (``lm71``), and in tier 2 the car body acceleration (Table A2.9), ΔQ/Q and loss of
   contact. Which of them the code requires for this bridge, and so the verdict, is
   ``verdicts``'; the result type is ``result.Assessment``.
"""
from __future__ import annotations

import concurrent.futures
import dataclasses
from typing import TYPE_CHECKING, Any, Callable, List, Optional

from ttbi.assessment import arguments
from ttbi.assessment.design_moment import design_enhancement, warm_design_enhancement
from ttbi.assessment.envelopes import assessment_envelopes
from ttbi.assessment.inputs import (  # noqa: F401
    annex_e_estimate,
    case_train_statement,
    default_speed_min_kmh,
    design_damping,
    hslm_b_caution,
    load_model_facts,
    load_models,
    loaded_frequencies_hz,
    mass_bounds,
    modally_damped,
    real_train_caution,
    span_cutoff_hz,
    speeds_kmh,
    track_mass_per_length_kg_per_m,
    with_ballast_factor,
)
from ttbi.assessment.lm71 import STEP_NOT_DEFINED, DeckStatics, comfort_by_interaction, lm71_checks
from ttbi.assessment.options import ENGINES, AssessOptions  # noqa: F401  (ttbi.AssessOptions)
from ttbi.assessment.result import Assessment, prepared_runs  # noqa: F401  (ttbi.Assessment)
from ttbi.assessment.tiers import (  # noqa: F401
    TIER2_ONLY,
    _keep_names,
    _screen_available,
    _slug,
    _tier1_rows,
    _tier2_extras,
    governing_discretization,
    moving_force_tier,
    run_sweep,
    screen_tier,
    under_whole_train,
    with_acceleration_sections,
)
from ttbi.assessment.verdicts import (  # noqa: F401
    REQUIRED_CHECKS,
    TIER1_CHECKS,
    UNDER_LM71,
    UNDER_LM71_NOTE,
    comfort_coverage,
    failed_rows,
    governing_checks,
    mark_failed,
    mark_required,
    step_limits,
    step_verdict,
)
from ttbi.codes import en1991
from ttbi.errors import CaseError
from ttbi.evaluation.catalogue import stamp
from ttbi.evaluation.catalogue import unit as catalogue_unit
from ttbi.evaluation.checks import flat_low_pass  # noqa: F401  (ttbi.assessment.procedure.flat_low_pass: the filter the tiers use)
from ttbi.schema.validation import shown

if TYPE_CHECKING:
    from ttbi.schema.case import Case

_step_verdict = step_verdict  # the names the tests and callers knew
_mark_failed = mark_failed

SW2_NOT_APPLIED = "SW/2 (heavy traffic, §6.3.3) in the deformation checks"
NOT_COVERED = {
    "deck twist (EN 1990 A2.4.4.2.2)": "a 2D model has one track line and no torsion",
    "lateral deck deformation and first lateral frequency (A2.4.4.2.4)": "a 2D vertical model",
    "torsional frequency n_T > 1.2 n0 (Fig. 6.9)": "a 2D model has no torsional modes",
    "Annex F exemption (v/n0)lim of Tables F.1/F.2": "not typed; the exemption is never taken",
    "fatigue (§6.4.6.6)": "not assessed",
    "LM71 / SW design effects (§6.4.6.5(3) comparison)": "given for a single simply supported span only",
    SW2_NOT_APPLIED: "not applied: the line is not declared to carry heavy traffic (checks.heavy_traffic_sw2 = false; "
                     "LM71, and SW/0 on continuous decks, are)",
    "horizontal deck-end displacement δH (§6.5.4.5.2(2))": "a 2D vertical model without longitudinal DOFs",
}


def flowchart_of(case, line_speed_kmh: float, edition: str = "2003") -> dict:
    """Fig. 6.9 for ``case``'s bridge: n0 of the deck with its permanent track mass (nominal
    ballast), L (L_φ for continuous bridges), simple structure = one simply supported span on
    rigid supports."""
    from ttbi.evaluation.checks import determinant_lengths_m
    b = case.bridge
    n0 = loaded_frequencies_hz(case, 1.0)[0][0]
    L = determinant_lengths_m(b)[0] if b.continuous else b.spans_m[0]
    return en1991.flowchart(max_line_speed_kmh=float(line_speed_kmh), continuous=b.continuous, simple_structure=_simple(b),
                            span_m=L, n0_hz=n0, edition=edition)


def _simple(b) -> bool:
    return not b.continuous and b.support_vertical_stiffness_N_per_m is None and len(b.spans_m) == 1


def _check_inputs(case, o: AssessOptions):
    """The case against the options (checked on their own by ``AssessOptions``), before anything
    runs (CaseError naming each): the case, the mass bounds, the engine built in. Returns (the
    highest speed, the lowest speed (km/h), every mass bound, the bounds to run)."""
    case.validate()
    assert o.line_speed_kmh is not None  # (AssessOptions refused anything but a positive number)
    vmax = en1991.max_speed_kmh(o.line_speed_kmh)
    vmin = float(o.speed_min_kmh) if o.speed_min_kmh is not None else default_speed_min_kmh(vmax)
    all_bounds = mass_bounds(case)
    bounds = ["nominal"] if "nominal" in all_bounds else list(o.bounds)
    for bnd in bounds:
        if bnd not in all_bounds:
            raise CaseError(f"bounds: {bnd!r} unknown; allowed: {', '.join(map(repr, all_bounds))}")
    if o.engine == "screen" and not _screen_available():
        raise CaseError("engine = 'screen': ttbi.screen is not available in this build; use 'fe'")
    return vmax, vmin, all_bounds, bounds


def _chosen_models(case, real_trains, universal):
    models = load_models(case, real_trains)
    if universal is not True:
        keep_u = set() if not universal else set(universal)
        bad = keep_u - {k for k, m in models.items() if m["kind"] == "universal"}
        if bad:
            raise CaseError(f"universal: {', '.join(shown(x) for x in sorted(bad))} not among the load models of Table 6.4 for this bridge "
                            f"({', '.join(k for k, m in models.items() if m['kind'] == 'universal')})")
        models = {k: m for k, m in models.items() if m["kind"] != "universal" or k in keep_u}
    if not models:
        raise CaseError("assess: no load model to run (universal = False and no real train)")
    return models


def _resonance_frequencies(case, freqs, bounds, resonance_modes):
    """(the loaded deck's frequencies (Hz) the speed grid is refined around, up to the cut-off;
    the highest cut-off of the spans and bounds (Hz))."""
    cut = max(span_cutoff_hz(f, case.checks.acceleration_cutoff_min_hz) for bnd in bounds for f in freqs[bnd])
    n = resonance_modes if resonance_modes is not None else None
    fs = sorted({f for bnd in bounds for fr in freqs[bnd] for f in fr[:n]})
    return [f for f in fs if f <= cut], cut


def _fe_cross_check(ga, models, mf_case, all_bounds, freqs, out, executor, workers, progress=None):
    """The governing screening passage again on the FE model (through ttbi.sweep): its histories
    for the report and a cross-check of the screening engine."""
    (fe,) = moving_force_tier(mf_case, ga["train"], models[ga["train"]]["train"], [ga["speed_kmh"]],
                              {ga["bound"]: all_bounds[ga["bound"]]["factor"]}, {ga["bound"]: freqs[ga["bound"]]},
                              out=out, executor=executor, workers=workers, progress=progress, checks=False)
    ga.update(run_id=fe["run_id"], store=fe["store"], section_m=fe.get("acceleration_section_m"), cutoff_Hz=fe.get("acceleration_cutoff_Hz"),
              pass_band_Hz=fe.get("acceleration_pass_band_Hz"),
              fe_model_value=fe.get("deck_acceleration_mps2"), note=_fe_cross_check_note(fe))
    return fe  # (a failed re-run is listed in failed_runs)


def _interaction_tier(case, models, rows, all_bounds, freqs, design, out, executor, workers, progress):
    """Tier 2: the interaction model for every real train at the governing case of every
    tier-1 check; (rows, comparison with the moving forces, the interaction case)."""
    irows: List[dict] = []
    comparison: List[dict] = []
    it_case = under_whole_train(case).replace(bridge=dataclasses.replace(case.bridge, damping_ratio=design["interaction_percent"] / 100))
    for name, m in models.items():
        if m["cars"] is None:
            continue
        mine = [r for r in rows if r["train"] == name]
        gov = governing_checks(mine, case, "moving_forces")
        pairs = sorted({(g["speed_kmh"], g["bound"]) for g in gov.values() if g.get("speed_kmh") is not None})
        for bnd in sorted({p[1] for p in pairs}):
            base = with_ballast_factor(it_case.replace(train=dataclasses.replace(m["cars"], speed_kmh=pairs[0][0])), all_bounds[bnd]["factor"])
            # The deck damped as in the moving-force tier: every mode up to the cut-off at ζ.
            base = modally_damped(base, freqs[bnd], case.checks.acceleration_cutoff_min_hz)
            base = with_acceleration_sections(base, freqs[bnd])  # the deck acceleration wherever its maximum is
            vs = [v for v, bb in pairs if bb == bnd]
            df = run_sweep(base, {"train.speed_kmh": vs}, out, f"interaction/{_slug(name)}/{bnd}", _keep_names(case), executor,
                           workers, progress, frequencies_hz=freqs[bnd])
            new = _tier1_rows(df, name, bnd, freqs[bnd], case.checks, base, tier="interaction")
            for r in new:
                r["store"] = f"interaction/{_slug(name)}/{bnd}"
            _tier2_extras(df, new)
            irows += new
        for ck, g in gov.items():
            if g.get("speed_kmh") is None:
                continue
            col = TIER1_CHECKS[ck]
            it = [r for r in irows if r["train"] == name and r["speed_kmh"] == g["speed_kmh"] and r["bound"] == g["bound"]]
            iv = it[0].get(col) if it and it[0]["status"] == "ok" else None
            comparison.append(dict(train=name, check=ck, speed_kmh=g["speed_kmh"], bound=g["bound"], moving_forces=g["value"],
                                   interaction=iv, ratio=None if iv is None or not g["value"] else iv / g["value"]))
    return irows, comparison, it_case


def _tier2_checks(irows) -> dict:
    """The checks only the interaction tier gives: the worst interaction passage of each."""
    checks = {}
    for k in TIER2_ONLY:
        vals = [r for r in irows if r.get(k) is not None and r[k] == r[k]]
        src = next((r.get(f"{k}_source") for r in irows if r.get(f"{k}_source")), "")
        unit = catalogue_unit(k)
        if not vals:
            note = next((r.get(f"{k}_note") for r in irows if r.get(f"{k}_note")), None)
            checks[k] = dict(value=None, limit=None, passed=None, source=src, tier="interaction", unit=unit,
                             note=note or "not evaluated: no interaction run (no real train with cars in the assessment)")
            continue
        g = max(vals, key=lambda r: r[k])
        ok = [r.get(f"{k}_passed") for r in vals if r.get(f"{k}_passed") is not None]
        checks[k] = dict(value=float(g[k]), limit=g.get(f"{k}_limit"), passed=None if not ok else all(bool(x) for x in ok),
                         source=src, tier="interaction", unit=unit, train=g["train"], speed_kmh=g["speed_kmh"], bound=g["bound"],
                         run_id=g["run_id"])
    return checks


def _not_covered(models, lm71_d, checks) -> dict:
    not_covered = dict(NOT_COVERED)
    if lm71_d["sw2_considered"]:
        del not_covered[SW2_NOT_APPLIED]
    not_covered.update(hslm_b_caution(models))
    not_covered.update(real_train_caution(models))
    if lm71_d["steps"] is None:
        not_covered["deck-end vertical step under LM71 (EN 1991-2 §6.5.4.5.2)"] = STEP_NOT_DEFINED
    if checks["passenger_comfort_deflection_lm71"]["value"] is None:  # (after the verdicts are final)
        route = comfort_by_interaction(checks.get("body_acceleration"))
        checks["passenger_comfort_deflection_lm71"]["note"] += "; " + route
        not_covered["passenger comfort L/δ of Fig. A2.3 above 200 km/h or 120 m"] = (
            "the curves are typed for 120 … 200 km/h only, where two public digitizations agree; " + route)
    return not_covered


def _identity(case, case_file, name) -> dict:
    """What identifies the report: name, date (UTC), ttbi version, the case file and its sha256,
    and the case as TOML (``ttbi.load_case`` of report.html reads it back)."""
    import datetime
    import hashlib
    import os

    from ttbi._core import __version__
    from ttbi.files.case_toml import case_to_toml
    sha = None
    if case_file is not None:
        with open(case_file, "rb") as fh:
            sha = hashlib.sha256(fh.read()).hexdigest()
    stem = None if case_file is None else os.path.splitext(os.path.basename(os.fspath(case_file)))[0]
    return dict(name=name or stem or "built-in seed case", date_utc=datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                ttbi_version=__version__, case_file=None if case_file is None else os.fspath(case_file), case_sha256=sha,
                case_toml=case_to_toml(case))


def _bridge_inputs(case, design) -> dict:
    """The bridge as assessed, in SI units (the report's input table); ``design``: the damping
    used (``inputs.design_damping``, percent)."""
    b, t = case.bridge, case.track
    kv = b.support_vertical_stiffness_N_per_m
    return dict(spans_m=list(b.spans_m), continuous=b.continuous, E_Pa=b.E_Pa, I_m4=b.I_m4, EI_Nm2=b.E_Pa * b.I_m4,
                mass_per_length_kg_per_m=b.mass_per_length_kg_per_m, deck_type=b.deck_type,
                supports="rigid" if kv is None else f"elastic, {kv:.4g} N/m vertical",
                support_rotational_stiffness_Nm_per_rad=b.support_rotational_stiffness_Nm_per_rad,
                track_preset=t.preset, damping_case_percent=100 * b.damping_ratio,
                damping_moving_forces_percent=design["moving_forces_percent"],
                damping_interaction_percent=design["interaction_percent"])


def preflight(case: "Case", o: AssessOptions) -> dict:
    """Everything ``assess`` checks about ``case`` against its options ``o`` before its first run,
    in its order: the speed range and the mass bounds (``_check_inputs``), the trains
    (``_chosen_models``), the frequencies, the damping (``inputs.design_damping``), the resonances
    and the work and time step of the runs (``arguments.before_the_runs``). ``CaseError`` naming
    what is refused; else what it computed, for ``assess`` to go on with (the web front end calls
    it before it queues a job: one guard, never a copy)."""
    vmax, vmin, all_bounds, bounds = _check_inputs(case, o)
    models = _chosen_models(case, o.real_trains, o.universal)
    freqs = {bnd: loaded_frequencies_hz(case, all_bounds[bnd]["factor"]) for bnd in all_bounds}
    freqs["nominal"] = loaded_frequencies_hz(case, 1.0)
    design = design_damping(case, o.damping_percent, o.damping_above_code,  # the damping used, with its reasons
                            o.interaction and any(m["cars"] is not None for m in models.values()))
    mf_case = case.replace(bridge=dataclasses.replace(case.bridge, damping_ratio=design["moving_forces_percent"] / 100))
    if o.dt_s is not None:
        mf_case = mf_case.replace(solver=dataclasses.replace(mf_case.solver, dt_s=float(o.dt_s)))
    fs, cut = _resonance_frequencies(case, freqs, bounds, o.resonance_modes)
    arguments.before_the_runs(mf_case, models, fs, cut, len(bounds), vmax, vmin, o.speed_step_kmh, o.refine_kmh,
                              o.refine_step_kmh)
    return dict(vmax=vmax, vmin=vmin, all_bounds=all_bounds, bounds=bounds, models=models, freqs=freqs, design=design,
                mf_case=mf_case, fs=fs, cut=cut)


def assess(case: Optional["Case"] = None, line_speed_kmh: Optional[float] = None, *, options: Optional[AssessOptions] = None,
           executor: Any = None, progress: Optional[Callable[[int, int, int], object]] = None, **keywords: Any) -> Assessment:
    """The EN 1991-2 dynamic assessment of ``case``'s bridge (default the seed case) at the
    maximum line speed ``line_speed_kmh`` (see the module docstring). What to assess is
    ``options``, a ``ttbi.AssessOptions`` (every option there with its meaning), or its fields as
    keywords: ``ttbi.assess(case, line_speed_kmh=300.0, edition="2003", out=None)``; keywords
    beside ``options`` replace its fields. ``executor``: where the runs go (a
    ``concurrent.futures`` executor; default a local process pool of ``options.workers``);
    ``progress(done, failed, total)``: called as runs finish. Raises ``CaseError`` for bad input
    (an unknown keyword named) before anything runs. Shear and moment envelopes:
    ``Assessment.envelopes`` (``assessment.envelopes``); the EN 15528 line categories asked for
    (``options.line_categories``): ``Assessment.line_categories``."""
    from ttbi.evaluation.checks import determinant_lengths_m
    from ttbi.schema.case import Case
    case = Case() if case is None else case
    if not isinstance(case, Case):
        raise CaseError(f"assess(case): expected a ttbi.Case, got {type(case).__name__}")
    if line_speed_kmh is not None:
        keywords["line_speed_kmh"] = line_speed_kmh
    if options is None:
        o = AssessOptions.from_keywords(**keywords)
    elif not isinstance(options, AssessOptions):
        raise CaseError(f"options = {shown(options)}: must be a ttbi.AssessOptions (or give its fields as keywords)")
    else:
        o = options.replace(**keywords) if keywords else options
    # The options are checked (AssessOptions); the case against them, --out tried: before anything.
    out = arguments.output_dir(o.out)
    pre = preflight(case, o)
    vmax, vmin, models, freqs, design = pre["vmax"], pre["vmin"], pre["models"], pre["freqs"], pre["design"]
    assert o.line_speed_kmh is not None  # (AssessOptions refused anything but a positive number)
    V = float(o.line_speed_kmh)
    edition = o.edition
    use_screen = o.engine == "screen" or (o.engine == "auto" and _screen_available())
    b = case.bridge
    identity = _identity(case, o.case_file, o.name)

    # 1. Frequencies with the permanent load and the flowchart (nominal mass; bounds beside).
    bare = loaded_frequencies_hz(case.replace(track=dataclasses.replace(case.track, preset="none", laid_beyond_decks_m=None)), 1.0)
    Lphi = determinant_lengths_m(b)
    n0 = freqs["nominal"][0][0]
    fc = flowchart_of(case, V, edition)
    frequencies = dict(loaded_Hz={k: [list(f) for f in v] for k, v in freqs.items()}, bare_deck_Hz=[list(f) for f in bare],
                       track_mass_per_length_kg_per_m=track_mass_per_length_kg_per_m(case),
                       deck_mass_per_length_kg_per_m=b.mass_per_length_kg_per_m, determinant_length_m=Lphi)

    # What reads the deck and the trains alone (LM71, the static moment envelopes, Annex E) is
    # computed in a second thread while the core runs the passages (it releases the GIL); the
    # static checks that read the passages' rows follow them there (_static_part).
    pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="ttbi-statics")
    try:  # (on Ctrl-C or an error: the table's work cancelled, the statics' finished, then raised)
        return _assess_passages(case, o, pool.submit(_row_free_part, case, models, o, V, n0, design, vmin, vmax), pool, out,
                                pre, V, use_screen, identity, fc, frequencies, Lphi, n0, executor, progress)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _assess_passages(case: "Case", o: AssessOptions, row_free: "concurrent.futures.Future[tuple]",
                     pool: concurrent.futures.ThreadPoolExecutor, out: Optional[str], pre: dict, V: float, use_screen: bool,
                     identity: dict, fc: dict, frequencies: dict, Lphi: Any, n0: float, executor: Any,
                     progress: Optional[Callable[[int, int, int], object]]) -> Assessment:
    """``assess`` from its tier 1 on (``row_free``: the future of ``_row_free_part``)."""
    from ttbi.fe.simulate import recorded_sections
    vmax, vmin, all_bounds, bounds, models, freqs, design, mf_case, fs = (
        pre["vmax"], pre["vmin"], pre["all_bounds"], pre["bounds"], pre["models"], pre["freqs"], pre["design"],
        pre["mf_case"], pre["fs"])
    edition, speed_step_kmh, refine_kmh, refine_step_kmh, workers, interaction = (
        o.edition, o.speed_step_kmh, o.refine_kmh, o.refine_step_kmh, o.workers, o.interaction)
    b = case.bridge
    # 2.-5. Speeds per train, tier 1 (moving forces + Δζ) through ttbi.sweep or the screening.
    rows: List[dict] = []
    speed_info = {}
    tier = screen_tier if use_screen else moving_force_tier
    for k, (nm, m) in enumerate(models.items()):
        grid_v, res = speeds_kmh(V, fs, m["spacings_m"], speed_min_kmh=vmin, step_kmh=speed_step_kmh,
                                 refine_kmh=refine_kmh, refine_step_kmh=refine_step_kmh, max_speed_kmh=m.get("max_speed_kmh"))
        speed_info[nm] = dict(speeds_kmh=[float(v) for v in grid_v], resonances_kmh=res, spacings_m=m["spacings_m"],
                              max_speed_kmh=m.get("max_speed_kmh"), max_speed_source=m.get("max_speed_source"))
        rows += tier(mf_case, nm, m["train"], grid_v, {bnd: all_bounds[bnd]["factor"] for bnd in bounds},
                     {bnd: freqs[bnd] for bnd in bounds}, out=out, executor=executor, workers=workers, progress=progress)
        if use_screen and progress is not None:  # the screening has no sweep to report: one step per train
            progress(k + 1, 0, len(models))
    refused = row_free.exception() if row_free.done() else None
    if refused is not None:  # (refused already: raised before the FE passages)
        raise refused
    step_limits(rows, case, V)
    checks = governing_checks(rows, case, "moving_forces")
    step_verdict(checks, rows)
    ga = checks["deck_acceleration"]
    fe_rows: List[dict] = []  # the governing passage again on the FE model: its failure is a failed run too
    # The static checks and the envelopes read the screening's rows, never an FE passage: the
    # second thread computes them while this one runs the FE passages (the core steps them with
    # the GIL released); their results are added to the checks below in the order they always were.
    later = pool.submit(_static_part, case, rows, models, freqs, o, V, n0, Lphi, design, row_free.result)
    table = pool.submit(prepared_runs, rows)  # (then the runs' table, records, JSON and CSV for the report)
    if use_screen and ga.get("train") is not None:
        fe_rows = [_fe_cross_check(ga, models, mf_case, all_bounds, freqs, out, executor, workers, progress)]
    # Tier 2 and the checks only it gives.
    irows, comparison, it_case = _interaction_tier(case, models, rows, all_bounds, freqs, design, out, executor,
                                                   workers, progress) if interaction else ([], [], None)
    enhancement, (lm71_c, lm71_d), (envelopes, categories), annex_e = later.result()
    prepared = table.result()
    if it_case is None:
        it_case = under_whole_train(case).replace(bridge=dataclasses.replace(b, damping_ratio=design["interaction_percent"] / 100))
    step_limits(irows, case, V)
    checks.update(_tier2_checks(irows))
    comfort_coverage(checks, models, V, interaction)  # the car body answers comfort only at the line speed
    checks["design_enhancement"] = enhancement
    checks.update(lm71_c)
    mark_failed(checks, [*TIER1_CHECKS, "design_enhancement"], failed_rows(rows))
    mark_failed(checks, TIER2_ONLY, failed_rows(irows))
    # The governing deck-acceleration passage again on the FE model: if it failed, the check it
    # cross-checks is not settled (its histories and the engines' agreement are missing).
    mark_failed(checks, ["deck_acceleration"], failed_rows(fe_rows))
    not_covered = _not_covered(models, lm71_d, checks)
    mark_required(checks, fc)
    for ck, c in checks.items():  # unit, direction and clause of the check catalogue
        stamp(ck, c)
    inputs = dict(line_speed_kmh=V, max_speed_kmh=vmax, min_speed_kmh=vmin, step_kmh=speed_step_kmh,
                  refine_kmh=refine_kmh, refine_step_kmh=refine_step_kmh, edition=edition, bounds=list(bounds),
                  load_models={k: load_model_facts(m) for k, m in models.items()},
                  speeds=speed_info, dt_s=mf_case.solver.dt_s, acceleration_sections_m=recorded_sections(case),
                  engine="screen (ttbi.screen, modal superposition)" if use_screen else "fe (moving forces through ttbi.sweep)",
                  runs=len(rows), interaction_runs=len(irows), resonance_frequencies_Hz=fs, bridge=_bridge_inputs(case, design),
                  damping_percent=design["project_percent"], damping_above_code=design["above_code_reason"],
                  case_train=case_train_statement(models, V))
    # What ``ttbi assess --verify`` reruns (report.json["inputs"]["options"]): the options that
    # decide the results, as ``assess`` takes them (not where or how it ran: out, workers, figures, the title).
    inputs["options"] = {f.name: list(getattr(o, f.name)) if isinstance(getattr(o, f.name), tuple) else getattr(o, f.name)
                         for f in dataclasses.fields(o) if f.name not in ("out", "workers", "figures", "case_file", "name", "xlsx")}
    # The engine used, never "auto" (a rerun runs the same one); how it was chosen is the run's
    # identity (not hashed: the results do not depend on it).
    inputs["options"]["engine"] = "screen" if use_screen else "fe"
    identity["engine_requested"] = o.engine
    disc = governing_discretization(checks, models, mf_case, it_case, all_bounds) if o.discretization else []
    import pandas as pd
    a = Assessment(flowchart=fc, inputs=inputs, frequencies=frequencies, damping=design, discretization=disc,
                   bounds={k: all_bounds[k] for k in all_bounds}, checks=checks, comparison=comparison, annex_e=annex_e,
                   lm71=lm71_d, not_covered=not_covered, identity=identity, envelopes=envelopes,
                   line_categories=categories or {},
                   runs=prepared[0], interaction=pd.DataFrame(irows),
                   failed_runs=failed_rows(rows) + failed_rows(fe_rows) + failed_rows(irows))
    if out is not None:
        from ttbi.assessment.report import write_report
        a.files = write_report(a, case, out, figures=o.figures, spreadsheet=o.xlsx, runs=prepared)
    return a


def _row_free_part(case, models, o: AssessOptions, V: float, n0: float, design, vmin: float, vmax: float) -> tuple:
    """What the assessment computes from the deck and the trains alone, before the passages'
    rows: (the deck's statics (its influence lines, asked of the core once for everything
    static), LM71 × Φ's (checks, details), the Annex E estimate); the design moment's static
    envelopes warmed into the statics."""
    b = case.bridge
    statics = DeckStatics(case)
    lm71 = lm71_checks(case, V, statics)
    annex_e = annex_e_estimate(models, b.spans_m[0], n0, design["zeta_percent"], vmax, vmin) if _simple(b) else \
        dict(critical_train=None, note="Annex E applies to simply supported spans only")
    if _simple(b):
        warm_design_enhancement(case, models, statics)
    return statics, lm71, annex_e


def _static_part(case, rows, models, freqs, o: AssessOptions, V: float, n0: float, Lphi, design, row_free) -> tuple:
    """What the assessment computes from the screening's (tier 1) rows and the deck: (the
    §6.4.6.5(3) design moment, LM71 × Φ's (checks, details), the shear and moment envelopes
    (LM71 × α × Φ, the passages by eq. (6.15)) with the EN 15528 categories, the Annex E
    estimate). ``row_free()``: ``_row_free_part``'s result (the deck's statics among it)."""
    statics, lm71, annex_e = row_free()
    enhancement = design_enhancement(rows, case, n0, Lphi[0], _simple(case.bridge), models, statics=statics)
    env = assessment_envelopes(case, rows, models, [f[0] for f in freqs["nominal"]], o.line_categories, V,
                               lambda v: flowchart_of(case, v, o.edition)["dynamic_analysis_required"], statics=statics)
    return enhancement, lm71, env, annex_e


def _fe_cross_check_note(fe: dict) -> Optional[str]:
    if fe.get("status") != "ok":
        return (f"the same passage on the FE model failed (run {fe.get('run_id')}: {fe.get('error')}): no FE "
                "cross-check and no histories; listed in failed_runs")
    if fe.get("deck_acceleration_mps2") is None:
        return f"the same passage on the FE model gave no value ({fe.get('deck_acceleration_note') or 'see its run'})"
    laid = fe.get("track_laid_beyond_decks_m")
    track = "track" if laid is None else f"track laid {laid:g} m beyond the decks"
    return f"the same passage on the FE model ({track}, modal damping of the deck): {fe['deck_acceleration_mps2']:.4g} m/s²"
