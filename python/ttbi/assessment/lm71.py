"""The deck's static response to Load Model 71 (EN 1991-2 §6.3.2, Fig. 6.1) at its worst
placement, for the deformation checks of EN 1990 A2.4.4.2.3 and EN 1991-2 §6.5.4.5.2.

The deck is the core's own (``ttbi.deck(case)``: the bare decks on their supports, spans,
continuity, elastic bearings as the Rust assembly builds them; no model is built, so a static
answer never depends on ``solver.dt_s``). A response r = cᵀu (a deflection, an end slope, a
deck-end step) has the influence line η(ξ) = −N(ξ)ᵀ K⁻¹ c for a unit downward force at ξ
(Maxwell–Betti; N the beam element's Hermite shape functions, the consistent load of a point
force): one banded solve in the core per response, the line between nodes the Hermite cubic of
the nodal solution. Between nodes without
load the Euler–Bernoulli deflection is that cubic, so the line is exact for a uniform deck, not
only at the nodes.

On a continuous deck SW/0 (§6.3.3, Table 6.1: 133 kN/m over two 15 m lengths 5.3 m apart, the
pattern fixed) is placed the same way and the larger effect governs (EN 1990 A2.4.4.2.3(1):
"and where required SW/0"; §6.3.3(3): SW/0 for continuous beams). Where the line carries heavy
traffic (``checks.heavy_traffic_sw2``) SW/2 (150 kN/m over two 25 m lengths 7 m apart) is placed
the same way on every deck, simply supported or continuous, and also competes; α multiplies LM71
and SW/0, never SW/2 (§6.3.2(3)). The passenger-comfort deflection (A2.4.4.3.2) stays LM71's.

LM71 on a line η: four 250 kN axles 1.6 m apart anywhere (also partly or wholly off the deck),
80 kN/m on every unfavourable part (η > 0 for the sign sought) beyond 0.8 m from the outer
axles, all × α (§6.3.2(3)); the worst position of the axle group is a search on a 0.05 m grid
refined by Brent's method (the effect is smooth in the position). The integral of the positive
part of η is exact per element (the cubic's roots split it).
"""
from __future__ import annotations

import bisect
import functools
import math
from typing import Any, Callable, Dict, List, Optional

import numpy as np

from ttbi.codes import en1991

GRID_STEP_M = 0.05  # coarse search step of the axle group position (refined by Brent's method)


class DeckStatics:
    """The decks' static influence lines from the core's deck (``ttbi.deck(case)``: spans,
    continuity, elastic bearings as the Rust assembly builds them; no model is built, so nothing
    depends on the train or ``solver.dt_s``). ``nodes[j]``: node x (m) of deck j; a response is
    a list of terms (deck, node x, "w" | "rotation", coef), w upward."""

    def __init__(self, case):
        from ttbi.fe.deck import deck
        self.deck = deck(case)
        self.nodes = [self.deck.nodes_x(j) for j in range(self.deck.n_decks)]
        self._index = [{round(float(x), 9): k for k, x in enumerate(xs)} for xs in self.nodes]
        self._moment_lines: Dict[tuple, tuple] = {}  # (deck, node x): (section x, line), asked once each
        self._remembered: Dict[tuple, Any] = {}

    def remembered(self, key: tuple, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per ``key`` for this case's decks (the design moment's envelopes,
        computed ahead of the screening's rows that select which are read: assessment.procedure)."""
        if key not in self._remembered:
            self._remembered[key] = compute()
        return self._remembered[key]

    def node(self, deck: int, x_m: float) -> int:
        """The index of deck ``deck``'s node at ``x_m``."""
        return self._index[deck][round(float(x_m), 9)]

    def unit(self, terms) -> list:
        """The response Σ coef · u[dof] for ``terms`` = [(deck, x, what, coef)] (x a node of the
        deck), as the core's terms."""
        return [(int(deck), self.node(deck, x), what, float(coef)) for deck, x, what, coef in terms]

    def lines(self, responses) -> List["InfluenceLine"]:
        """The influence lines of ``responses`` (each from ``unit``)."""
        return [InfluenceLine(self.deck.influence_line_of(r)) for r in responses]

    def moment_line(self, deck: int, x_m: float) -> tuple:
        """(section x, the influence line of the sagging bending moment at the deck node nearest
        ``x_m``), N m per N: the core's (``Deck.influence_line("moment", x)``: the end moment of
        the element left of the node, right of it at the deck's start, with the loaded element's
        fixed-end moment, so the line is exact everywhere for a uniform deck). Each node's line is
        asked of the core once per ``DeckStatics`` (the design moment, the envelopes and the line
        categories read the same sections)."""
        xs = self.nodes[deck]
        key = (int(deck), float(xs[int(np.argmin(np.abs(xs - x_m)))]))
        if key not in self._moment_lines:
            ln = self.deck.influence_line("moment", key[1])
            self._moment_lines[key] = (ln.section_m, InfluenceLine(ln))
        return self._moment_lines[key]


class InfluenceLine:
    """η(ξ): the response to a unit downward force at ξ (m, from the first deck's start), 0 off
    the decks (the core's piecewise cubic, ``ttbi.fe.deck.Line``); ``positive_integral(a, b,
    sign)``: ∫ max(sign·η, 0) over [a, b], exact."""

    def __init__(self, line):
        self.x0, self.h, self.coef = line.x0_m, line.h_m, line.coef
        self.lo, self.hi = float(self.x0[0]), float(self.x0[-1] + self.h[-1])

    # The integrals' tables, made on first use (a line only evaluated, as the trains' static
    # moments read it, never needs them).
    @functools.cached_property
    def _breaks(self):
        return self._pieces()

    @functools.cached_property
    def _cum(self):
        return {s: self._cumulative(s) for s in (1.0, -1.0)}

    @functools.cached_property
    def _cum_signed(self):
        e = np.arange(len(self.x0))  # ∫ η from the start to each element's start, signed (SW/0)
        return np.concatenate([[0.0], np.cumsum(self._antiderivative(e, np.ones(len(e))))])

    def _locate(self, xi):
        xi = np.asarray(xi, float)
        e = np.clip(np.searchsorted(self.x0, xi, side="right") - 1, 0, len(self.x0) - 1)
        t = (xi - self.x0[e]) / self.h[e]
        return e, t, (xi >= self.lo) & (xi <= self.hi)

    def __call__(self, xi):
        e, t, on = self._locate(xi)
        c = self.coef[e]
        v = c[..., 0] + t * (c[..., 1] + t * (c[..., 2] + t * c[..., 3]))
        return np.where(on, v, 0.0)

    def _pieces(self):
        """Per element the breakpoints 0 ≤ t_0 … ≤ 1 (the cubic's roots) and the sign of η on
        each piece. The roots are those of ``np.roots`` (the eigenvalues of the companion matrix
        of the polynomial without its leading and trailing zero coefficients), for all elements
        of one degree at once."""
        c = self.coef
        n = len(c)
        roots = np.full((n, 3), np.nan)
        p = c[:, ::-1]  # highest power first, as np.roots takes it
        nz = p != 0
        first = np.argmax(nz, axis=1)
        last = 3 - np.argmax(nz[:, ::-1], axis=1)
        has = np.any(c[:, 1:] != 0, axis=1) & nz.any(axis=1)
        for f, l in {(int(f), int(l)) for f, l in zip(first[has], last[has])}:
            deg = l - f
            if deg < 1:
                continue
            k = np.flatnonzero(has & (first == f) & (last == l))
            q = p[k, f:l + 1]
            comp = np.zeros((len(k), deg, deg))
            comp[:, 0, :] = -q[:, 1:] / q[:, :1]
            comp[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
            z = np.linalg.eigvals(comp)
            ok = (np.abs(z.imag) < 1e-12) & (z.real > 0.0) & (z.real < 1.0)
            roots[k, :deg] = np.where(ok, z.real, np.nan)
        r = np.sort(roots, axis=1)  # the roots in (0, 1) first, ascending; NaN (none) last
        bps = np.concatenate([np.zeros((n, 1)), np.where(np.isnan(r), 1.0, r), np.ones((n, 1))], axis=1)
        mid = 0.5 * (bps[:, :-1] + bps[:, 1:])
        c0, c1, c2, c3 = (c[:, i:i + 1] for i in range(4))
        sgn = np.sign(c0 + mid * (c1 + mid * (c2 + mid * c3)))
        return bps, sgn

    def _antiderivative(self, e, t):
        c = self.coef[e]
        return self.h[e] * t * (c[..., 0] + t * (c[..., 1] / 2 + t * (c[..., 2] / 3 + t * c[..., 3] / 4)))

    def _within(self, e, t, s):
        """∫ from the element's start to t of max(s·η, 0): the four pieces at once (the same
        arithmetic, summed in the same order, as one piece after the other)."""
        bps, sgn = self._breaks
        e, t = np.asarray(e), np.asarray(t, float)
        a, b = bps[e, :4], np.minimum(bps[e, 1:], t[..., None])
        ee = e[..., None]
        piece = s * (self._antiderivative(ee, np.maximum(b, a)) - self._antiderivative(ee, a))
        piece = np.where((sgn[e] * s > 0) & (b > a), piece, 0.0)
        return 0.0 + piece[..., 0] + piece[..., 1] + piece[..., 2] + piece[..., 3]

    def _cumulative(self, s):
        e = np.arange(len(self.x0))
        per = self._within(e, np.ones(len(e)), s)
        return np.concatenate([[0.0], np.cumsum(per)])

    def integral(self, a, b):
        """∫ η over [a, b] (m · response per N), signed; η = 0 off the decks."""
        def cum(xi):
            xi = np.clip(np.asarray(xi, float), self.lo, self.hi)
            e, t, _ = self._locate(xi)
            return self._cum_signed[e] + self._antiderivative(e, np.clip(t, 0.0, 1.0))
        return cum(b) - cum(a)

    def cumulative_positive(self, xi, s: float = 1.0):
        """∫ from the deck's start to ξ of max(s·η, 0) (m · response per N)."""
        xi = np.clip(np.asarray(xi, float), self.lo, self.hi)
        e, t, _ = self._locate(xi)
        return self._cum[s][e] + self._within(e, np.clip(t, 0.0, 1.0), s)

    def positive_integral(self, a, b, s: float = 1.0):
        return np.maximum(self.cumulative_positive(b, s) - self.cumulative_positive(a, s), 0.0)


class ScalarLine:
    """An ``InfluenceLine`` read at one float at a time (Brent's search), in Python floats: the
    same IEEE double operations in the same order as the array path, so every value is the
    array path's bit for bit, without numpy's cost per call (most of the LM71 searches' time)."""

    def __init__(self, line: InfluenceLine):
        self.lo, self.hi, self.n = line.lo, line.hi, len(line.x0)
        self.x0, self.h, self.c = line.x0.tolist(), line.h.tolist(), line.coef.tolist()
        bps, sgn = line._breaks
        self.bps, self.sgn = bps.tolist(), sgn.tolist()
        self.cum = {s: v.tolist() for s, v in line._cum.items()}
        self.cum_signed = line._cum_signed.tolist()

    def _locate(self, xi: float) -> tuple:
        e = min(max(bisect.bisect_right(self.x0, xi) - 1, 0), self.n - 1)
        return e, (xi - self.x0[e]) / self.h[e]

    def __call__(self, xi: float) -> float:
        e, t = self._locate(xi)
        if not (xi >= self.lo and xi <= self.hi):
            return 0.0
        c0, c1, c2, c3 = self.c[e]
        return c0 + t * (c1 + t * (c2 + t * c3))

    def _antiderivative(self, e: int, t: float) -> float:
        c0, c1, c2, c3 = self.c[e]
        return self.h[e] * t * (c0 + t * (c1 / 2 + t * (c2 / 3 + t * c3 / 4)))

    def cumulative_positive(self, xi: float, s: float) -> float:
        e, t = self._locate(min(max(xi, self.lo), self.hi))
        t = min(max(t, 0.0), 1.0)
        bps, sgn, total = self.bps[e], self.sgn[e], 0.0
        for k in range(4):  # InfluenceLine._within's four pieces, summed in its order
            a, b = bps[k], min(bps[k + 1], t)
            piece = s * (self._antiderivative(e, max(b, a)) - self._antiderivative(e, a)) if sgn[k] * s > 0 and b > a else 0.0
            total = total + piece
        return self.cum[s][e] + total

    def positive_integral(self, a: float, b: float, s: float = 1.0) -> float:
        return max(self.cumulative_positive(b, s) - self.cumulative_positive(a, s), 0.0)

    def integral(self, a: float, b: float) -> float:
        def cum(xi):
            e, t = self._locate(min(max(xi, self.lo), self.hi))
            return self.cum_signed[e] + self._antiderivative(e, min(max(t, 0.0), 1.0))
        return cum(b) - cum(a)


def lm71_effect(line, first_axle_m, sign: float = 1.0):
    """sign × the response to LM71 (α = 1) with its first axle at ``first_axle_m`` (array), the
    UDL on the parts where sign·η > 0 outside the axle group and its 0.8 m gaps. ``line``: an
    ``InfluenceLine`` (``first_axle_m`` an array) or its ``ScalarLine`` (a float)."""
    a = float(first_axle_m) if isinstance(line, ScalarLine) else np.asarray(first_axle_m, float)
    axles = sum(sign * line(a + i * en1991.LM71_AXLE_SPACING_M) for i in range(en1991.LM71_AXLES))
    group_end = a + (en1991.LM71_AXLES - 1) * en1991.LM71_AXLE_SPACING_M
    udl = line.positive_integral(line.lo, a - en1991.LM71_UDL_GAP_M, sign) + \
        line.positive_integral(group_end + en1991.LM71_UDL_GAP_M, line.hi, sign)
    return en1991.LM71_AXLE_N * axles + en1991.LM71_UDL_N_PER_M * udl


def _maximize(effect, lo: float, hi: float, effect_at=None) -> tuple:
    """(x, effect(x)) at the largest ``effect`` over [lo, hi]: a GRID_STEP_M grid, then Brent's
    method around the best grid point (the effect is smooth in the load position); of grid
    points equal within 1e-9 the last. ``effect_at``: the same effect at one float (faster for
    Brent's calls), else ``effect`` of a float."""
    from scipy.optimize import minimize_scalar
    grid = np.arange(lo, hi, GRID_STEP_M)
    e = effect(grid)
    # Placements equal to rounding (a pattern whose second length can sit on the span as well as
    # its first) resolve to the last one, not to whichever rounding favours.
    k = int(np.flatnonzero(e >= e.max() - 1e-9 * abs(e.max()))[-1])
    best_x, best = float(grid[k]), float(e[k])
    at = effect_at or effect
    r = minimize_scalar(lambda x: -float(at(float(x))), bounds=(best_x - GRID_STEP_M, best_x + GRID_STEP_M),
                        method="bounded", options=dict(xatol=1e-7))
    return (float(r.x), float(-r.fun)) if -r.fun > best else (best_x, best)


def lm71_worst(line: InfluenceLine, sign: float = 1.0) -> dict:
    """The largest sign × response to LM71 (α = 1) over every position of the axle group:
    ``{"effect", "axles_m"}`` (axle positions, m)."""
    group = (en1991.LM71_AXLES - 1) * en1991.LM71_AXLE_SPACING_M + en1991.LM71_UDL_GAP_M
    one = ScalarLine(line)
    a, best = _maximize(lambda x: lm71_effect(line, x, sign), line.lo - group - 2 * GRID_STEP_M,
                        line.hi + en1991.LM71_UDL_GAP_M + 2 * GRID_STEP_M, lambda x: lm71_effect(one, x, sign))
    return dict(effect=best, axles_m=[a + i * en1991.LM71_AXLE_SPACING_M for i in range(en1991.LM71_AXLES)])


def sw_effect(line, start_m, sign: float = 1.0, model: str = "SW/0"):
    """sign × the response to the SW model ``model`` ("SW/0" or "SW/2", α = 1) with its first
    loaded length starting at ``start_m`` (array): q over [s, s + a] and [s + a + c, s + 2a + c]
    (``en1991.SW_MODELS``; the pattern is fixed: the whole lengths load, favourable parts
    included). ``line``: an ``InfluenceLine`` (``start_m`` an array) or its ``ScalarLine`` (a float)."""
    q, a, c, _ = en1991.SW_MODELS[model]
    s0 = float(start_m) if isinstance(line, ScalarLine) else np.asarray(start_m, float)
    return sign * q * (line.integral(s0, s0 + a) + line.integral(s0 + a + c, s0 + 2 * a + c))


def sw_worst(line: InfluenceLine, sign: float = 1.0, model: str = "SW/0") -> dict:
    """The largest sign × response to the SW model ``model`` (α = 1) over every position of the
    pattern: ``{"effect", "loaded_m"}`` (the two loaded lengths, m)."""
    _, a, c, _ = en1991.SW_MODELS[model]
    one = ScalarLine(line)
    s0, best = _maximize(lambda x: sw_effect(line, x, sign, model), line.lo - 2 * a - c - 2 * GRID_STEP_M,
                         line.hi + 2 * GRID_STEP_M, lambda x: sw_effect(one, x, sign, model))
    return dict(effect=best, loaded_m=[(s0, s0 + a), (s0 + a + c, s0 + 2 * a + c)])


def worst(line: InfluenceLine, sign: float, continuous: bool, alpha: float = 1.0, sw2: bool = False) -> dict:
    """The governing load model for a response: LM71 × α; on a continuous deck also SW/0 × α
    (EN 1990 A2.4.4.2.3(1): "and where required SW/0"; §6.3.3(3): SW/0 for continuous beams);
    with ``sw2`` (heavy traffic) also SW/2, not × α (§6.3.2(3)); the larger effect.
    ``{"effect" (static, α applied where the clause applies it, no Φ), "load_model",
    "axles_m" (LM71; [] otherwise), "loaded_m" (SW/0, SW/2), "lm71_effect" (LM71, α = 1)}``."""
    r: Dict[str, Any] = dict(lm71_worst(line, sign), load_model="LM71")
    r["lm71_effect"] = r["effect"]
    r["effect"] = alpha * r["effect"]
    for model in (["SW/0"] if continuous else []) + (["SW/2"] if sw2 else []):
        w = sw_worst(line, sign, model)
        e = w["effect"] * (alpha if en1991.SW_MODELS[model][3] else 1.0)
        if e > r["effect"]:
            r = dict(w, effect=e, load_model=model, axles_m=[], lm71_effect=r["lm71_effect"])
    return r


def _loaded(r: dict) -> dict:
    """The SW loaded lengths of a ``worst`` result under the key of its model (None otherwise)."""
    return dict(sw0_loaded_m=r.get("loaded_m") if r["load_model"] == "SW/0" else None,
                sw2_loaded_m=r.get("loaded_m") if r["load_model"] == "SW/2" else None)


def deck_ends(statics: DeckStatics) -> List[tuple]:
    """(deck, x, "left"|"right") of every deck end, in x order."""
    return [(j, float(xs[0]), "left") for j, xs in enumerate(statics.nodes)] + \
        [(j, float(xs[-1]), "right") for j, xs in enumerate(statics.nodes)]


def lm71_deformations(case, line_speed_kmh: float, statics: Optional[DeckStatics] = None) -> dict:
    """LM71 × α × Φ (static) on ``case``'s decks at the worst placement of each response:
    per span the largest downward deflection (every node of the span) and L/δ; per deck end the
    largest |slope|; per deck end the vertical step (w ± ``checks.deck_end_overhang_m`` × slope
    against the adjacent deck end at a joint, or against the abutment) when the case defines it
    (an overhang, or elastic bearings). Φ of §6.4.5.2 (``checks.lm71_dynamic_factor``: Φ3 or Φ2) from L_φ of
    the span (the larger of the two at a joint); α = ``checks.lm71_alpha`` (on LM71 and SW/0).
    SW/0 competes on a continuous deck, SW/2 (no α) on every deck with
    ``checks.heavy_traffic_sw2``; ``load_model`` names the governing one. Every value also
    without Φ (``*_static``, α only). ``statics``: the case's ``DeckStatics`` when the caller has it."""
    from ttbi.evaluation.checks import determinant_lengths_m
    b, chk = case.bridge, case.checks
    st = statics or DeckStatics(case)
    alpha = float(chk.lm71_alpha)
    Lphi = determinant_lengths_m(b)
    phi = [en1991.dynamic_factor(chk.lm71_dynamic_factor, L) for L in Lphi]
    starts = list(b.span_starts_m)
    span_of = lambda x: max(i for i, x0 in enumerate(starts) if x >= x0 - 1e-9) if x < starts[-1] + b.spans_m[-1] else len(starts) - 1

    # SW/0 besides LM71 where the deck is continuous over a support (§6.3.3(3)).
    sw0 = bool(b.continuous and len(b.spans_m) > 1)
    # SW/2 on every deck where the line carries heavy traffic (§6.3.3, Table 6.1).
    sw2 = bool(chk.heavy_traffic_sw2)
    gov = lambda ln, s: worst(ln, s, sw0, alpha, sw2)

    # Deflection: every node of every span, a response per node (down = −w).
    spans = []
    for i, (x0, L) in enumerate(zip(starts, b.spans_m)):
        targets = [(j, x) for j, xs in enumerate(st.nodes) for x in xs if x0 - 1e-9 <= x <= x0 + L + 1e-9
                   and (b.continuous or j == i)]
        lines = st.lines([st.unit([(j, x, "w", -1.0)]) for j, x in targets])
        best, best_lm71 = None, None
        for (_, x), ln in zip(targets, lines):
            r = gov(ln, 1.0)
            if best is None or r["effect"] > best[0]["effect"]:
                best = (r, x)
            if best_lm71 is None or r["lm71_effect"] > best_lm71:
                best_lm71 = r["lm71_effect"]
        assert best is not None and best_lm71 is not None  # a span has nodes
        (r, x) = best
        d = phi[i] * r["effect"]
        spans.append(dict(span_index=i, span_m=float(L), section_m=x, deflection_m=d, deflection_static_m=r["effect"],
                          span_over_deflection=float(L) / d if d > 0 else math.inf, phi=phi[i], axles_m=r["axles_m"],
                          load_model=r["load_model"], **_loaded(r), deflection_lm71_static_m=alpha * best_lm71))

    ends = []
    for j, x, side in deck_ends(st):
        (ln,) = st.lines([st.unit([(j, x, "rotation", 1.0)])])
        rs = [gov(ln, s) for s in (1.0, -1.0)]
        k = int(np.argmax([r["effect"] for r in rs]))
        i = span_of(x - 1e-6 if side == "right" else x + 1e-6)
        ends.append(dict(deck=j, x_m=x, side=side, rotation_rad=phi[i] * rs[k]["effect"] * (1 if k == 0 else -1),
                         rotation_static_rad=rs[k]["effect"] * (1 if k == 0 else -1), phi=phi[i], axles_m=rs[k]["axles_m"],
                         load_model=rs[k]["load_model"], **_loaded(rs[k])))
    return dict(alpha=alpha, phi=phi, dynamic_factor=en1991.DYNAMIC_FACTORS[chk.lm71_dynamic_factor][0],
                determinant_length_m=Lphi, spans=spans, ends=ends, sw0_considered=sw0, sw2_considered=sw2,
                steps=_steps(case, st, phi, span_of, line_speed_kmh, gov))


def step_limit_m(case, line_speed_kmh: float) -> float:
    """§6.5.4.5.2(3) at the line speed, unless ``checks.deck_end_step_limit_m`` (one owner:
    ``ttbi.checks.deck_end_step_limit``)."""
    from ttbi.evaluation.checks import deck_end_step_limit
    return deck_end_step_limit(case, line_speed_kmh)


def _steps(case, st, phi, span_of, line_speed_kmh, gov) -> Optional[List[dict]]:
    """The step at every deck end against the adjacent deck end (joint) or the abutment; None
    when the case defines no step (rigid bearings at the deck ends and no overhang). ``gov(line,
    sign)``: the governing load model's static effect (``worst``, α applied)."""
    a = case.checks.deck_end_overhang_m
    if case.bridge.support_vertical_stiffness_N_per_m is None and a == 0.0:
        return None
    ends = deck_ends(st)
    tip = lambda j, x, side: [(j, x, "w", 1.0), (j, x, "rotation", a if side == "right" else -a)]
    out, seen = [], set()
    for j, x, side in ends:
        if (j, side) in seen:
            continue
        partner = next(((jj, xx, ss) for jj, xx, ss in ends if jj != j and ss != side and abs(xx - x) < 1e-6), None)
        terms = tip(j, x, side)
        phis = [phi[span_of(x - 1e-6 if side == "right" else x + 1e-6)]]
        if partner is not None:
            seen.add((partner[0], partner[2]))
            terms += [(jj, xx, wh, -c) for jj, xx, wh, c in tip(*partner)]
            phis.append(phi[span_of(x + 1e-6 if side == "right" else x - 1e-6)])
        (ln,) = st.lines([st.unit(terms)])
        r = max((gov(ln, s) for s in (1.0, -1.0)), key=lambda r: r["effect"])
        out.append(dict(x_m=x, against="adjacent deck" if partner is not None else "abutment", step_m=max(phis) * r["effect"],
                        step_static_m=r["effect"], phi=max(phis), axles_m=r["axles_m"], load_model=r["load_model"],
                        **_loaded(r), limit_m=step_limit_m(case, line_speed_kmh)))
    return out


ALPHA_NOT_ON_SW2 = " on LM71 and SW/0, not on SW/2 (§6.3.2(3))"


def load_models_text(d: dict) -> str:
    """The load models the deformation checks compared (``lm71_deformations``), as cited."""
    extra = (["SW/0 (continuous deck)"] if d["sw0_considered"] else []) + \
        (["SW/2 (heavy traffic, checks.heavy_traffic_sw2)"] if d["sw2_considered"] else [])
    if not extra:
        return "LM71"
    return f"LM71 and {extra[0]}, the larger," if len(extra) == 1 else "LM71, " + ", ".join(extra) + ", the largest,"


FIG_A2_3_NOTE = ("Fig. A2.3 typed for 120 … 200 km/h from a public digitization (±2 %); a second independent digitization "
                 "differs by up to 2.8 % at 160 … 200 km/h and 5.9 % at 120 km/h (the fall to L/δ = 600)")
STEP_NOT_DEFINED = ("rigid bearings at the deck ends and checks.deck_end_overhang_m = 0: the model has no step by "
                    "construction; give the distance from the bearing axis to the deck end (checks.deck_end_overhang_m) "
                    "to compute it")


def lm71_checks(case, line_speed_kmh: float, statics: Optional[DeckStatics] = None) -> tuple:
    """The deformation checks under LM71 × α × Φ (static) as assessment checks
    ``{name: {"value", "limit", "passed", "source", "unit", ...}}``, and the details per span and
    deck end (``lm71_deformations``; ``statics``: the case's ``DeckStatics`` when the caller has it)."""
    chk = case.checks
    d = lm71_deformations(case, line_speed_kmh, statics)
    models = load_models_text(d)
    F = d["dynamic_factor"]
    fac = f"{F} ({en1991.DYNAMIC_FACTORS[chk.lm71_dynamic_factor][1]}, checks.lm71_dynamic_factor)"
    al = f"α = {d['alpha']:g}" + (ALPHA_NOT_ON_SW2 if d["sw2_considered"] else "")
    how = f"{models} × α × {fac} (static, {al}, worst placement, LM71's UDL on the unfavourable parts)"
    phi = chk.lm71_deflection_with_phi
    for s in d["spans"]:
        s["span_over_deflection_alpha_only"] = s["span_m"] / s["deflection_static_m"] if s["deflection_static_m"] > 0 else math.inf
    key = "span_over_deflection" if phi else "span_over_deflection_alpha_only"
    sp = min(d["spans"], key=lambda s: s[key])
    lim = chk.deflection_span_ratio_limit
    reading = (f"× {fac} (checks.lm71_deflection_with_phi = true, conservative; two public implementations read (1) with "
               "α only: span_over_deflection_alpha_only)" if phi else
               "α only (checks.lm71_deflection_with_phi = false; span_over_deflection_with_phi beside)")
    out = {"deflection_span_ratio_lm71": dict(
        value=sp[key], limit=lim, passed=sp[key] >= lim, unit="1", tier="lm71_static",
        source=f"EN 1990 A2.4.4.2.3(1): total vertical deflection L/δ >= {lim:g} (checks.deflection_span_ratio_limit) under "
               f"{models} (static, {al}, worst placement, LM71's UDL on the unfavourable parts) {reading}",
        load_model=sp["load_model"],
        span_index=sp["span_index"], section_m=sp["section_m"], deflection_m=sp["deflection_m"] if phi else sp["deflection_static_m"],
        deflection_with_phi_m=sp["deflection_m"], deflection_static_m=sp["deflection_static_m"],
        span_over_deflection_with_phi=sp["span_over_deflection"], span_over_deflection_alpha_only=sp["span_over_deflection_alpha_only"],
        phi=sp["phi"], dynamic_factor=F, alpha=d["alpha"], axles_m=sp["axles_m"])}
    e = max(d["ends"], key=lambda e: abs(e["rotation_rad"]))
    th, lim = abs(e["rotation_rad"]), chk.deck_end_rotation_limit_rad
    out["deck_end_rotation_lm71"] = dict(
        value=th, limit=lim, passed=None if lim is None else th <= lim, unit="rad", tier="lm71_static",
        source=f"EN 1990 A2.4.4.2.3(3): deck-end rotation under {how}; limits set for the project "
               "(checks.deck_end_rotation_limit_rad)",
        support_m=e["x_m"], rotation_static_rad=abs(e["rotation_static_rad"]), phi=e["phi"], dynamic_factor=F, alpha=d["alpha"], axles_m=e["axles_m"],
        load_model=e["load_model"],
        note=None if lim is not None else "no limit set (checks.deck_end_rotation_limit_rad): value reported")
    out["passenger_comfort_deflection_lm71"] = _comfort(case, d, line_speed_kmh)
    src = (f"EN 1991-2 §6.5.4.5.2(3): vertical step of the deck end against the adjacent deck or abutment, "
           f"{en1991.deck_end_step_limits_text()}, under {how} ({F} included: conservative if your reading of the clause has α only; "
           f"step_static_m is without {F})")
    lim = step_limit_m(case, line_speed_kmh)
    if d["steps"] is None:
        out["deck_end_vertical_step_lm71"] = dict(value=None, limit=lim, passed=None, unit="m", tier="lm71_static", source=src,
                                                  note="not evaluated: " + STEP_NOT_DEFINED)
    else:
        s = max(d["steps"], key=lambda s: s["step_m"])
        out["deck_end_vertical_step_lm71"] = dict(
            value=s["step_m"], limit=lim, passed=s["step_m"] <= lim, unit="m", tier="lm71_static", source=src,
            support_m=s["x_m"], against=s["against"], step_static_m=s["step_static_m"], phi=s["phi"], dynamic_factor=F, alpha=d["alpha"],
            axles_m=s["axles_m"], load_model=s["load_model"])
    return out, d


def _comfort(case, d, line_speed_kmh) -> dict:
    """EN 1990 A2.4.4.3.2: L/δ with δ under LM71 × Φ and α = 1 (one track) against
    max(600, factor × Fig. A2.3 / b_v) at the line speed, b_v of ``checks.comfort_level``."""
    from ttbi.codes.en1990 import COMFORT_LEVELS_MPS2
    b, chk = case.bridge, case.checks
    bv = COMFORT_LEVELS_MPS2[chk.comfort_level]
    src = (f"EN 1990 A2.4.4.3.2(2)-(5), Fig. A2.3: L/δ under LM71 × {d['dynamic_factor']} (α = 1) >= max(600, factor × Fig. A2.3 / b_v), "
           f"V = {line_speed_kmh:g} km/h, b_v = {bv:g} m/s² ({chk.comfort_level}); {FIG_A2_3_NOTE}")
    rows = []
    for sp in d["spans"]:
        delta = sp["phi"] * sp["deflection_lm71_static_m"] / d["alpha"]  # A2.4.4.3.2(3): LM71 × Φ, α = 1 (no SW/0)
        req = en1991.comfort_required_span_over_deflection(line_speed_kmh, sp["span_m"], len(b.spans_m), b.continuous, bv)
        rows.append((sp, sp["span_m"] / delta, req, delta))
    if any(req is None for *_, req, _ in rows):
        return dict(value=None, limit=None, passed=None, unit="1", tier="lm71_static", source=src,
                    note="not evaluated: " + "; ".join(
                        ([f"Fig. A2.3 is typed here for V <= 200 km/h only (V = {line_speed_kmh:g} km/h)"] if line_speed_kmh > 200 else [])
                        + ([f"a span over 120 m ({max(b.spans_m):g} m) is outside Fig. A2.3: the clause asks for a special "
                            "analysis of passenger comfort"] if max(b.spans_m) > 120 else [])
                        or ["Fig. A2.3 gives no value here"]))
    sp, v, req, delta = min(rows, key=lambda r: r[1] / r[2])
    return dict(value=v, limit=req, passed=v >= req, unit="1", tier="lm71_static", source=src, span_index=sp["span_index"],
                section_m=sp["section_m"], deflection_m=delta, phi=sp["phi"], dynamic_factor=d["dynamic_factor"], b_v_mps2=bv,
                span_factor=en1991.comfort_span_factor(len(b.spans_m), b.continuous),
                fig_a2_3=en1991.fig_a2_3_span_over_deflection(line_speed_kmh, sp["span_m"]))


def comfort_by_interaction(body) -> str:
    """Where Fig. A2.3 gives no L/δ, what answers passenger comfort instead: the car-body
    acceleration of the interaction tier against b_v (the dynamic vehicle/bridge analysis of EN 1990
    A2.4.4.3.3), when it was evaluated. ``body``: the ``body_acceleration`` check (or None)."""
    if body is None or body.get("value") is None:
        return ("no interaction run answers the comfort criterion instead (the interaction tier with a real train with "
                "cars gives the car-body acceleration against b_v: body_acceleration, EN 1990 A2.4.4.3.3)")
    if body.get("reaches_line_speed") is False:
        v = body.get("line_speed_kmh")
        trains = ", ".join(f"{t['train']} (max {t['max_speed_kmh']:g} km/h)" for t in body.get("comfort_trains") or ()
                           if t.get("max_speed_kmh") is not None)
        return (f"the car-body acceleration cannot answer it: no real train with cars in the assessment reaches the line speed V = {v:g} km/h"
                + (f" ({trains})" if trains else "") + "; its car-body acceleration is for information only; "
                + (body.get("comfort_needed") or ""))
    verdict = "passes" if body.get("passed") else ("fails" if body.get("passed") is False else "not evaluated")
    lim = body.get("limit")
    against = f" against b_v = {lim:g} m/s²" if lim is not None else ""
    return (f"the comfort criterion is answered instead by the interaction tier's car-body acceleration "
            f"(body_acceleration, EN 1990 A2.4.4.3.3): {body['value']:.3g} m/s²{against}, {verdict}")
