"""Independent reference solutions, derived here and not sharing code with ttbi."""
from __future__ import annotations

import numpy as np


def ss_beam_moving_forces(x, t, L, EI, mu, v, loads_N, entry_times_s, n_modes=60):
    """Undamped simply supported beam under constant downward forces P_i entering at t_i and
    crossing at speed v: closed-form modal series (Fryba). Returns w(x, t) (m, upward).

    Mode n: q'' + ω² q = -(2 P / (μ L)) sin(Ω τ) while 0 <= τ <= L/v, Ω = nπv/L, then free."""
    t = np.asarray(t, float)
    w = np.zeros_like(t)
    for n in range(1, n_modes + 1):
        om = (n * np.pi / L) ** 2 * np.sqrt(EI / mu)
        Om = n * np.pi * v / L
        phi = np.sin(n * np.pi * x / L)
        for P, t0 in zip(loads_N, entry_times_s):
            A = -2.0 * P / (mu * L)
            tau = t - t0
            te = L / v
            q = np.zeros_like(t)
            on = (tau >= 0) & (tau <= te)
            q[on] = A / (om**2 - Om**2) * (np.sin(Om * tau[on]) - Om / om * np.sin(om * tau[on]))
            qe = A / (om**2 - Om**2) * (np.sin(Om * te) - Om / om * np.sin(om * te))
            dqe = A / (om**2 - Om**2) * (Om * np.cos(Om * te) - Om * np.cos(om * te))
            off = tau > te
            s = tau[off] - te
            q[off] = qe * np.cos(om * s) + dqe / om * np.sin(om * s)
            w += q * phi
    return w


def ss_beam_static_point_load(x, a, L, EI, P):
    """Deflection (m, upward) at x of a simply supported beam under downward P at a."""
    b = L - a
    if x <= a:
        return -P * b * x * (L**2 - b**2 - x**2) / (6 * L * EI)
    return ss_beam_static_point_load(L - x, L - a, L, EI, P)


def beam_on_discrete_springs(EI, spacing, k_support, n_each_side, load_offset, P):
    """Static deflection (m, upward) under a downward point load P on a long free-free beam on
    springs k_support every `spacing` m, sleepers at ±(j + 1/2)·spacing, j < n_each_side, load at
    `load_offset` from the centre. Exact for Euler–Bernoulli: Hermite elements between every
    support and the load point reproduce the cubic solution between point forces."""
    xs = sorted(set(np.round(np.concatenate([(np.arange(-n_each_side, n_each_side) + 0.5) * spacing, [load_offset]]), 12)))
    xs = np.array(xs)
    n = len(xs)
    K = np.zeros((2 * n, 2 * n))
    for e in range(n - 1):
        l = xs[e + 1] - xs[e]
        c = EI / l**3
        ke = c * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                           [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
        idx = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        K[np.ix_(idx, idx)] += ke
    for i, x in enumerate(xs):
        if abs((x / spacing - 0.5) - round(x / spacing - 0.5)) < 1e-9:
            K[2 * i, 2 * i] += k_support
    F = np.zeros(2 * n)
    i0 = int(np.argmin(np.abs(xs - load_offset)))
    F[2 * i0] = -P
    u = np.linalg.solve(K, F)
    return u[2 * i0]


def winkler_deflection(EI, k_per_length, P):
    """Infinite beam on a continuous Winkler foundation: deflection under the load, P β / (2k)."""
    beta = (k_per_length / (4 * EI)) ** 0.25
    return -P * beta / (2 * k_per_length)


def series(*k):
    return 1.0 / sum(1.0 / x for x in k)


# The seed car (Table 1), typed here independently of ttbi's presets: L_E = 3.46 m from a bogie
# centre to the car end, L_v = 12.6 m between bogie centres, L_B = 2.2 m wheelbase.
SEED_CAR_MASS_KG = 22400.0 + 2 * 3520.0 + 4 * 1539.0
SEED_CAR_AXLES_FROM_FRONT_M = (3.46 - 1.1, 3.46 + 1.1, 3.46 + 12.6 - 1.1, 3.46 + 12.6 + 1.1)
GRAVITY_MPS2 = 9.81
SEED_WHEELSET_LOAD_N = SEED_CAR_MASS_KG * GRAVITY_MPS2 / 4
