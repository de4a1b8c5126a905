"""The deck of a case, built once in the core (``_core.Deck``, rust/fe/deck): what every part of
ttbi asks about the bridge deck instead of building a whole model of train, track and deck.

``ttbi.deck(case)`` gives its spans and their decks, its mass per length by component (one
formula: girder, rail, sleeper, ballast, the ballast at a bound), its lowest modes (cached in the
core; dense for a small deck, shift-invert Lanczos for a large one, so no size limit), the
EN 1990 A2.4.4.2.1(4)P cut-off max(30 Hz, 1.5 f1, f3) and the filter's pass band per span, and
static influence lines. None of these depends on the train or on ``solver.dt_s``.

``mass`` selects the mass per length of the modes: ``"loaded"`` (the default: the deck with its
permanent track mass, EN 1991-2 §6.4.4's n0), ``"beam"`` (what the FE model's deck beam carries:
the girder and any ballast the track preset smears on it; the rail and sleepers ride on their own
masses) or ``"girder"``. ``bound``: the factor on the ballast mass (a bound of §6.4.6.3.2, 1.0
nominal; ``ttbi.assessment.inputs.mass_bounds`` gives the factors)."""
from __future__ import annotations

import json
import threading
from collections import OrderedDict
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ttbi import _core
from ttbi.errors import CaseError
from ttbi.schema import arguments
from ttbi.schema.case import Case

_CACHE: "OrderedDict[str, Deck]" = OrderedDict()
_CACHE_SIZE = 16
_CACHE_LOCK = threading.Lock()  # (the assessment asks decks from two threads: ttbi.assessment.procedure)


class Line:
    """A static influence line: η(ξ), the response to a unit downward force at ξ (m from the
    first deck's start), a cubic on every deck element (``x0_m``, ``h_m``, ``coef``: η = Σ
    coef[k] t^k, t = (ξ − x0)/h), 0 off the decks. ``section_m``: the deck node it was read at."""

    def __init__(self, raw):
        self.section_m = float(raw["section_m"])
        self.x0_m = np.asarray(raw["x0_m"], float)
        self.h_m = np.asarray(raw["h_m"], float)
        self.coef = np.asarray(raw["coef"], float).reshape(-1, 4)

    def __call__(self, xi) -> np.ndarray:
        xi = np.asarray(xi, float)
        e = np.clip(np.searchsorted(self.x0_m, xi, side="right") - 1, 0, len(self.x0_m) - 1)
        t = np.clip((xi - self.x0_m[e]) / self.h_m[e], 0.0, 1.0)
        c = self.coef[e]
        on = (xi >= self.x0_m[0] - 1e-12) & (xi <= self.x0_m[-1] + self.h_m[-1] + 1e-12)
        return np.where(on, c[..., 0] + t * (c[..., 1] + t * (c[..., 2] + t * c[..., 3])), 0.0)


class Deck:
    """The deck of a case (``ttbi.deck(case)``)."""

    def __init__(self, core: "_core.Deck") -> None:
        self._core = core
        self.spans: List[Tuple[int, float, float]] = [(int(d), float(a), float(b)) for d, a, b in core.spans()]

    @property
    def n_decks(self) -> int:
        return int(self._core.n_decks)

    def _deck(self, deck) -> int:
        """``deck`` as an index of this bridge's decks, else a ``CaseError`` naming it and the range."""
        i = arguments.integer("deck", deck, at_least=0, what="the index of a deck")
        if i >= self.n_decks:
            raise CaseError(f"deck = {i}: the bridge has {self.n_decks} deck{'s' if self.n_decks != 1 else ''} "
                            f"(allowed: 0 … {self.n_decks - 1})")
        return i

    def nodes_x(self, deck: int = 0) -> np.ndarray:
        """Node x (m, from the first deck's start) of deck ``deck``."""
        return np.asarray(self._core.nodes_x(self._deck(deck)))

    def free_dofs(self, deck: int = 0) -> List[int]:
        """The free DOFs of deck ``deck`` in its local numbering (node k: deflection w = 2k,
        rotation 2k + 1), ascending: a rigid support's deflection is not among them."""
        return [int(i) for i in self._core.free_dofs(self._deck(deck))]

    def span_at(self, x_m: float) -> int:
        """The span holding x (m from the first deck's start): the first whose [start, end] holds
        it (a joint belongs to the span before it), the last beyond the bridge."""
        for i, (_, a, b) in enumerate(self.spans):
            if a - 1e-9 <= x_m <= b + 1e-9:
                return i
        return len(self.spans) - 1

    def _span(self, span) -> int:
        """``span`` as an index of this bridge's spans, else a ``CaseError`` naming it and the range."""
        i = arguments.integer("span", span, at_least=0, what="the index of a span")
        if i >= len(self.spans):
            raise CaseError(f"span = {i}: the bridge has {len(self.spans)} span{'s' if len(self.spans) != 1 else ''} "
                            f"(allowed: 0 … {len(self.spans) - 1})")
        return i

    def deck_of_span(self, span: int) -> int:
        return self.spans[self._span(span)][0]

    def mass_per_length_kg_per_m(self, bound: float = 1.0, deck: int = 0) -> Dict[str, float]:
        """{"girder", "rail", "sleeper", "ballast"}: the mass per length on deck ``deck`` (kg/m),
        the ballast × ``bound``; their sum is the loaded deck's mass."""
        return {str(k): float(v) for k, v in self._core.mass_parts(self._deck(deck), float(bound))}

    def frequencies_hz(self, n: int = 6, *, deck: int = 0, bound: float = 1.0, mass: str = "loaded") -> List[float]:
        """The ``n`` lowest natural frequencies (Hz, ascending) of deck ``deck`` on its supports."""
        n = arguments.integer("n", n, at_least=1, what="the number of frequencies")
        return [float(f) for f in self._core.frequencies_hz(self._deck(deck), n, mass, float(bound))]

    def span_frequencies_hz(self, n: int = 6, *, bound: float = 1.0, mass: str = "loaded") -> List[tuple]:
        """(f1, f2, …) of every span's deck, per span in order (one deck per span for decks in
        series, the whole beam for a continuous bridge)."""
        per_deck = [tuple(self.frequencies_hz(n, deck=d, bound=bound, mass=mass)) for d in range(self.n_decks)]
        return [per_deck[d] for d, _, _ in self.spans]

    def modes(self, n: int = 6, *, deck: int = 0, bound: float = 1.0, mass: str = "loaded") -> Tuple[List[float], np.ndarray, np.ndarray, np.ndarray]:
        """(frequencies Hz, node x m, w (n_nodes, n), rotation (n_nodes, n)): the ``n`` lowest
        modes of deck ``deck``, mass-normalized (φᵀ M φ = 1 kg), w upward."""
        n, deck = arguments.integer("n", n, at_least=1, what="the number of modes"), self._deck(deck)
        f, w, t = self._core.modes(deck, n, mass, float(bound))
        return [float(v) for v in f], self.nodes_x(deck), np.asarray(w), np.asarray(t)

    def cutoff_hz(self, span: int, *, bound: float = 1.0, mass: str = "loaded", minimum_hz: Optional[float] = None) -> float:
        """EN 1990 A2.4.4.2.1(4)P: max(minimum_hz (30 Hz), 1.5 f1, f3) of span ``span``'s deck (Hz)."""
        return float(self._core.cutoff_hz(self._span(span), mass, float(bound), minimum_hz))

    def pass_band_hz(self, span: int, *, bound: float = 1.0, mass: str = "loaded", minimum_hz: Optional[float] = None) -> float:
        """The deck-acceleration filter's band (Hz) for span ``span``: the modes up to the cut-off
        whole, halfway to the next mode (``ttbi.codes.en1990.acceleration_pass_band_hz``)."""
        return float(self._core.pass_band_hz(self._span(span), mass, float(bound), minimum_hz))

    def influence_line(self, quantity: str, section_m: float) -> Line:
        """The static influence line of ``quantity`` at the deck node nearest ``section_m``:
        "deflection" (downward, m/N), "rotation" (dw/dx, rad/N), "moment" (sagging, N m/N) or
        "shear" (dM/dx, N/N), per unit downward force. Exact for a uniform deck (beam elements
        give exact nodal values; a moment or shear adds the loaded element's own part)."""
        return Line(self._core.influence_line(quantity, float(section_m)))

    def influence_line_of(self, terms: Sequence[Tuple[int, int, str, float]]) -> Line:
        """The influence line of Σ coef · u over ``terms`` = [(deck, node, "w" | "rotation",
        coef)], w upward (e.g. a deck-end step between two decks)."""
        return Line(self._core.influence_line_of([(int(d), int(k), str(w), float(c)) for d, k, w, c in terms]))


def deck_spec(case: Case) -> dict:
    """The core spec of ``case`` as the deck reads it (bridge, track, recorded sections)."""
    from ttbi.fe.simulate import _base_spec
    return _base_spec(case)


def deck(case: Optional[Case] = None) -> Deck:
    """The deck of ``case`` (default the seed case), built once per bridge, track and recorded
    sections in this process (the train and the solver do not enter)."""
    from ttbi.fe.simulate import _core_call
    case = Case() if case is None else case
    if not isinstance(case, Case):
        raise CaseError(f"expected a ttbi.Case, got {type(case).__name__}")
    spec = deck_spec(case)
    damping = ("damping_ratio", "damping_fit", "rayleigh_frequencies_hz", "modal_damping_cutoff_hz")
    decks = [{k: v for k, v in d.items() if k not in damping} for d in spec["decks"]]
    key = json.dumps(dict(track=spec["track"], decks=decks, sections=spec["output"]["sections_m"]), sort_keys=True)
    with _CACHE_LOCK:
        d = _CACHE.get(key)
        if d is not None:
            _CACHE.move_to_end(key)
            return d
    d = Deck(_core_call(case, _core.Deck, json.dumps(spec)))  # (outside the lock: the core releases the GIL)
    with _CACHE_LOCK:
        d = _CACHE.setdefault(key, d)  # (another thread's deck of the same key if it came first)
        _CACHE.move_to_end(key)
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return d
