"""Solution verification: the discretization error of every summary number of a case.

    df = ttbi.convergence(case, refine="dt", levels=4, ratio=2)
    df.loc["spans.0.midspan_max_abs_acceleration_mps2", ["value", "uncertainty_percent", "method"]]

``uncertainty_percent`` is the band to read, whatever the data (``method`` says which procedure
gave it, ``BAND_METHODS``; ttbi.studies.uncertainty): with four or more levels (the default) the
least-squares procedure of Eça & Hoekstra (2014) over all levels; with three, the GCI below where
the order is defined (safety factor 3 outside the asymptotic range), 3 × half the oscillation
range where it is not (Stern et al. 2001). The GCI columns stay as they were.

The case is run at ``levels`` discretizations, the case itself being the coarsest: level k has
the time step dt / r^k (``refine="dt"``), the elements per sleeper spacing of the deck and the rail
times r^k (``"mesh"``; the sleepers stay where they are), or both at once (``"both"``). From the
three finest levels every output gets Richardson's extrapolation, its observed order and Roache's
grid convergence index (GCI), following the procedure of Celik, Ghia, Roache, Freitas, Coleman and
Raad (2008), "Procedure for Estimation and Reporting of Uncertainty Due to Discretization in CFD
Applications", J. Fluids Eng. 130(7), 078001 (the procedure of ASME V&V 20-2009, section 2-4).
With h1 < h2 < h3 the fine, medium and coarse step, r21 = h2/h1, r32 = h3/h2 and φ_i the output:

    ε21 = φ2 − φ1,  ε32 = φ3 − φ2,  s = sign(ε32/ε21)
    p = |ln|ε32/ε21| + q(p)| / ln r21,  q(p) = ln((r21^p − s) / (r32^p − s))   (q = 0 for constant r)
    φ_ext = (r21^p φ1 − φ2) / (r21^p − 1)
    e_a = |(φ1 − φ2)/φ1|,  e_ext = |(φ_ext − φ1)/φ_ext|,  GCI_fine = 1.25 e_a / (r21^p − 1)

The GCI is a band around the finest value: |φ_exact − φ1| <= GCI |φ1| with about 95 % confidence
in the asymptotic range (Roache, Verification and Validation in Computational Science and
Engineering, 1998). It is used only where the three levels converge monotonically
(0 < R = ε21/ε32 < 1); otherwise the order is not defined and ``note`` says why (oscillatory
convergence, divergence, converged to round-off).

``asymptotic``: Roache's check that the levels are in the asymptotic range, GCI_23 ≈ r^p GCI_12,
is identically |φ1/φ2| (≈ 1 whatever the data) when p is the order observed from the same three
levels; it is informative only with the method's formal order p_f, where it reads
r^(p − p_f) |φ1/φ2| ≈ 1. Here ``asymptotic`` is True where the convergence is monotone and the
observed order lies within 10 % of p_f (the criterion Oberkampf & Roy, Verification and
Validation in Scientific Computing, 2010, ch. 8, use to trust the 1.25 safety factor).
Formal orders: Newmark-β in time 2 for γ = ½ (average acceleration), 1 otherwise (Hughes, The
Finite Element Method, 2000, ch. 9); Hermite cubic beam elements 4 for nodal displacements and
frequencies (Strang & Fix, An Analysis of the Finite Element Method, 1973, ch. 6: eigenvalue
errors O(h^(2(k+1−m))) with cubics, k = 3, for a fourth-order operator, m = 2); ``"both"`` the
smaller of the two. Peaks are the extremes of every step's Newmark motion, tracked by the core
whatever ``record_every`` is (ttbi.fe.peaks): no sampling error enters the study.
"""
from __future__ import annotations

import dataclasses
import fnmatch
import json
import math
import warnings
from typing import TYPE_CHECKING, Callable, Dict, List, Optional, Sequence

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

    from ttbi.fe.result import Result

from ttbi.errors import CaseError
from ttbi.fe.simulate import ResolutionWarning
from ttbi.schema import arguments, work
from ttbi.schema.case import Case, Irregularity
from ttbi.schema.validation import shown

REFINE = ("dt", "mesh", "both")
# Roache's safety factor for a three-level study (Celik et al. 2008, eq. 6).
SAFETY_FACTOR = 1.25
# |p - p_formal| <= this fraction of p_formal: in the asymptotic range (Oberkampf & Roy 2010).
ASYMPTOTIC_ORDER_TOLERANCE = 0.1
# Changes between levels below this fraction of the output's size are round-off: two runs with a
# different time step or mesh differ by ~1e-13 relative when the exact discrete answer is the
# same (different factorization order, summation order); any discretization change a study is
# meant to see is far above 1e-10. Very fine meshes carry more (condition number ~ (L/h)^4:
# ~1e-6 at 8 elements per sleeper on a 30 m deck; docs/model.md §8).
ROUND_OFF_RTOL = 1e-10
# Outputs studied by default (patterns over the flattened summary, as ttbi.sweep names them):
# the responses a design is judged on and the value of every design check.
DEFAULT_OUTPUTS = (
    "spans.*.midspan_max_deflection_m",
    "spans.*.midspan_max_abs_acceleration_mps2",
    "contact.max_force_N",
    "contact.min_force_N",
    "contact.bridge.max_force_N",
    "contact.bridge.min_force_N",
    "contact.bridge.max_unloading_ratio",
    "vehicles.max_abs_body_acceleration_mps2",
    "checks.*.value",
)
COLUMNS = ("value", "values", "extrapolated", "observed_order", "gci_percent", "asymptotic", "note",
           "formal_order", "convergence_ratio", "change_percent", "case_gci_percent", "uncertainty_percent", "method")


# ----------------------------------------------------------------------------- the arithmetic
def celik_order(phi: Sequence[float], h: Sequence[float], max_iter: int = 200, tol: float = 1e-12) -> dict:
    """Celik et al. (2008) eqs. 1-6 for three solutions ``phi`` on steps ``h`` (any order of
    levels; sorted here so that h1 is the finest). Returns p (observed order), phi_ext, e_a,
    e_ext, gci_fine (fractions, not percent), r21, r32 and R = ε21/ε32, as the paper defines them
    — including its |·| in p, which yields a positive p even for diverging data: callers judge the
    convergence from R first (``estimate``). p is NaN where the fixed-point iteration of eq. 3
    does not converge or ε21 or ε32 is zero."""
    order = np.argsort(np.asarray(h, float))
    h1, h2, h3 = (float(h[i]) for i in order)
    p1, p2, p3 = (float(phi[i]) for i in order)
    r21, r32 = h2 / h1, h3 / h2
    e21, e32 = p2 - p1, p3 - p2
    out = {"r21": r21, "r32": r32, "R": e21 / e32 if e32 != 0 else math.inf, "p": math.nan, "phi_ext": math.nan,
           "e_a": abs(e21 / p1) if p1 != 0 else math.nan, "e_ext": math.nan, "gci_fine": math.nan}
    if e21 == 0 or e32 == 0:
        return out
    s = math.copysign(1.0, e32 / e21)
    lnr = math.log(r21)
    p = abs(math.log(abs(e32 / e21))) / lnr
    for _ in range(max_iter):
        try:
            q = math.log((r21**p - s) / (r32**p - s))
        except (ValueError, ZeroDivisionError, OverflowError):
            return out
        p_new = abs(math.log(abs(e32 / e21)) + q) / lnr
        if abs(p_new - p) <= tol * max(1.0, p):
            p = p_new
            break
        p = p_new
    else:
        return out
    rp = r21**p
    if rp == 1.0:
        return out
    ext = (rp * p1 - p2) / (rp - 1.0)
    out.update(p=p, phi_ext=ext, e_ext=abs((ext - p1) / ext) if ext != 0 else math.nan,
               gci_fine=SAFETY_FACTOR * out["e_a"] / (rp - 1.0))
    return out


def estimate(values: Sequence[float], h: Sequence[float], formal_order: float) -> dict:
    """One output's row from its values per level (coarse -> fine, steps ``h``): the finest three
    levels give the order, the extrapolation and the GCI where they converge monotonically;
    otherwise the order is NaN and ``note`` says why. ``uncertainty_percent`` is the band to read
    whatever the data, ``method`` the procedure that gave it (``band``)."""
    row = _estimate_gci(values, h, formal_order)
    row.update(band(row, values, h))
    return row


# The band's procedure, by case (the ``method`` column).
BAND_METHODS = {
    "gci": "Roache's GCI, safety factor 1.25: three levels, monotone, in the asymptotic range",
    "gci_fs3": "Roache's GCI with safety factor 3: three levels, monotone, outside the asymptotic range",
    "eca_hoekstra": "least-squares fits of Eça & Hoekstra (2014) over all levels (four or more)",
    "oscillation_range": "3 × half the range of the three levels (Stern et al. 2001): their order is not defined",
    "round_off": "the levels agree to round-off",
    "zero": "0 at every level",
    "none": "no band: a value is not finite",
}


def band(row: dict, values: Sequence[float], h: Sequence[float]) -> dict:
    """{"uncertainty_percent", "method"} of one output's row (``BAND_METHODS``): Eça & Hoekstra
    (2014) over all levels when there are four or more; with three, the GCI where the order is
    defined, half the oscillation range × 3 where it is not (ttbi.studies.uncertainty)."""
    from ttbi.studies.uncertainty import eca_hoekstra, oscillation_band
    vals = [float(v) for v in values]
    note = row["note"]
    if not all(math.isfinite(v) for v in vals):
        return {"uncertainty_percent": math.nan, "method": "none"}
    if note.startswith("0 at every level"):
        return {"uncertainty_percent": 0.0, "method": "zero"}
    if note.startswith("converged to round-off"):
        return {"uncertainty_percent": row["gci_percent"], "method": "round_off"}
    scale = abs(vals[-1]) if vals[-1] != 0 else max(abs(v) for v in vals)
    if len(vals) >= 4:
        return {"uncertainty_percent": 100.0 * eca_hoekstra(vals, h)["U"] / scale, "method": "eca_hoekstra"}
    if math.isfinite(row["gci_percent"]):
        if row["asymptotic"]:
            return {"uncertainty_percent": row["gci_percent"], "method": "gci"}
        return {"uncertainty_percent": row["gci_percent"] * 3.0 / SAFETY_FACTOR, "method": "gci_fs3"}
    return {"uncertainty_percent": 100.0 * oscillation_band(vals[-3:]) / scale, "method": "oscillation_range"}


def _estimate_gci(values: Sequence[float], h: Sequence[float], formal_order: float) -> dict:
    vals = [float(v) for v in values]
    nan = math.nan
    row = {"value": vals[-1], "values": vals, "extrapolated": nan, "observed_order": nan, "gci_percent": nan,
           "asymptotic": None, "note": "", "formal_order": float(formal_order), "convergence_ratio": nan,
           "change_percent": nan, "case_gci_percent": nan}
    if not all(math.isfinite(v) for v in vals):
        row["note"] = "not finite at every level"
        return row
    p3, p2, p1 = vals[-3:]
    e21, e32 = p2 - p1, p3 - p2
    scale = max(abs(p1), abs(p2), abs(p3))
    if p1 != 0:
        row["change_percent"] = 100.0 * abs(e21 / p1)
    tiny = ROUND_OFF_RTOL * scale
    if scale == 0.0:
        row.update(extrapolated=0.0, gci_percent=0.0, note="0 at every level: nothing to converge")
        return row
    if abs(e21) <= tiny and abs(e32) <= tiny:
        spread = max(abs(e21), abs(e32)) / scale
        row.update(extrapolated=p1, gci_percent=100.0 * spread,
                   note=f"converged to round-off: the levels agree to {spread:.1e} relative, order not defined")
        return row
    if abs(e21) <= tiny:
        row.update(note=f"the two finest levels agree to round-off, the coarser one differs by "
                        f"{100 * abs(e32) / scale:.3g} %: order not defined")
        return row
    if abs(e32) <= tiny:
        row.update(note="diverging: the two coarser levels agree to round-off, the finest one differs: order not defined")
        return row
    R = e21 / e32
    row["convergence_ratio"] = R
    if R < 0:
        kind = "oscillatory convergence" if R > -1 else "oscillatory divergence"
        row["note"] = f"{kind} (R = ε21/ε32 = {R:.3g}): order not defined; the finest levels differ by {row['change_percent']:.3g} %"
        return row
    if R >= 1:
        row["note"] = f"diverging (R = ε21/ε32 = {R:.3g}: the change grows as the step is refined): order not defined"
        return row
    c = celik_order(vals[-3:], h[-3:])
    if not math.isfinite(c["p"]):
        row["note"] = "monotone, but the observed order could not be computed"
        return row
    row.update(extrapolated=c["phi_ext"], observed_order=c["p"], gci_percent=100.0 * c["gci_fine"],
               asymptotic=bool(abs(c["p"] - formal_order) <= ASYMPTOTIC_ORDER_TOLERANCE * formal_order))
    if vals[0] != 0:
        row["case_gci_percent"] = 100.0 * SAFETY_FACTOR * abs((c["phi_ext"] - vals[0]) / vals[0])
    if not row["asymptotic"]:
        row["note"] = f"observed order {c['p']:.2f} is not within 10 % of the formal order {formal_order:g}: not in the asymptotic range"
    return row


# ----------------------------------------------------------------------------- the levels
def default_levels(refine: str) -> int:
    """Levels of a study by default: 4 in dt (the Eça & Hoekstra band needs four; a dt level costs
    twice the one before), 3 when the mesh is refined (a fourth, 16 elements per sleeper from the
    seed's 2, costs ~6x the DOFs and reaches the round-off of an ill-conditioned fine mesh:
    measured 1.2e-5 on the seed's midspan deflection, docs/model.md §8)."""
    return 4 if isinstance(refine, str) and refine == "dt" else 3  # (a bad refine: _check_args names it)


def formal_order(case: Case, refine: str) -> float:
    """Formal order of accuracy of what ``refine`` refines (see the module docstring)."""
    dt_order = 2.0 if case.solver.newmark_gamma == 0.5 else 1.0
    mesh_order = 4.0
    return {"dt": dt_order, "mesh": mesh_order, "both": min(dt_order, mesh_order)}[refine]


def _check_args(case, refine, levels, ratio, outputs) -> None:
    if not isinstance(case, Case):
        raise CaseError(f"convergence(case): expected a ttbi.Case, got {type(case).__name__}")
    if not isinstance(refine, str) or refine not in REFINE:
        raise CaseError(f"convergence refine = {shown(refine)}: unknown; allowed: {', '.join(map(repr, REFINE))}")
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 3:
        raise CaseError(f"convergence levels = {levels!r}: must be an integer >= 3 (the order needs three levels)")
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not math.isfinite(ratio):
        raise CaseError(f"convergence ratio = {ratio!r}: must be a number")
    if refine == "dt":
        if ratio < 1.1:
            raise CaseError(f"convergence ratio = {ratio!r}: must be >= 1.1 (Celik et al. 2008 recommend > 1.3)")
    elif float(ratio) != int(ratio) or ratio < 2:
        raise CaseError(f"convergence ratio = {ratio!r}: must be an integer >= 2 with refine = {refine!r} "
                        "(elements per sleeper spacing are whole numbers)")
    if outputs is not None:
        try:
            names = not isinstance(outputs, str) and all(isinstance(o, str) and o for o in outputs)
        except TypeError:  # not a list at all
            names = False
        if not names:
            raise CaseError(f"convergence outputs = {shown(outputs)}: must be a list of dotted summary names or patterns, "
                            "e.g. ['spans.0.midspan_max_deflection_m', 'checks.*.value']")


def level_cases(case: Case, refine: str = "dt", levels: int = 3, ratio: float = 2) -> List[Case]:
    """The cases of a study, coarse -> fine; the first is ``case`` itself. dt / r^k keeps every
    other solver field (``record_every`` too: the recording interval refines with dt); the guard
    ``max_steps`` grows with the steps, r^k (``convergence`` keeps the case's where it suffices). The mesh: ``bridge.elements_per_sleeper`` and
    ``track.rail_elements_per_sleeper`` times r^k; sleepers, sections and everything else stay."""
    levels, ratio = arguments.plain(levels, int), arguments.plain(ratio, float)  # numpy scalars too
    _check_args(case, refine, levels, ratio, None)
    factor = math.exp(min((levels - 1) * math.log(float(ratio)), 700.0))  # ratio^(levels-1), no overflow
    work.refuse_over(f"convergence levels = {levels}, ratio = {ratio:g}", factor, "times the case's steps or elements at "
                     "the finest level", work.MAX_REFINEMENT_FACTOR, "ttbi.schema.work.MAX_REFINEMENT_FACTOR",
                     "three or four levels at ratio 2 are the usual study")
    out = []
    for k in range(levels):
        c = case
        if k and refine in ("dt", "both"):
            f = float(ratio) ** k
            s = c.solver
            c = c.replace(solver=dataclasses.replace(s, dt_s=s.dt_s / f, max_steps=int(math.ceil(s.max_steps * f))))
        if k and refine in ("mesh", "both"):
            m = int(ratio) ** k
            c = c.replace(bridge=dataclasses.replace(c.bridge, elements_per_sleeper=case.bridge.elements_per_sleeper * m),
                          track=dataclasses.replace(c.track, rail_elements_per_sleeper=case.track.rail_elements_per_sleeper * m))
        out.append(c)
    return out


def _steps(refine: str, levels: int, ratio: float) -> List[float]:
    """Relative step sizes h_k (coarse -> fine); only their ratios enter the estimate."""
    return [float(ratio) ** -k for k in range(levels)]


# ----------------------------------------------------------------------------- the study
def _numeric(flat: Dict[str, object]) -> Dict[str, float]:
    return {k: float(v) for k, v in flat.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}


def _select(names: Sequence[str], patterns: Sequence[str], strict: bool) -> List[str]:
    chosen = []
    for pat in patterns:
        hits = [n for n in names if fnmatch.fnmatchcase(n, pat)]
        if not hits and strict:
            raise CaseError(f"convergence outputs: {pat!r} matches no numeric summary output; known: {', '.join(names)}")
        chosen += [n for n in hits if n not in chosen]
    return chosen


def convergence(case: Case, *, refine: str = "dt", levels: Optional[int] = None, ratio: float = 2, outputs: Optional[Sequence[str]] = None,
                assess: Optional[Callable] = None, base: Optional["Result"] = None,
                progress: Optional[Callable[[int, int], None]] = None) -> "pd.DataFrame":
    """The discretization error of ``case``'s summary numbers (a ``pandas.DataFrame``, one row per
    output, indexed by its dotted summary name as in ``ttbi.sweep``).

    ``refine``: ``"dt"`` (time step / ``ratio`` per level), ``"mesh"`` (elements per sleeper
    spacing of deck and rail × ``ratio``), or ``"both"`` — dt and the mesh refined together, one
    study whose observed order is that of the larger error (run "dt" and "mesh" to see which
    governs). ``levels`` >= 3 (default ``default_levels(refine)``: 4 in dt, 3 in the mesh): the
    case as given is the coarsest; the three finest give the GCI, all of them the band
    ``uncertainty_percent`` when there are four or more. ``outputs``: dotted names or ``fnmatch`` patterns (default ``DEFAULT_OUTPUTS``: the
    peak responses, contact extremes and every check value). ``assess(result) -> dict``: the design
    checks of every level, kept in its summary and so studied as ``checks.<name>.value`` (as in
    ``ttbi.sweep``; pass ``ttbi.checks.evaluate``, which ``ttbi run --convergence`` does; without it
    the summaries have no checks). ``base``: the ``Result`` of ``case`` when already run
    (``ttbi run`` passes its own), so it is not run again — unless it ran the moving window
    (``attrs["window"]["used"]``): every level then steps the full model, the coarsest run again.

    Columns: ``value`` (finest level), ``values`` (per level, coarse -> fine), ``extrapolated``
    (Richardson), ``observed_order``, ``gci_percent`` (the band |exact − value| <= gci_percent/100
    · |value|, safety factor 1.25), ``asymptotic`` (observed order within 10 % of the formal one),
    ``note`` (why an order is not defined), ``formal_order``, ``convergence_ratio`` R = ε21/ε32,
    ``change_percent`` (between the two finest levels) and ``case_gci_percent`` (the same band for
    the case as given, the coarsest level: 1.25 |φ_ext − φ_case| / |φ_case|), ``uncertainty_percent``
    (the band to read: |exact − value| <= uncertainty_percent/100 · |value|, whatever the data) and
    ``method`` (the procedure that gave it: ``BAND_METHODS``). ``df.attrs`` holds
    refine, ratio, per-level dt_s and elements per sleeper, n_dof, n_steps, wall times (the finer
    levels share their one ``simulate_many`` call's time evenly) and the lockstep group size each
    level ran in. The method, its sources and the formal orders: this
    module's docstring (``help(ttbi.studies.convergence)``; docs/model.md the rest).

    Levels never share a lockstep group (that needs equal dt and mesh), so they run one by one:
    the coarsest first, whose summary validates ``outputs``, then the others in one
    ``ttbi.simulate_many`` call. Raises ``CaseError`` for bad arguments or a level the core
    refuses (e.g. a finer mesh a wheel would jump in one step), naming the level."""
    import pandas as pd

    from ttbi.fe.ensemble import simulate_many
    from ttbi.fe.simulate import recorded_sections, resolve
    from ttbi.studies.sweep import flatten
    levels, ratio = arguments.plain(levels, int), arguments.plain(ratio, float)  # numpy scalars too
    if levels is None:
        levels = default_levels(refine)
    _check_args(case, refine, levels, ratio, outputs)
    if base is not None and getattr(base, "case", None) != case:
        raise CaseError("convergence base: must be the Result of this very case (ttbi.simulate(case))")
    # Every level steps the full model (solver.window = "off"), so that the levels differ by dt
    # or mesh alone, not also by the moving window's truncation (simulate_many would step it).
    cases = [c.replace(solver=dataclasses.replace(c.solver, window="off"))
             for c in level_cases(case, refine, levels, ratio)]
    secs = recorded_sections(case)
    for c in cases:  # by construction; a level recording other sections would compare other peaks
        if recorded_sections(c) != secs:
            raise RuntimeError("convergence: the levels record different deck sections")
    for k, c in enumerate(cases[1:], start=1):  # every level checked before any run
        try:
            n_steps = resolve(c)["n_steps"]
        except CaseError as e:
            raise CaseError(f"convergence level {k} ({_describe(c, refine)}): {e}") from None
        if n_steps <= case.solver.max_steps:  # the case's own guard suffices: keep it (and the checks' cached references)
            cases[k] = c.replace(solver=dataclasses.replace(c.solver, max_steps=case.solver.max_steps))
    if base is not None and base.attrs["window"]["used"]:
        base = None  # the finer levels step the full model: the coarsest must too
    results = [base] if base is not None else simulate_many([cases[0]], progress=progress)
    summarize = lambda r: _numeric(flatten(r.summary(checks=None if assess is None else assess(r))))
    flat0 = summarize(results[0])
    names = _select(list(flat0), DEFAULT_OUTPUTS if outputs is None else list(outputs), strict=outputs is not None)
    cases[1:] = [_same_profile(c, results[0]) for c in cases[1:]]
    with warnings.catch_warnings():
        # A finer level resolves the contact better than the case itself; a ResolutionWarning there
        # would only come from the profile now being "samples" (whose check assumes kinks at v/dx).
        warnings.simplefilter("ignore", ResolutionWarning)
        results += simulate_many(cases[1:], progress=progress)
    for k, r in enumerate(results[1:], start=1):
        if not (np.array_equal(r.profile_x_m, results[0].profile_x_m) and np.array_equal(r.profile_r_m, results[0].profile_r_m)):
            raise RuntimeError(f"convergence level {k}: the irregularity profile differs from the case's; the levels "
                               "would not solve the same problem")
    flats = [flat0] + [summarize(r) for r in results[1:]]
    h = _steps(refine, levels, ratio)
    p_f = formal_order(case, refine)
    rows = {}
    for name in names:
        vals = [f.get(name, math.nan) for f in flats]
        rows[name] = estimate(vals, h, p_f)
    df = pd.DataFrame.from_dict(rows, orient="index", columns=list(COLUMNS))
    df.index.name = "output"
    df["asymptotic"] = df["asymptotic"].astype("boolean")
    df.attrs.update(refine=refine, levels=levels, ratio=float(ratio),
                    dt_s=[c.solver.dt_s for c in cases],
                    deck_elements_per_sleeper=[c.bridge.elements_per_sleeper for c in cases],
                    rail_elements_per_sleeper=[c.track.rail_elements_per_sleeper for c in cases],
                    n_dof=[r.n_dof for r in results], n_steps=[r.n_steps for r in results],
                    wall_time_s=[float(r.wall_time_s) for r in results],
                    ensemble_size=[int(r.info.get("ensemble_size", 1)) for r in results])
    return df


def _same_profile(c: Case, coarse) -> Case:
    """``c`` running over the coarsest level's irregularity samples. A generated profile starts at
    the wheels' travel start, which the core puts one step's travel v dt before the rear axle's
    start (measured): regenerated at another dt, the profile would shift by v Δdt (11 mm at 80 km/h
    from 1 to 0.5 ms) and the levels would not see the same track. The coarsest level's travel
    covers the finer ones'; linear, pchip or cubic interpolation of the same samples is the same."""
    if coarse.profile_x_m.size == 0:
        return c
    irr = Irregularity(type="samples", x_m=tuple(coarse.profile_x_m.tolist()), r_m=tuple(coarse.profile_r_m.tolist()),
                       interpolation=c.irregularity.interpolation)
    return c.replace(irregularity=irr)


def study_for_run(case: Case, result, refine: str, quiet: bool = False, assess: Optional[Callable] = None):
    """``ttbi run --convergence``: the study of ``case`` at its defaults (``default_levels``: 4 in dt, 3 in the mesh; ratio 2), the
    run's own ``result`` being the coarsest level, checks by ``assess``; progress on stderr unless
    ``quiet``."""
    import sys
    progress = None
    if not quiet:
        progress = lambda done, total: print(f"\rttbi run: convergence levels, step {done}/{total}", end="", file=sys.stderr, flush=True)
    try:
        return convergence(case, refine=refine, assess=assess, base=result, progress=progress)
    finally:
        if progress is not None:
            print(file=sys.stderr)


def _describe(c: Case, refine: str) -> str:
    parts = []
    if refine in ("dt", "both"):
        parts.append(f"solver.dt_s = {c.solver.dt_s:g}")
    if refine in ("mesh", "both"):
        parts.append(f"bridge.elements_per_sleeper = {c.bridge.elements_per_sleeper}, "
                     f"track.rail_elements_per_sleeper = {c.track.rail_elements_per_sleeper}")
    return ", ".join(parts)


# ----------------------------------------------------------------------------- files and text
def to_csv_bytes(df) -> bytes:
    """The study as CSV: one row per output, ``values`` as a JSON list (coarse -> fine)."""
    t = df.copy()
    t["values"] = [json.dumps(v) for v in t["values"]]
    return t.to_csv().encode("utf-8")


def write_csv(df, path) -> str:
    """Write the study to ``path`` atomically (``ttbi run --convergence`` writes convergence.csv)."""
    import os

    from ttbi.files.atomic import atomic_write_bytes
    path = os.fspath(path)
    atomic_write_bytes(path, to_csv_bytes(df))
    return path


def text_table(df) -> str:
    """The study as fixed-width text for the terminal."""
    a = df.attrs
    if a.get("refine") in ("dt", "both"):
        head = "dt " + " / ".join(f"{dt * 1e3:g}" for dt in a["dt_s"]) + " ms"
    else:
        head = ""
    if a.get("refine") in ("mesh", "both"):
        head += ("; " if head else "") + "elements per sleeper " + " / ".join(map(str, a["deck_elements_per_sleeper"]))
    lines = [f"convergence ({a.get('refine')}: {head}; U: the band to read, by the method named; GCI safety factor {SAFETY_FACTOR}):"]
    rows = [("output", "finest", "U %", "method", "extrapolated", "order", "GCI %", "case GCI %", "asympt.", "")]
    g = lambda v, f: "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f.format(v)
    for name, r in df.iterrows():
        asym = "-" if pd_isna(r["asymptotic"]) else ("yes" if r["asymptotic"] else "no")
        rows.append((name, g(r["value"], "{:.6g}"), g(r.get("uncertainty_percent"), "{:.2g}"), str(r.get("method", "-")),
                     g(r["extrapolated"], "{:.6g}"), g(r["observed_order"], "{:.2f}"),
                     g(r["gci_percent"], "{:.2g}"), g(r["case_gci_percent"], "{:.2g}"), asym, r["note"]))
    w = [max(len(x[i]) for x in rows) for i in range(9)]
    for x in rows:
        lines.append("  " + "  ".join([x[0].ljust(w[0])] + [c.rjust(w[i + 1]) for i, c in enumerate(x[1:9])]
                                      + ([x[9]] if x[9] else [])).rstrip())
    return "\n".join(lines)


def pd_isna(v) -> bool:
    import pandas as pd
    return bool(pd.isna(v))
