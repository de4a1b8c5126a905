"""Study (issue 33): can a tail block step in O(m) instead of O(m²) a step? The moving window's
reduced tail (docs/model.md §6) keeps a block's interior in its fixed-interface modes and
truncates them by reach (Galerkin: the modes left out are held at zero); its step costs one dense
product by H = Â_II⁻¹ a block, O(m²). The interior's own Newmark recurrence (the boundary held at
zero) is diagonalized by its eigen-coordinates, 2m of them for the state (η, η̇), in which a step
would cost O(m) per probe and boundary DOF. This compares the two truncations at the same budget
against the full physical model.

The model: 3 × 30 m seed spans (`ttbi.Case`, the coupled track and decks without vehicles), dt
2 ms, average acceleration. Static point loads of 4 × 100 kN on the rail over the middle deck are
released at t = 0; the full model runs 1.5 s (the loads have "passed"), then the middle deck and
the track over it (cut at the joints: its rail end nodes the boundary, 4 DOFs) is reduced
Craig–Bampton style (constraint modes plus all 496 fixed-interface modes) and each variant runs
on from the state at that moment:

* every mode kept: the full model in other coordinates (the check of the set-up);
* (a) Galerkin: the modes of least reach at the deck's midspan (deflection and acceleration over
  their peaks, amplitude √(η² + (η̇/ω)²) as the tail's rule) left out while their reach summed
  stays within the budget; the accelerations made consistent on the rows kept;
* (b) eigen-coordinates: the interior's state [Ω η; η̇] in the eigenvectors of its recurrence (the
  2m × 2m step matrix with the boundary held at zero, balanced), the coordinates of least reach
  (a conjugate pair together) left out within the same budget. The coupled step is that of the
  whole model followed by the projection onto the coordinates kept — the same as stepping the
  kept coordinates alone with the boundary's inputs (the boundary's within-step system uses the
  whole interior's H either way); η̈ from the interior's rows of the equation of motion.

Printed: the coordinates kept and the worst error of the middle deck's midspan deflection and
acceleration histories over their peaks, per budget.

    python benches/study_tail_eigencoordinates.py [steps] [budgets]   # 2000 steps; 1e-5,1e-7,1e-9,0
"""
import sys
import time

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as spl

import ttbi
from ttbi.fe.modes import _as_sparse, model_of

DT, BETA, GAMMA = 2e-3, 0.25, 0.5
A0, A1, A2 = 1 / (BETA * DT**2), GAMMA / (BETA * DT), 1 / (BETA * DT)
A3, A4, A5 = 1 / (2 * BETA) - 1, GAMMA / BETA - 1, DT / 2 * (GAMMA / BETA - 2)
JOIN_S = 1.5


def newmark(M, K, C, u, v, a, probe, steps, project=None):
    """Average acceleration from (u, v, a); probe(u, a) -> (deflection, acceleration) each step."""
    lu = spl.splu(sp.csc_matrix(K + A0 * M + A1 * C))
    out = np.empty((steps + 1, 2))
    out[0] = probe(u, a)
    for s in range(steps):
        un = lu.solve(M @ (A0 * u + A2 * v + A3 * a) + C @ (A1 * u + A4 * v + A5 * a))
        an = A0 * (un - u) - A2 * v - A3 * a
        v = v + DT * ((1 - GAMMA) * a + GAMMA * an)
        u, a = un, an
        if project is not None:
            u, v, a = project(u, v, a)
        out[s + 1] = probe(u, a)
    return out, (u, v, a)


def drop_within(score, budget, partner=None):
    """Indices to leave out: least score first while the sum stays within the budget (a pair
    together: partner[k] is k's conjugate)."""
    order = np.argsort(score)
    out = set(order[np.cumsum(score[order]) <= budget].tolist())
    if partner is not None:
        out = {k for k in out if partner[k] in out}
    return np.array(sorted(out), int)


def main(steps, budgets):
    case = ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * 3), solver=ttbi.Solver(dt_s=DT)).with_speed_kmh(80.0)
    raw = model_of(case).matrices("coupled")
    M, K, C = (sp.csc_matrix(_as_sparse(raw[k])) for k in ("M", "K", "C"))
    x, kind = np.asarray(raw["dof_x"]), list(raw["dof_kind"])
    n = len(x)
    block = [i for i in range(n) if kind[i].startswith("deck1")
             or (not kind[i].startswith("deck") and 30.0 - 1e-9 <= x[i] < 60.0 - 1e-9)]
    inside = np.zeros(n, bool)
    inside[block] = True
    pattern = (abs(K) + abs(M) + abs(C)).tocsr()
    bnd = [i for i in block if np.any(~inside[pattern[i].indices])]
    intr = [i for i in block if i not in set(bnd)]
    rest = list(np.where(~inside)[0])
    ix = np.ix_
    Kd, Md = K.toarray(), M.toarray()
    w2, Phi = sl.eigh(Kd[ix(intr, intr)], Md[ix(intr, intr)])
    Psi = -np.linalg.solve(Kd[ix(intr, intr)], Kd[ix(intr, bnd)])
    m, nr = len(intr), len(rest) + len(bnd)
    T = np.zeros((n, nr + m))
    T[rest + bnd, np.arange(nr)] = 1.0
    T[ix(intr, range(len(rest), nr))] = Psi
    T[ix(intr, range(nr, nr + m))] = Phi
    Ts = sp.csc_matrix(T)
    Mr, Kr, Cr = (np.asarray((Ts.T @ Z @ Ts).todense()) for Z in (M, K, C))
    is_deck1_w = np.array([k == "deck1_w" for k in kind])
    mid = int(np.argmin(np.abs(x - 45.0) + 1e9 * ~is_deck1_w))
    rail_w = np.array([k == "rail_w" for k in kind])
    f = np.zeros(n)
    for xa in (40.0, 42.5, 47.5, 50.0):
        f[int(np.argmin(np.abs(x - xa) + 1e9 * ~rail_w))] = -1e5
    u0 = spl.spsolve(K, f)
    a0 = spl.spsolve(M, -(K @ u0))
    _, (uj, vj, aj) = newmark(M, K, C, u0, np.zeros(n), a0, lambda u, a: (u[mid], a[mid]), int(JOIN_S / DT))
    ref, _ = newmark(M, K, C, uj, vj, aj, lambda u, a: (u[mid], a[mid]), steps)
    peaks = np.abs(ref).max(0)
    print(f"{len(block)} DOFs in the block ({len(bnd)} boundary, {m} modes up to "
          f"{np.sqrt(w2.max()) / 2 / np.pi / 1e3:.0f} kHz); {steps} steps after {JOIN_S} s; midspan peaks "
          f"{peaks[0]:.3e} m, {peaks[1]:.3e} m/s2")

    def reduced(u):
        q = np.zeros(nr + m)
        q[:nr] = u[rest + bnd]
        q[nr:] = Phi.T @ (Md[ix(intr, intr)] @ (u[intr] - Psi @ u[bnd]))
        return q

    q, qv, qa = reduced(uj), reduced(vj), reduced(aj)
    errors = lambda out: np.abs(out - ref).max(0) / peaks  # noqa: E731
    Ir = np.arange(nr, nr + m)
    pm = T[mid, nr:]  # the midspan's deflection per mode
    w = np.sqrt(w2)
    # The interior's recurrence on [Ω η; η̇] with the boundary held at zero (M_II = I, K_II = Ω²).
    Mii, Cii, Kii = Mr[ix(Ir, Ir)], Cr[ix(Ir, Ir)], Kr[ix(Ir, Ir)]
    H = np.linalg.inv(Kii + A0 * Mii + A1 * Cii)
    I, Z = np.eye(m), np.zeros((m, m))
    acc_of = np.vstack([np.hstack([I, Z]), np.hstack([Z, I]), np.hstack([-Kii, -Cii])])  # (η, η̇) -> (η, η̇, η̈)
    Y = H @ np.hstack([A0 * Mii + A1 * Cii, A2 * Mii + A4 * Cii, A3 * Mii + A5 * Cii])
    Aa = A0 * (Y - np.hstack([I, Z, Z])) - np.hstack([Z, A2 * I, A3 * I])
    Av = np.hstack([Z, I, Z]) + DT * ((1 - GAMMA) * np.hstack([Z, Z, I]) + GAMMA * Aa)
    step2 = (np.vstack([Y, Av]) @ acc_of)
    scale = np.concatenate([w, np.ones(m)])
    lam, W = np.linalg.eig(scale[:, None] * step2 / scale[None, :])
    Winv = np.linalg.inv(W)
    partner = np.array([int(np.argmin(np.abs(lam - np.conj(lk)))) for lk in lam])
    print(f"eigen-coordinates: {2 * m}, largest |λ| {np.abs(lam).max():.9f}, cond(W) {np.linalg.cond(W):.1f}")
    xi = Winv @ np.concatenate([w * q[Ir], qv[Ir]])
    xi_d = pm @ (W[:m] / w[:, None])
    xi_a = pm @ (-(w[:, None] * W[:m]) - Cii @ W[m:])
    xi_score = np.maximum(np.abs(xi * xi_d) / peaks[0], np.abs(xi * xi_a) / peaks[1])
    amp = np.sqrt(q[nr:] ** 2 + (qv[nr:] / w) ** 2)
    y_score = np.maximum(np.abs(amp * pm) / peaks[0], np.abs(np.maximum(w2 * amp, np.abs(qa[nr:])) * pm) / peaks[1])
    probe = lambda u, a: (T[mid] @ u, T[mid] @ a)  # noqa: E731
    print("| budget | (a) Galerkin: modes kept | deflection | acceleration | (b) eigen-coordinates kept (pairs) "
          "| deflection | acceleration |")
    print("|---|---|---|---|---|---|---|")
    for budget in budgets:
        t0 = time.perf_counter()
        keep = np.setdiff1d(np.arange(m), drop_within(y_score, budget))
        sel = np.concatenate([np.arange(nr), nr + keep])
        Mg, Kg, Cg = (sp.csc_matrix(Z_[ix(sel, sel)]) for Z_ in (Mr, Kr, Cr))
        ag = spl.spsolve(Mg, -(Kg @ q[sel]) - (Cg @ qv[sel]))
        Tg = T[:, sel]
        ea = errors(newmark(Mg, Kg, Cg, q[sel], qv[sel], ag, lambda u, a, tg=Tg: (tg[mid] @ u, tg[mid] @ a), steps)[0])
        kept = np.setdiff1d(np.arange(2 * m), drop_within(xi_score, budget, partner))
        proj = (W[:, kept] @ Winv[kept]).real

        def project(u, v, a, proj=proj):
            s = proj @ np.concatenate([w * u[Ir], v[Ir]])
            u, v, a = u.copy(), v.copy(), a.copy()
            u[Ir], v[Ir] = s[:m] / w, s[m:]
            a[Ir] = -(Mr[Ir, :nr] @ a[:nr] + Cr[Ir] @ v + Kr[Ir] @ u)
            return u, v, a

        eb = errors(newmark(sp.csc_matrix(Mr), sp.csc_matrix(Kr), sp.csc_matrix(Cr), *project(q, qv, qa), probe,
                            steps, project)[0])
        print(f"| {budget:g} | {len(keep)} of {m} | {ea[0]:.1e} | {ea[1]:.1e} | {len(kept) // 2} of {m} | "
              f"{eb[0]:.1e} | {eb[1]:.1e} |  ({time.perf_counter() - t0:.0f} s)", flush=True)


if __name__ == "__main__":
    args = sys.argv[1:]
    main(int(args[0]) if args else 2000,
         [float(b) for b in args[1].split(",")] if len(args) > 1 else [1e-5, 1e-7, 1e-9, 0.0])
