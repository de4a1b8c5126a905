"""Why two engines disagree on the governing deck-acceleration passage, with the numbers.

The screening engine (modal moving forces on the deck beam, the track's mass smeared on it) and
the FE model (rails, sleepers, ballast springs and masses on the deck, the deck damped modally)
run the same governing passage (train, speed, mass bound). Where their peaks differ by more than
``THRESHOLD``, the report splits the difference, every part computed:

* frequency content: the resonating mode j and order i (v = f_j d / i closest to the governing
  speed), f_j of each model (the screening's loaded deck, the FE model's coupled track–deck
  eigenvalue nearest to it); the FE passage runs at the screening's speed, so it is detuned from
  its own resonance by f_FE / f_screen. The screening's own response curve (its runs of that
  train and bound) read at the equally detuned speed v · f_screen / f_FE gives the part of the
  difference that the frequency shift explains;
* damping: the ζ each engine gives the modes that count (equal by construction: then no part);
* the modes above the resonating one (frequency content): the screening's peak holds every mode
  up to the cut-off; the same passage screened at the detuned speed with the cut-off between the
  resonating mode and the next gives the resonating modes alone. The higher modes are excited at
  the short wavelengths v / f_n, which the FE model's track passes to the deck only in part
  (``spreading_transfer`` at each): that part of the difference is the track filtering them;
* the rest: FE against the screening's resonating modes alone at the detuned speed — what the
  parts above leave (the track's own modes and masses on springs, the time step, the sections).

Measured on the seed (HSLM-A1, 204.2 km/h, lower mass; controlled runs switching one factor at a
time, docs/checks.md): the FE model without its track (its mass on the deck, moving forces on the
deck beam) reads the screening's value within +0.6 %; with the track, modes 1 alone read as the
screening's mode 1 alone; the track passes 2.5 % of mode 3's excitation (λ = 1.98 m).
"""
from __future__ import annotations

import functools
import html
from typing import Optional

import numpy as np

from ttbi.assessment.display import num

THRESHOLD = 0.05  # |FE / screening − 1| above which the report explains the difference


def _curve(a, train, bound, col="deck_acceleration_mps2"):
    df = a.runs
    if df is None or len(df) == 0 or col not in df:
        return None, None
    d = df[(df["train"] == train) & (df["bound"] == bound) & (df["status"] == "ok") & df[col].notna()].sort_values("speed_kmh")
    if len(d) < 2:
        return None, None
    return d["speed_kmh"].to_numpy(float), d[col].to_numpy(float)


def coupled_deck_mode(case, target_hz: float, k: int = 2, deck_share: float = 0.3) -> Optional[dict]:
    """The FE model's (track and deck, ``system="coupled"``) deck mode near ``target_hz`` (the
    screening's loaded-deck frequency): of the ``k`` eigenpairs nearest to it (shift-invert at
    (2π f)²), the nearest whose deck DOFs hold at least ``deck_share`` of the mode's kinetic
    energy (diagonal mass): a deck mode, not one of the track's own. Returns its frequency and the
    damping ratio the track's own dashpots (pads, ballast, sub-ballast, rail) give it,
    φᵀCφ / (2 ω φᵀMφ) with C of the case with an undamped deck. None where ARPACK does not
    converge in ``MAX_ITER`` (the track's clusters of equal sleeper modes)."""
    import dataclasses
    import math

    from scipy.sparse.linalg import ArpackNoConvergence, eigsh

    from ttbi.fe.modes import _as_sparse, model_of
    bare = case.replace(bridge=dataclasses.replace(case.bridge, damping_ratio=0.0))
    raw = model_of(bare).matrices("coupled")
    M, K, C = (_as_sparse(raw[n]) for n in ("M", "K", "C"))
    kind = [str(x) for x in raw["dof_kind"]]
    deck = np.array(["deck" in x and not any(r in x.lower() for r in ("rot", "theta", "slope")) for x in kind])
    m = M.diagonal()
    try:
        vals, vecs = eigsh(K, k=min(k, K.shape[0] - 2), M=M, sigma=(2 * math.pi * target_hz) ** 2 * 0.999, which="LM",
                           v0=np.ones(K.shape[0]), tol=1e-9, maxiter=MAX_ITER)
    except ArpackNoConvergence:
        return None
    fs = np.sqrt(np.clip(vals, 0.0, None)) / (2 * math.pi)
    share = [(m[deck] * vecs[deck, i] ** 2).sum() / max((m * vecs[:, i] ** 2).sum(), 1e-300) for i in range(len(fs))]
    cand = [i for i in range(len(fs)) if share[i] >= deck_share] or list(range(len(fs)))
    i = min(cand, key=lambda j: abs(fs[j] - target_hz))
    phi = vecs[:, i]
    zeta = float(phi @ (C @ phi)) / (2 * 2 * math.pi * fs[i] * float(phi @ (M @ phi)))
    return dict(f_Hz=float(fs[i]), track_zeta=zeta)


MAX_ITER = 1000


def spreading_transfer(case, x0_m: float, wavelength_m: float) -> Optional[dict]:
    """How the FE model's track hands one axle to the deck: a unit downward force on the rail
    above ``x0_m`` on the static coupled model (``system="coupled"``); the deck's displacement u_d
    then carries the nodal loads f = K_deck u_d of the bare deck's own stiffness
    (``system="bridge"``, the same deck DOFs): the track's load on the deck. Returns the part of a
    load pattern of period ``wavelength_m`` (the train's regular spacing) that reaches the deck,
    |Σ f_i e^{2πi (x_i − x0)/λ}| / |Σ f_i| (1 for a point force on the deck, as the screening has
    it), the width (m) over which the middle 90 % of the load arrives, and the share of the axle
    the deck carries (the rest goes along the rails to the embankment)."""
    loads = _track_loads_on_deck(case, float(x0_m))
    if loads is None:
        return None
    q, xs, total = loads
    transfer = abs(np.sum(q * np.exp(2j * np.pi * (xs - x0_m) / wavelength_m))) / abs(total)
    o = np.argsort(xs)
    c = np.cumsum(q[o]) / total
    width = float(np.interp(0.95, c, xs[o]) - np.interp(0.05, c, xs[o]))
    return dict(transfer=float(transfer), width_m=width, share_on_deck=float(-total))


@functools.lru_cache(maxsize=4)  # (the report asks it of one case and axle at several wavelengths)
def _track_loads_on_deck(case, x0_m: float):
    """``spreading_transfer``'s static solution: (the nodal loads f (N) the deck's own stiffness
    gives its deflection under a unit downward force on the rail above ``x0_m``, their x (m),
    their sum), or None (no rail, deck DOFs not found, no load on the deck)."""
    from scipy.sparse.linalg import spsolve

    from ttbi.fe.modes import model_of, system_matrices
    model = model_of(case)  # (one build for both systems)
    _, K, x, kind = system_matrices(case, "coupled", model)
    _, Kb, xb, kb = system_matrices(case, "bridge", model)
    kind, kb = np.asarray(kind), np.asarray(kb)
    rail = np.flatnonzero(kind == "rail_w")
    if not len(rail):
        return None
    where = {(k, round(float(xi), 6)): i for i, (k, xi) in enumerate(zip(kind, x))}
    idx = [where.get((k, round(float(xi), 6))) for k, xi in zip(kb, xb)]
    if any(i is None for i in idx):
        return None
    f = np.zeros(K.shape[0])
    f[rail[np.argmin(np.abs(x[rail] - x0_m))]] = -1.0
    u = spsolve(K.tocsc(), f)
    q = Kb.tocsr() @ u[np.asarray(idx)]
    w = np.array([k.endswith("_w") for k in kb])
    q, xs = q[w], xb[w]
    total = q.sum()
    if total == 0:
        return None
    q.setflags(write=False)
    xs.setflags(write=False)
    return q, xs, total


def sections_part(a, case, g) -> Optional[dict]:
    """Where the screening finds the governing peak (its sections 0.5 m apart) and what it reads
    at the FE tier's recorded sections only (one deck: sections a quarter span apart, the quarter
    points and midspan as the FE tier records them): the same passage screened twice."""
    import dataclasses

    from ttbi.assessment.inputs import load_models, with_ballast_factor
    from ttbi.assessment.tiers import SCREEN_STEPS_PER_PERIOD
    from ttbi.modal.screening import screen
    b = case.bridge
    if len(b.spans_m) != 1 or not g.get("cutoff_Hz"):
        return None
    opts = a.inputs.get("options") or {}
    models = load_models(case, opts.get("real_trains"))
    if g["train"] not in models:
        return None
    mf = case.replace(bridge=dataclasses.replace(b, damping_ratio=a.damping["moving_forces_percent"] / 100))
    c = with_ballast_factor(mf, a.bounds.get(g["bound"], {}).get("factor", 1.0))
    tr = {g["train"]: models[g["train"]]["train"]}
    fc, v = float(g["cutoff_Hz"]), [float(g["speed_kmh"])]
    fine = screen(c, tr, v, cutoff_hz=fc, steps_per_period=SCREEN_STEPS_PER_PERIOD).iloc[0]
    coarse = screen(c, tr, v, section_spacing_m=b.spans_m[0] / 4, cutoff_hz=fc, steps_per_period=SCREEN_STEPS_PER_PERIOD).iloc[0]
    return dict(x_peak_m=float(fine["max_acceleration_x_m"]), value=float(fine["max_acceleration_mps2"]),
                at_fe_sections=float(coarse["max_acceleration_mps2"]), fe_sections_m=list(a.inputs.get("acceleration_sections_m") or []))


def governing_span(case, g) -> int:
    """The span (0-based) of the governing passage's section (``g["section_m"]``, m from the
    first deck's start; span 0 without one)."""
    x = g.get("section_m")
    if x is None:
        return 0
    from ttbi.fe.deck import deck
    return deck(case).span_at(float(x))


def mode_content(a, case, g, j: int, speed_kmh: float, span: int = 0) -> Optional[dict]:
    """The governing passage screened at ``speed_kmh`` twice: with every mode up to the check's
    cut-off (``full``) and with the cut-off between the resonating mode j (0-based) of span
    ``span``'s deck and the next (``low``: modes 1 … j+1 alone), each the largest over span
    ``span``'s sections (the governing passage's span, ``governing_span``); and, for every mode
    above j up to the cut-off, its frequency, the wavelength v / f of its excitation and the part
    of a load pattern of that wavelength the FE model's track passes to the deck at that span's
    midpoint (``spreading_transfer``). None without a cut-off, the train's load model or a mode
    above j within the cut-off."""
    import dataclasses

    from ttbi.assessment.inputs import load_models, with_ballast_factor
    from ttbi.assessment.tiers import SCREEN_STEPS_PER_PERIOD
    from ttbi.modal.screening import screen
    fc = g.get("cutoff_Hz")
    fs = [float(f) for f in a.frequencies["loaded_Hz"][g["bound"]][span]]
    if not fc or j + 1 >= len(fs) or fs[j + 1] > float(fc):
        return None
    models = load_models(case, (a.inputs.get("options") or {}).get("real_trains"))
    if g["train"] not in models:
        return None
    factor = a.bounds.get(g["bound"], {}).get("factor", 1.0)
    mf = case.replace(bridge=dataclasses.replace(case.bridge, damping_ratio=a.damping["moving_forces_percent"] / 100))
    c = with_ballast_factor(mf, factor)
    tr = {g["train"]: models[g["train"]]["train"]}

    def peak(cut):
        d = screen(c, tr, [float(speed_kmh)], cutoff_hz=cut, steps_per_period=SCREEN_STEPS_PER_PERIOD)
        return float(d.loc[d["span"] == span, "max_acceleration_mps2"].max())
    v = float(speed_kmh) / 3.6
    x0 = float(case.bridge.span_starts_m[span] + case.bridge.spans_m[span] / 2)
    track = with_ballast_factor(case, factor)
    higher = []
    for n in range(j + 1, len(fs)):
        if fs[n] > float(fc):
            break
        sp = spreading_transfer(track, x0, v / fs[n])
        higher.append(dict(mode=n + 1, f_Hz=fs[n], wavelength_m=v / fs[n], transfer=None if sp is None else sp["transfer"]))
    return dict(speed_kmh=float(speed_kmh), cutoff_Hz=float(fc), low_cutoff_Hz=0.5 * (fs[j] + fs[j + 1]),
                full=peak(float(fc)), low=peak(0.5 * (fs[j] + fs[j + 1])), higher=higher)


def explain(a, case) -> Optional[dict]:
    """The parts of the engines' difference on the governing deck-acceleration passage (None
    when there is no FE re-run or they agree within ``THRESHOLD``)."""
    g = a.checks.get("deck_acceleration", {})
    vs, fe = g.get("value"), g.get("fe_model_value")
    if g.get("engine") != "screen" or not vs or fe is None or g.get("train") is None:
        return None
    diff = fe / vs - 1.0
    if abs(diff) <= THRESHOLD:
        return None
    from ttbi.assessment.inputs import with_ballast_factor
    train, bound, v = g["train"], g["bound"], float(g["speed_kmh"])
    s = governing_span(case, g)  # (its deck's modes, its midpoint)
    f_s = list(a.frequencies["loaded_Hz"][bound][s][:3])
    spacing = (a.inputs["load_models"][train].get("spacings_m") or [None])[0]
    factor = a.bounds.get(bound, {}).get("factor", 1.0)
    j, i = 0, 1
    if spacing:
        j, i = min(((jj, ii) for jj in range(len(f_s)) for ii in range(1, 6)),
                   key=lambda p: (round(abs(3.6 * f_s[p[0]] * spacing / p[1] - v), 1), p[0]))  # ties: the lowest mode
    mode = coupled_deck_mode(with_ballast_factor(case, factor), f_s[j])
    f_fe_j = None if mode is None else mode["f_Hz"]
    ratio = 1.0 if f_fe_j is None else f_fe_j / f_s[j]
    sv, sa = _curve(a, train, bound)
    detuned = v / ratio
    at = None if f_fe_j is None or sv is None or not (sv[0] <= detuned <= sv[-1]) else float(np.interp(detuned, sv, sa))
    dm = a.damping
    out = dict(train=train, bound=bound, speed_kmh=v, screening=vs, fe=fe, difference=diff, mode=j + 1, order=i,
               spacing_m=spacing, f_screening_Hz=f_s[j], f_fe_Hz=f_fe_j, frequency_ratio=None if f_fe_j is None else ratio, detuned_speed_kmh=detuned,
               screening_at_detuned=at, damping_percent=dm.get("moving_forces_percent"), fe_damping=dm.get("fe_deck_damping"),
               track_damping_percent=None if mode is None else 100 * mode["track_zeta"])
    mc = None if f_fe_j is None else mode_content(a, case, g, j, detuned, s)
    if mc is not None:  # the screening at the detuned speed run directly (not read off its curve)
        at = out["screening_at_detuned"] = mc["full"]
        out["modes"] = mc
        out["higher_modes_part"] = mc["low"] / mc["full"] - 1.0
    if at is not None:
        out["frequency_part"] = at / vs - 1.0
        out["rest"] = fe / (mc["low"] if mc is not None else at) - 1.0
    if spacing:
        x0 = float(case.bridge.span_starts_m[s] + case.bridge.spans_m[s] / 2)
        out["spreading"] = spreading_transfer(with_ballast_factor(case, factor), x0, spacing)
    out["sections"] = sections_part(a, case, g)
    dt, fc = a.inputs.get("dt_s"), g.get("pass_band_Hz") or g.get("cutoff_Hz")
    if dt and fc:
        out["samples_per_cutoff_period"] = 1.0 / (dt * fc)
    if spacing and f_fe_j is not None:
        out["resonance_screening_kmh"] = 3.6 * f_s[j] * spacing / i
        out["resonance_fe_kmh"] = 3.6 * f_fe_j * spacing / i
    return out


def pct(x) -> str:
    return f"{num(100 * x, 3)} %"


def engines_html(a, case) -> str:
    """The paragraph of the report (section 4) that explains the difference, or ""."""
    try:
        e = explain(a, case)
    except Exception as err:  # the explanation never stops a report; say what failed
        return f"<p>The two engines' difference could not be split: {html.escape(type(err).__name__)}: {html.escape(str(err))}</p>"
    if e is None:
        return ""
    a.checks["deck_acceleration"]["engines"] = e  # report.json keeps the numbers (set before the digest is taken)
    fe_f = ("could not be found (the eigen-solver did not converge among the track's own modes)" if e["f_fe_Hz"] is None
            else f"{num(e['f_fe_Hz'])} Hz on the FE model with the track's stiffness (ratio {num(e['frequency_ratio'])})")
    items = [f"<li><b>frequency content</b>: mode {e['mode']} resonates (order i = {e['order']}, regular spacing "
             f"d = {num(e['spacing_m'])} m): f{e['mode']} = {num(e['f_screening_Hz'])} Hz on the screening's deck "
             f"with its track mass, {fe_f}"
             + (f"; resonance speeds {num(e['resonance_screening_kmh'])} and {num(e['resonance_fe_kmh'])} km/h"
                if e.get("resonance_screening_kmh") else "")
             + ". The FE passage runs at the screening's speed, detuned from its own resonance"
             + (f"; the screening at the equally detuned speed {num(e['detuned_speed_kmh'])} km/h reads "
                f"{num(e['screening_at_detuned'])} m/s² ({pct(e['frequency_part'])} of its peak): that part of the "
                f"difference is the frequency shift" if e.get("screening_at_detuned") is not None else
                " (the screening has no run at the detuned speed to size it)") + ".</li>",
             f"<li><b>damping</b>: ζ = {num(e['damping_percent'])} % on every mode in the screening; the FE model's deck "
             f"damping: {html.escape(str(e['fe_damping']))}, the same ζ"
             + (f"; the FE model's track (pads, ballast, sub-ballast) adds ζ = {num(e['track_damping_percent'])} % to "
                f"mode {e['mode']}, which the screening does not have (at resonance the response goes about as 1/ζ: "
                f"{pct(e['damping_percent'] / (e['damping_percent'] + e['track_damping_percent']) - 1)})"
                if e.get("track_damping_percent") else "") + ".</li>"]
    mc = e.get("modes")
    modes = f"mode {e['mode']}" if e["mode"] == 1 else f"modes 1 … {e['mode']}"
    if mc:
        tr = ", ".join(f"mode {h['mode']} ({num(h['f_Hz'])} Hz, λ = {num(h['wavelength_m'])} m) "
                       + ("—" if h["transfer"] is None else pct(h["transfer"])) for h in mc["higher"])
        items.append(f"<li><b>the modes above mode {e['mode']}</b> (frequency content): at {num(mc['speed_kmh'])} km/h the "
                     f"screening reads {num(mc['full'])} m/s² with every mode up to {num(mc['cutoff_Hz'])} Hz and "
                     f"{num(mc['low'])} m/s² with {modes} alone (cut-off {num(mc['low_cutoff_Hz'])} Hz): the higher "
                     f"modes add {pct(mc['full'] / mc['low'] - 1)} to its peak. They are excited at the wavelength v / f, which "
                     f"the FE model's track passes to the deck only in part ({tr}; the screening's forces act on the deck "
                     f"whole): that part of the difference, {pct(e['higher_modes_part'])}, is the track filtering the "
                     "higher modes.</li>")
    sp = e.get("spreading")
    if sp:
        items.append(f"<li><b>track load spreading</b> (the FE model only): one axle on the rail reaches the deck spread over "
                     f"{num(sp['width_m'])} m (90 % of its force); of a load pattern repeating every d = {num(e['spacing_m'])} m "
                     f"(the train's regular spacing) {pct(sp['transfer'])} reaches the deck, against 100 % for the "
                     "screening's point forces on the deck.</li>")
    se = e.get("sections")
    if se:
        items.append(f"<li><b>sections read</b>: the screening reads the deck every 0.5 m and finds the peak at x = "
                     f"{num(se['x_peak_m'])} m; the FE tier reads its recorded sections "
                     f"({', '.join(num(x) for x in se['fe_sections_m'])} m), where the screening itself reads "
                     f"{num(se['at_fe_sections'])} m/s² ({pct(se['at_fe_sections'] / se['value'] - 1)}).</li>")
    n = e.get("samples_per_cutoff_period")
    if n is not None and n < 20:
        items.append(f"<li><b>time step</b>: the FE passage samples the pass band's period {num(n)} times (dt = "
                     f"{num(1e3 * a.inputs['dt_s'])} ms); fewer than 20 reads the FE acceleration low.</li>")
    if e.get("rest") is not None:
        against = (f"the screening's {modes} alone at the detuned speed" if mc else
                   "the screening's value at the detuned speed")
        items.append(f"<li><b>the rest, {pct(e['rest'])}</b> of {against}: what the parts above leave — the load spreading "
                     "and the track's damping, the track's own modes and masses on springs"
                     + (", the time step" if n is not None and n < 20 else "") + " and the sections read.</li>")
    return (f"<p><b>The two engines differ on the governing passage</b> ({html.escape(e['train'])} at "
            f"{num(e['speed_kmh'])} km/h, {html.escape(e['bound'])} mass): {num(e['screening'])} m/s² by moving forces "
            f"(modal screening) against {num(e['fe'])} m/s² on the FE model with the track, {pct(e['difference'])}. "
            f"The check reads the screening's value. Where it comes from:</p><ul>{''.join(items)}</ul>")
