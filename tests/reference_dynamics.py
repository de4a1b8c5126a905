"""Independent references for the dynamic verification of the track on decks
(tests/test_verify_dynamics.py). Written from the textbook formulas; imports no ttbi code.

Units SI; vertical displacements positive upward; x from the first deck's start."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def hermite_k(EI, l):
    c = EI / l**3
    return c * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                         [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])


def hermite_m(mu, l):
    c = mu * l / 420.0
    return c * np.array([[156, 22 * l, 54, -13 * l], [22 * l, 4 * l * l, 13 * l, -3 * l * l],
                         [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l * l, -22 * l, 4 * l * l]])


def _mesh(points, h_max):
    """Sorted unique points, intervals subdivided to at most h_max."""
    p = np.unique(np.round(np.asarray(points, float), 9))
    out = [p[0]]
    for a, b in zip(p[:-1], p[1:]):
        n = max(1, int(np.ceil((b - a) / h_max - 1e-6)))
        out += list(a + (b - a) * np.arange(1, n + 1) / n)
    return np.array(out)


class TrackOnDecks:
    """Rail (Euler–Bernoulli, Hermite) on a support chain under every sleeper, ending on rigid
    ground off the bridge or on the deck below; decks simply supported (rigid supports), each a
    separate beam, so two decks are coupled only through the track.

    chain_bridge / chain_ground: lists of (k_N_per_m, mass_kg below the spring); the last mass 0.
    Sleepers at (j + 1/2)·spacing over [x_from, x_to]. A sleeper belongs to a deck when it lies
    strictly inside it. Deck mass per length includes any smeared mass the caller adds."""

    def __init__(self, rail_EI, rail_mu, spacing, x_from, x_to, decks, chain_bridge, chain_ground,
                 extra_rail_points=(), deck_points=(), h_rail=None, h_deck=0.3, offset=None):
        # Sleepers at offset + j·spacing (default offset spacing/2); offset 0 puts one on every
        # support of decks whose lengths are multiples of the spacing (TTB-2D's layout).
        self.spacing = spacing
        offset = spacing / 2 if offset is None else offset
        j0, j1 = int(np.floor((x_from - offset) / spacing)), int(np.ceil((x_to - offset) / spacing))
        self.sleepers = offset + np.arange(j0, j1 + 1) * spacing
        self.decks = decks  # list of dicts: x0, L, EI, mu
        h_rail = spacing / 2 if h_rail is None else h_rail
        self.rail_x = _mesh(list(self.sleepers) + list(extra_rail_points), h_rail)
        ndof = 0
        self.rail_w = np.arange(len(self.rail_x)) * 2
        ndof = 2 * len(self.rail_x)
        self.deck_x, self.deck_w, self.deck_t = [], [], []
        for d in decks:
            pts = [0.0, d["L"]] + [s - d["x0"] for s in self.sleepers if 0 < s - d["x0"] < d["L"]]
            pts += [p - d["x0"] for p in deck_points if 0 < p - d["x0"] < d["L"]]
            xs = _mesh(pts, h_deck)
            w = list(range(ndof, ndof + 2 * len(xs), 2))
            t = list(range(ndof + 1, ndof + 2 * len(xs), 2))
            w[0] = w[-1] = None  # rigid supports at both ends
            ndof += 2 * len(xs)
            self.deck_x.append(xs)
            self.deck_w.append(w)
            self.deck_t.append(t)
        rows, cols, kv, mv = [], [], [], []

        def add(i, j, k, m=0.0):
            if i is None or j is None:
                return
            rows.append(i), cols.append(j), kv.append(k), mv.append(m)

        for e in range(len(self.rail_x) - 1):
            l = self.rail_x[e + 1] - self.rail_x[e]
            dofs = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
            ke, me = hermite_k(rail_EI, l), hermite_m(rail_mu, l)
            for a in range(4):
                for b in range(4):
                    add(dofs[a], dofs[b], ke[a, b], me[a, b])
        for d, xs, w, t in zip(decks, self.deck_x, self.deck_w, self.deck_t):
            for e in range(len(xs) - 1):
                l = xs[e + 1] - xs[e]
                dofs = [w[e], t[e], w[e + 1], t[e + 1]]
                ke, me = hermite_k(d["EI"], l), hermite_m(d["mu"], l)
                for a in range(4):
                    for b in range(4):
                        add(dofs[a], dofs[b], ke[a, b], me[a, b])
        self.sleeper_deck = []
        self.sleeper_bottom = []
        self.sleeper_chain = []  # per sleeper: [(k, top DOF, bottom DOF)], rail downwards
        for s in self.sleepers:
            top = self.rail_dof(s)
            on = [i for i, d in enumerate(decks) if 0 < s - d["x0"] < d["L"]]
            chain = chain_bridge if on else chain_ground
            found = self.deck_dof(on[0], s) if on else None
            self.sleeper_deck.append(on[0] if on else None)
            links = []
            for k, m in chain:
                bottom = found
                if m > 0:
                    bottom = ndof
                    ndof += 1
                    add(bottom, bottom, 0.0, m)
                for i, j, sgn in ((top, top, 1), (bottom, bottom, 1), (top, bottom, -1), (bottom, top, -1)):
                    add(i, j, sgn * k)
                links.append((k, top, bottom))
                top = bottom
            self.sleeper_bottom.append(found)
            self.sleeper_chain.append(links)
        self.n = ndof
        self.K = sp.csc_matrix((kv, (rows, cols)), shape=(ndof, ndof))
        self.M = sp.csc_matrix((mv, (rows, cols)), shape=(ndof, ndof))
        keep = np.zeros(ndof, bool)
        keep[np.unique(rows)] = True
        self.keep = np.flatnonzero(keep)

    def rail_dof(self, x):
        i = int(np.argmin(np.abs(self.rail_x - x)))
        assert abs(self.rail_x[i] - x) < 1e-7, f"rail has no node at {x}"
        return int(self.rail_w[i])

    def deck_dof(self, d, x):
        xs = self.deck_x[d]
        i = int(np.argmin(np.abs(xs - (x - self.decks[d]["x0"]))))
        assert abs(xs[i] - (x - self.decks[d]["x0"])) < 1e-7, f"deck {d} has no node at {x}"
        return self.deck_w[d][i]

    def static(self, loads):
        """Displacements under downward point loads [(x_rail, P_N)] on rail nodes."""
        F = np.zeros(self.n)
        for x, P in loads:
            F[self.rail_dof(x)] -= P
        k = self.keep
        u = np.zeros(self.n)
        u[k] = spla.spsolve(self.K[k][:, k].tocsc(), F[k])
        return u

    def _deck_loads(self, u, d):
        dk = self.decks[d]
        F, xi = [], []
        for s, on, links in zip(self.sleepers, self.sleeper_deck, self.sleeper_chain):
            if on == d:
                k, top, bottom = links[-1]
                F.append(k * (u[bottom] - u[top]))  # > 0: compressed, pushes the deck down
                xi.append(s - dk["x0"])
        return np.array(F), np.array(xi), dk["L"]

    def deck_moment(self, u, d, x):
        """M(x) (N m, sagging positive) of deck d from the sleeper forces by statics:
        M = R_A ξ − Σ_{ξ_s < ξ} F_s (ξ − ξ_s)."""
        F, xi, L = self._deck_loads(u, d)
        r = x - self.decks[d]["x0"]
        RA = np.sum(F * (L - xi)) / L
        return RA * r - np.sum(F[xi < r] * (r - xi[xi < r]))

    def deck_shear(self, u, d, x):
        """dM/dx (N, M sagging positive) of deck d at x from the equilibrium of the forces the
        sleeper chains put on it (compression of the last spring pushes the deck down):
        V(x) = R_A − Σ_{x_s < x} F_s with R_A = Σ F_s (L − ξ_s)/L, ξ_s = x_s − x0."""
        dk = self.decks[d]
        F, xi = [], []
        for s, on, links in zip(self.sleepers, self.sleeper_deck, self.sleeper_chain):
            if on != d:
                continue
            k, top, bottom = links[-1]
            F.append(k * (u[bottom] - u[top]))  # > 0: compressed, pushes the deck down
            xi.append(s - dk["x0"])
        F, xi = np.array(F), np.array(xi)
        RA = np.sum(F * (dk["L"] - xi)) / dk["L"]
        return RA - F[xi < x - dk["x0"]].sum()

    def first_frequency_rad_per_s(self, n=4):
        """Lowest circular frequencies of the whole structure (shift-invert Lanczos)."""
        k = self.keep
        w2 = spla.eigsh(self.K[k][:, k].tocsc(), k=n, M=self.M[k][:, k].tocsc(), sigma=0.0, which="LM",
                        return_eigenvectors=False)
        return np.sqrt(np.sort(w2))


def ss_static_shear(x, a, L, P):
    """dM/dx (N) of a simply supported beam (M sagging positive) under a downward P at a:
    +R_A = P (L − a)/L left of the load, −R_B = −P a/L right of it."""
    return P * (L - a) / L if x < a else -P * a / L


def ss_frequency_rad_per_s(L, EI, mu, n=1):
    return (n * np.pi / L) ** 2 * np.sqrt(EI / mu)


def newmark_eigenvalues(omega, dt, beta, gamma):
    """Eigenvalues of the Newmark-β amplification matrix of the undamped oscillator
    ü + ω² u = 0 in the state (u, dt·u̇), with a_n = −ω² u_n (equilibrium enforced each step):
    u' = [(1 − (½ − β)Ω²) u + V] / (1 + βΩ²),  V' = V − Ω² [(1 − γ) u + γ u'],  Ω = ω dt."""
    O2 = (omega * dt) ** 2
    d = 1.0 + beta * O2
    A = np.array([[(1 - (0.5 - beta) * O2) / d, 1.0 / d], [0.0, 1.0]])
    A[1, 0] = -O2 * ((1 - gamma) + gamma * A[0, 0])
    A[1, 1] = 1.0 - O2 * gamma * A[0, 1]
    return np.linalg.eigvals(A)


def propagate_two_step(q0, q1, lam, n):
    """q_{k+1} = (λ1 + λ2) q_k − λ1 λ2 q_{k−1}: the displacement sequence of a linear two-state
    recurrence with eigenvalues λ, from two consecutive samples; returns n samples from q0."""
    s, p = float(np.real(lam[0] + lam[1])), float(np.real(lam[0] * lam[1]))
    out = np.empty(n)
    out[0], out[1] = q0, q1
    for k in range(2, n):
        out[k] = s * out[k - 1] - p * out[k - 2]
    return out


def sine_projection(W, sections_m, L, x0=0.0, n=1):
    """Modal coordinate of sin(nπx/L) from displacements at sections x_k = x0 + kL/N,
    k = 1..N−1 (discrete sine orthogonality: q_n = (2/N) Σ_k w_k sin(nπk/N), exact for modes
    below N, aliasing only from modes 2N ± n). W: (n_t, n_sections)."""
    xs = np.asarray(sections_m) - x0
    N = int(round(L / (xs[1] - xs[0])))
    assert np.allclose(xs, np.arange(1, N) * L / N), "sections must be the grid kL/N"
    return (2.0 / N) * W @ np.sin(n * np.pi * xs / L)


def log_decrement_damping(t, q):
    """Damping ratio from the logarithmic decrement of the positive peaks of q(t) (peaks located
    by a parabola through the three samples around each sample maximum):
    δ = ln(A_0 / A_N) / N, ζ = δ / √(4π² + δ²). Also returns the mean period (s)."""
    i = np.flatnonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:]) & (q[1:-1] > 0)) + 1
    amps, times = [], []
    for k in i:
        y0, y1, y2 = q[k - 1], q[k], q[k + 1]
        den = y0 - 2 * y1 + y2
        s = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        amps.append(y1 - 0.25 * (y0 - y2) * s)
        times.append(t[k] + s * (t[k + 1] - t[k]))
    amps, times = np.array(amps), np.array(times)
    N = len(amps) - 1
    delta = np.log(amps[0] / amps[-1]) / N
    return delta / np.sqrt(4 * np.pi**2 + delta**2), (times[-1] - times[0]) / N, N
