"""Natural frequencies and mode shapes: of the bare decks (``system="bridge"``) or of the coupled
track–bridge system (``system="coupled"``: rail, support-chain masses and decks, no vehicles).

The matrices have one owner, the Rust assembly: ``ttbi._core.matrices(spec_json, system)``
returns the sparse mass and stiffness matrices (with the boundary conditions applied) and each
DOF's x and kind. The lowest modes of K φ = ω² M φ come from scipy's shift-invert Lanczos
(``eigsh`` with ``sigma``), so only a few sparse factorizations are needed.
"""
from __future__ import annotations

import json
import math
from typing import Dict, Tuple

import numpy as np

SYSTEMS = ("bridge", "coupled")


class ModeShapes(dict):
    """Mode shapes per DOF kind: ``shapes[kind] = (x_m, values)`` with ``values`` of shape
    (n_modes, n_x), the DOFs of that kind sorted by x (m from the first deck's start), each mode
    scaled so that its largest |vertical displacement| is 1. ``shapes.deck`` / ``shapes.rail``:
    the vertical deck / rail displacements when present."""

    def _pick(self, word):
        for k, v in self.items():
            if word in k.lower() and not any(r in k.lower() for r in ("rot", "theta", "slope")):
                return v
        raise KeyError(f"no {word} displacement DOFs; kinds: {', '.join(self)}")

    @property
    def deck(self):
        return self._pick("deck")

    @property
    def rail(self):
        return self._pick("rail")


def _as_sparse(m):
    import scipy.sparse as sp
    if sp.issparse(m):
        return sp.csc_matrix(m)
    if isinstance(m, dict):
        return sp.csc_matrix((np.asarray(m["data"]), np.asarray(m["indices"]), np.asarray(m["indptr"])), shape=tuple(m["shape"]))
    if isinstance(m, (tuple, list)) and len(m) in (3, 4):
        data, indices, indptr = (np.asarray(a) for a in m[:3])
        n = len(indptr) - 1
        shape = tuple(m[3]) if len(m) == 4 else (n, n)
        return sp.csc_matrix((data, indices, indptr), shape=shape)
    return sp.csc_matrix(np.asarray(m))


def system_matrices(case, system: str = "bridge"):
    """(M, K, x_m, kind) of the case's model from the core: sparse CSC matrices (kg, N/m in the
    DOFs' units), the x (m) and kind (str) of every DOF."""
    from . import _core
    from .model import CaseError
    from .simulate import build_spec
    if system not in SYSTEMS:
        raise CaseError(f"system = {system!r}: unknown; allowed: {', '.join(map(repr, SYSTEMS))}")
    raw = _core.matrices(json.dumps(build_spec(case)), system)
    M, K = _as_sparse(raw["M"]), _as_sparse(raw["K"])
    return M, K, np.asarray(raw["dof_x"], float), [str(k) for k in raw["dof_kind"]]


def modes(case=None, n: int = 6, system: str = "bridge") -> Tuple[np.ndarray, ModeShapes]:
    """The ``n`` lowest natural frequencies (Hz, ascending) and mode shapes of ``case``'s model
    (default: the seed case). ``system``: ``"bridge"`` (bare decks on their supports) or
    ``"coupled"`` (track and decks together, no vehicles)."""
    from scipy.sparse.linalg import eigsh
    from .model import Case, CaseError
    case = Case() if case is None else case
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise CaseError(f"n = {n!r}: must be an integer >= 1 (number of modes)")
    M, K, x, kind = system_matrices(case, system)
    ndof = K.shape[0]
    if n >= ndof - 1:
        raise CaseError(f"n = {n}: must be < {ndof - 1} (the model has {ndof} DOFs)")
    # Shift just below zero: the lowest modes are the eigenvalues nearest the shift, and K - σM is
    # positive definite for σ < 0 even if the system had a rigid-body mode.
    k_scale = abs(K.diagonal()).max() / max(abs(M.diagonal()).max(), 1e-300)
    sigma = -1e-6 * k_scale
    # A fixed start vector: ARPACK's default is random, which would make the frequencies (and the
    # filter cut-off of the checks) differ in the last digits from run to run.
    vals, vecs = eigsh(K, k=n, M=M, sigma=sigma, which="LM", v0=np.ones(K.shape[0]))
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    freqs = np.sqrt(np.clip(vals, 0.0, None)) / (2 * math.pi)
    shapes = ModeShapes()
    kinds = np.asarray(kind)
    vertical = [k for k in dict.fromkeys(kind)]
    for k in vertical:
        idx = np.flatnonzero(kinds == k)
        o = np.argsort(x[idx], kind="stable")
        shapes[k] = (x[idx][o], vecs[idx][o].T.copy())
    # Scale each mode to unit peak vertical displacement (over the translational kinds).
    trans = [k for k in shapes if not any(r in k.lower() for r in ("rot", "theta", "slope"))]
    for j in range(n):
        peak = max((np.abs(shapes[k][1][j]).max() for k in trans), default=1.0) or 1.0
        sgn = 1.0
        for k in trans:
            v = shapes[k][1][j]
            i = int(np.argmax(np.abs(v)))
            if abs(v[i]) == peak:
                sgn = math.copysign(1.0, v[i])
        for k in shapes:
            shapes[k][1][j] *= sgn / peak
    return freqs, shapes


def resonance_speeds_kmh(f1_hz: float, spacings_m: Dict[str, float], orders=(1, 2, 3)) -> Dict[str, list]:
    """v = f1 · d / i (km/h) for every regular spacing d (m) and i in ``orders``: a load pattern
    repeating every d excites the mode at f1 when d / v = i / f1."""
    return {name: [3.6 * f1_hz * d / i for i in orders] for name, d in spacings_m.items()}


def modes_figure(freqs, shapes: ModeShapes, path: str, n_plot: int = 4, title: str = "") -> str:
    """The first ``n_plot`` mode shapes (vertical deck, and rail when present) against x."""
    from .plots import _save, plt
    n_plot = min(n_plot, len(freqs))
    fig, axes = plt.subplots(n_plot, 1, figsize=(9, 2.0 * n_plot + 0.6), sharex=True, squeeze=False)
    trans = [k for k in shapes if not any(r in k.lower() for r in ("rot", "theta", "slope"))]
    for j in range(n_plot):
        ax = axes[j, 0]
        for k in trans:
            xk, vk = shapes[k]
            if np.abs(vk[j]).max() > 1e-3:
                ax.plot(xk, vk[j], lw=1.0, label=k)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.set_ylabel(f"mode {j + 1}\n{freqs[j]:.3f} Hz")
        ax.grid(alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7, loc="upper right")
            ax.set_title(title or "mode shapes (vertical displacement, unit peak)")
    axes[-1, 0].set_xlabel("x (m from the first deck's start)")
    return _save(fig, path)
