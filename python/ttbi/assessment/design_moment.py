"""EN 1991-2 §6.4.6.5(3): the design moment of the HSLM / real-train passages against Φ × LM71,
which of the two governs the design of a simply supported span.

As the clause writes it (EN 1991-2:2003 §6.4.6.5(3)), the more unfavourable of

    (1 + φ′dyn + φ″/2) × (HSLM or RT)        eq. (6.15)
    Φ × (LM71 "+" SW/0)                      eq. (6.16)

φ′dyn from the dynamic analysis (max y_dyn / max y_stat − 1), φ″ of Annex C (C.4), Φ of §6.4.5.2
(Φ2 or Φ3 by the maintenance, §6.4.5.2(3); SW/0 only for continuous decks, which this comparison
does not cover). "HSLM or RT" and "LM71" are the static effects of the same kind at the same
place: here both are **envelopes** over the span's sections (the largest sagging moment at any
section, each load at its own worst position), by statics on the core's deck
(``lm71.DeckStatics.moment_line``, exact for a uniform deck). Until this version the left side
was 1 + φ′dyn + φ″ with Φ3 (φ″/2 only with Φ2) and compared the passages' largest moment at any
section with LM71 at midspan (5 m HSLM-B: 239.1 against 212.5 kN m at midspan)."""
from __future__ import annotations

import functools
from typing import Dict, Optional

import numpy as np

from ttbi.codes import en1991
from ttbi.evaluation.catalogue import unit

SOURCE = ("EN 1991-2:2003 §6.4.6.5(3): the more unfavourable of (1 + φ′dyn + φ″/2) × (HSLM or RT), eq. (6.15), "
          "and Φ × (LM71 \"+\" SW/0), eq. (6.16); φ″ of Annex C (C.4); Φ of §6.4.5.2 (checks.lm71_dynamic_factor)")


def _span_nodes(st, case, span: int = 0):
    b = case.bridge
    x0, L = b.span_starts_m[span], b.spans_m[span]
    xs = st.nodes[0] if not b.continuous and len(b.spans_m) == 1 else np.concatenate(st.nodes)
    return [float(x) for x in xs if x0 + 1e-9 < x < x0 + L - 1e-9]


def lm71_midspan_moment(case) -> dict:
    """LM71 (§6.3.2, α = 1) at its worst position for the sagging moment at the deck node nearest
    the first span's midspan: ``{"moment_Nm", "section_m", "axles_m"}``. The moment's influence
    line of the core's deck (``DeckStatics.moment_line``), the axle group searched over every
    position and the UDL on the unfavourable parts (``lm71.lm71_worst``): any span length (below
    6.4 m the axles alone or partly off the deck), continuous decks included."""
    from ttbi.assessment.lm71 import DeckStatics, lm71_worst
    st = DeckStatics(case)
    b = case.bridge
    x, line = st.moment_line(0, b.span_starts_m[0] + b.spans_m[0] / 2)
    w = lm71_worst(line, 1.0)
    return dict(moment_Nm=w["effect"], section_m=x, axles_m=w["axles_m"])


def lm71_moment_envelope(case, statics=None) -> dict:
    """The largest sagging moment of LM71 (α = 1) over the first span's deck nodes, each at its
    worst position: ``{"moment_Nm", "section_m", "axles_m"}``. The nodes near the largest of a
    coarse pass (every fourth node) are all evaluated (the envelope is smooth and single-peaked
    on a simple span)."""
    from ttbi.assessment.lm71 import DeckStatics
    st = statics or DeckStatics(case)
    return st.remembered(("lm71_moment_envelope",), lambda: _lm71_moment_envelope(case, st))


def _lm71_moment_envelope(case, st) -> dict:
    from ttbi.assessment.lm71 import lm71_worst
    xs = _span_nodes(st, case)
    ev: Dict[float, dict] = {}

    def at(x):
        if x not in ev:
            _, line = st.moment_line(0, x)
            ev[x] = lm71_worst(line, 1.0)
        return ev[x]["effect"]
    coarse = list(range(0, len(xs), 4)) + [len(xs) - 1]
    k = max(coarse, key=lambda i: at(xs[i]))
    for i in range(max(0, k - 4), min(len(xs), k + 5)):
        at(xs[i])
    x = max(ev, key=lambda s: ev[s]["effect"])
    return dict(moment_Nm=ev[x]["effect"], section_m=x, axles_m=ev[x]["axles_m"])


def train_moment_envelope(case, offsets_m, loads_N, statics=None) -> dict:
    """The largest static sagging moment of a train of point loads (offsets behind its first axle,
    loads N) over the first span's deck nodes: ``{"moment_Nm", "section_m", "first_axle_m"}``.
    On a simple span the moment's influence line is piecewise linear with its kinks at the
    section and the supports, so the largest effect at a section has an axle at one of them: every
    such placement is evaluated (exact). The sections' lines are read together (``_moments``:
    the same arithmetic as each line's own, so the same numbers)."""
    from ttbi.assessment.lm71 import DeckStatics
    st = statics or DeckStatics(case)
    o = np.asarray(offsets_m, float)
    p = np.asarray(loads_N, float)
    return st.remembered(("train_moment_envelope", o.tobytes(), p.tobytes()), lambda: _train_moment_envelope(case, o, p, st))


def _train_moment_envelope(case, o, p, st) -> dict:
    b = case.bridge
    x0, L = b.span_starts_m[0], b.spans_m[0]
    best: tuple = (-np.inf, None, None)
    xs = _span_nodes(st, case)
    # Sections a chunk at a time: at most ~250 000 (placement, axle) values per array (2 MB; a
    # dozen such temporaries), whatever the train's length and the deck's mesh.
    per = max(1, int(250_000 // max(1, 3 * len(o) * len(o))))
    for k0 in range(0, len(xs), per):
        lines = [st.moment_line(0, x) for x in xs[k0:k0 + per]]
        secs = np.array([sec for sec, _ in lines])
        # first axle positions putting an axle at the section or at a support
        a = np.concatenate([secs[:, None] + o, np.broadcast_to(x0 + o, (len(secs), len(o))),
                            np.broadcast_to(x0 + L + o, (len(secs), len(o)))], axis=1)
        e = (p * _moments([ln for _, ln in lines], a[:, :, None] - o)).sum(axis=2)
        for j, (sec, _) in enumerate(lines):  # the first section of the largest, as one after the other
            k = int(np.argmax(e[j]))
            if e[j, k] > best[0]:
                best = (float(e[j, k]), sec, float(a[j, k]))
    return dict(moment_Nm=best[0], section_m=best[1], first_axle_m=best[2])


def _moments(lines, xi):
    """``lines[j](xi[j])`` for influence lines on one mesh (``lm71.InfluenceLine.__call__``'s
    arithmetic, every line at once)."""
    ln0 = lines[0]
    if any(ln.x0 is not ln0.x0 and not np.array_equal(ln.x0, ln0.x0) for ln in lines):
        return np.stack([ln(x) for ln, x in zip(lines, xi)])
    # Only the positions on the deck are located and evaluated (most of a long train's axles are
    # off a short span): each the same arithmetic as ``_locate`` and the cubic, the rest 0.
    xi = np.asarray(xi, float)
    on = (xi >= ln0.lo) & (xi <= ln0.hi)
    xs = xi[on]
    e, t, _ = ln0._locate(xs)
    line = np.broadcast_to(np.arange(len(lines)).reshape((-1,) + (1,) * (xi.ndim - 1)), xi.shape)[on]
    at = e + len(ln0.x0) * line  # (line, element), flat
    c0, c1, c2, c3 = (np.concatenate([ln.coef[:, i] for ln in lines])[at] for i in range(4))
    out = np.zeros(xi.shape)
    out[on] = c0 + t * (c1 + t * (c2 + t * c3))
    return out


@functools.lru_cache(maxsize=64)  # (the design moment and the envelopes ask for the same trains)
def _train_axles(train):
    from ttbi.fe.modes import train_facts  # (the core's train facts: no model built)
    r = train_facts(train)
    return np.asarray(r["wheel_offset_m"], float), np.asarray(r["wheel_static_load_N"], float)


def warm_design_enhancement(case, models: Dict[str, dict], statics) -> None:
    """The static moment envelopes ``design_enhancement`` reads (every model's train, LM71),
    into ``statics`` ahead of the rows that select among them (their values do not depend on
    the rows)."""
    if not models:
        return
    for m in models.values():
        offsets, loads = _train_axles(m["train"])
        train_moment_envelope(case, offsets, loads, statics=statics)
    lm71_moment_envelope(case, statics=statics)


def design_enhancement(rows, case, n0, Lphi, simple, models: Optional[Dict[str, dict]] = None, statics=None) -> dict:
    """§6.4.6.5(3) as written (module docstring): the largest (1 + φ′dyn + φ″/2) × M_static over the
    passages, M_static the static moment envelope of the passage's train (``models[train]["train"]``,
    its axles as moving forces) on the span, against Φ × M_LM71, the LM71 envelope on the same
    span; which governs the design (a statement, not a pass/fail: ``governs`` and ``statement``).
    φ″ of Annex C with ``n0`` the first frequency of the deck with its permanent load (the
    flowchart's). ``statics``: the case's ``lm71.DeckStatics`` when the caller has it (its lines
    are asked of the core once)."""
    from ttbi.assessment.lm71 import DeckStatics
    kind = case.checks.lm71_dynamic_factor
    F, maint, _ = en1991.DYNAMIC_FACTORS[kind]
    src = SOURCE + f": {F} ({maint}); LM71 §6.3.2 and the trains' axles, each at its worst position"
    ok = [r for r in rows if r.get("phi_dyn") is not None and models is not None and r.get("train") in models]
    if not simple or not ok or models is None:
        why = "evaluated for a single simply supported span only" if not simple else "no passage gave φ′dyn"
        return dict(value=None, limit=None, passed=None, unit=unit("design_enhancement"), source=src, governs=None, note=why,
                    statement=f"design moment not compared: {why}")
    st = statics or DeckStatics(case)
    static: Dict[str, dict] = {}
    best = None
    for r in ok:
        if r["train"] not in static:
            offsets, loads = _train_axles(models[r["train"]]["train"])
            static[r["train"]] = train_moment_envelope(case, offsets, loads, statics=st)
        pp = en1991.phi_double_prime_annex_c(r["speed_kmh"] / 3.6, Lphi, n0)
        phid = max(r["phi_dyn"], (r["moment_dynamic_Nm"] / r["moment_static_Nm"] - 1.0)
                   if r.get("moment_dynamic_Nm") and r.get("moment_static_Nm") else -1.0)
        m = en1991.design_dynamic_factor(phid, pp) * static[r["train"]]["moment_Nm"]
        if best is None or m > best[0]:
            best = (m, r, pp, phid)
    assert best is not None  # (ok is not empty)
    m, r, pp, phid = best
    phi = en1991.dynamic_factor(kind, Lphi)
    lm = lm71_moment_envelope(case, statics=st)
    limit = phi * lm["moment_Nm"]
    hslm = m > limit
    governs = "HSLM / real trains (dynamic)" if hslm else f"LM71 × {F}"
    ms = static[r["train"]]
    statement = (f"(1 + φ′dyn + φ″/2) M_static = {m / 1e6:.4g} MN m (eq. (6.15)) {'>' if hslm else '<='} {F} M_LM71 = "
                 f"{limit / 1e6:.4g} MN m (eq. (6.16)): {governs} governs the design moment (both the largest moment "
                 f"over the span's sections)")
    return dict(value=m, limit=limit, passed=None, unit=unit("design_enhancement"), source=src, train=r["train"], speed_kmh=r["speed_kmh"],
                bound=r["bound"], phi_dyn=phid, phi_double_prime=pp, n0_Hz=n0, phi=phi, dynamic_factor=F,
                moment_static_Nm=ms["moment_Nm"], static_section_m=ms["section_m"],
                lm71_moment_Nm=lm["moment_Nm"], lm71_section_m=lm["section_m"], lm71_axles_m=lm["axles_m"],
                governs=governs, statement=statement, equation="(6.15) against (6.16)",
                note=f"value: (1 + φ′dyn + φ″/2) M_static, eq. (6.15); limit: {F} M_LM71, eq. (6.16); both moments the "
                     "envelope over the span's sections (static, each load at its worst position); the larger governs")
