"""Wheel–rail contact: loss of contact against an independent ODE, complementarity of the
recorded forces and penetrations, and the laws compared with each other."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import ttbi

G_MPS2 = 9.81
# Seed Table 1 car, typed here: body 22 400 kg, two bogies 3 520 kg, four wheelsets 1 539 kg.
SEED_WHEELSET_LOAD_N = (22400.0 + 2 * 3520.0 + 4 * 1539.0) * G_MPS2 / 4


def hertz_coefficient(wheel_radius_m):
    """Zhai: per wheel δ = G Q^(2/3), G = 4.57e-8 R^-0.149 m/N^(2/3); a 2D wheelset has two
    wheels, so F = 2 (δ/G)^1.5 and C_H = 2 G^-1.5 (N/m^1.5). Written out independently of ttbi."""
    g = 4.57e-8 * wheel_radius_m ** -0.149
    return 2.0 * g ** -1.5


@pytest.mark.parametrize("radius_m", [0.42, 0.46, 0.3])
def test_the_hertz_coefficient_used_in_runs_is_zhais(radius_m):
    """The coefficient the core uses (ttbi.resolve reads it from the built model) against the
    formula above: equal to round-off (1e-12 relative), and the default linear stiffness is the
    Hertz tangent 1.5 C_H^(2/3) Q^(1/3) at the static wheelset load Q of the seed car."""
    facts = ttbi.resolve(ttbi.Case(solver=ttbi.Solver(wheel_radius_m=radius_m)))
    c = facts["hertz_coefficient_N_per_m1_5"]
    assert abs(c - hertz_coefficient(radius_m)) <= 1e-12 * c
    k = 1.5 * hertz_coefficient(radius_m) ** (2 / 3) * SEED_WHEELSET_LOAD_N ** (1 / 3)
    for kc, q in zip(facts["contact_stiffness_N_per_m"], facts["wheel_static_load_N"]):
        assert abs(q - SEED_WHEELSET_LOAD_N) <= 1e-9 * q
        assert abs(kc - k) <= 1e-9 * k


def cosine_dip(x, x0, length, depth):
    """r(x) = -(depth/2)(1 - cos(2π(x - x0)/length)) on [x0, x0 + length], else 0 (m)."""
    x = np.asarray(x, float)
    inside = (x >= x0) & (x <= x0 + length)
    return np.where(inside, -(depth / 2) * (1 - np.cos(2 * np.pi * (x - x0) / length)), 0.0)


def test_moving_mass_flies_over_a_dip_like_the_ode():
    """A 1000 kg mass on a Hertz contact rolls at 20 m/s over a 2 mm, 1 m cosine dip on rigid
    ground. Since v²|r''| = 15.8 m/s² > g at the dip's start, it leaves the surface. Reference:
    m z'' = C_H max(r - z, 0)^1.5 - m g integrated by DOP853 (rtol 1e-11) with event location.
    Tolerance: loss and landing times within 2 dt (the recorded loss is known to one step)."""
    v, m, app, x0 = 20.0, 1000.0, 20.0, -10.0
    dt = 1e-4
    x = np.arange(-40.0, 80.0, 0.005)
    r = cosine_dip(x, x0, 1.0, 2e-3)
    case = ttbi.Case(train=ttbi.Train(speed_kmh=v * 3.6, vehicles=(ttbi.MovingMass(mass_kg=m),)),
                     track=ttbi.Track(preset="none"),
                     irregularity=ttbi.Irregularity(type="samples", x_m=tuple(x), r_m=tuple(r)),
                     solver=ttbi.Solver(dt_s=dt, approach_m=app, departure_m=1.0))
    res = ttbi.simulate(case)
    f, t = res.contact_force[:, 0], res.t
    assert f.min() >= 0.0
    lost = f <= 0
    i0 = int(np.argmax(lost))
    i1 = i0 + int(np.argmax(~lost[i0:]))

    C = hertz_coefficient(0.42)
    rr = lambda xx: float(cosine_dip(xx, x0, 1.0, 2e-3))
    def rhs(tt, s):
        delta = rr(-app + v * tt) - s[0]
        return [s[1], (C * max(delta, 0.0) ** 1.5 - m * 9.81) / m]
    leave = lambda tt, s: rr(-app + v * tt) - s[0]
    leave.direction = -1
    land = lambda tt, s: rr(-app + v * tt) - s[0]
    land.direction = 1
    ds = (m * 9.81 / C) ** (2 / 3)
    sol = solve_ivp(rhs, (0.45, 0.56), [-ds, 0.0], rtol=1e-11, atol=1e-14, max_step=2e-5, events=[leave, land], method="DOP853")
    t_leave, t_land = sol.t_events[0][0], sol.t_events[1][0]
    print(f"loss: ttbi {t[i0]:.5f}-{t[i1]:.5f} s, ODE {t_leave:.5f}-{t_land:.5f} s")
    assert abs(t[i0] - t_leave) <= 2 * dt
    assert abs(t[i1] - t_land) <= 2 * dt
    s = res.summary()
    assert s["contact"]["loss_of_contact"] is True
    assert s["contact"]["min_force_N"] == 0.0
    assert abs(s["contact"]["loss_time_s"] - lost[1:].sum() * dt) < 1e-12


def wheel_dof_columns(res):
    return [k for k, n in enumerate(res.vehicle.dof_names) if ".wheelset" in n]


@pytest.mark.parametrize("law", ["hertz", "linear"])
def test_seed_train_over_a_dip_loses_contact_with_complementarity(law):
    """The seed train at 80 km/h over a 3 mm, 0.5 m dip at midspan. Forces are never negative,
    contact is lost, and on every recorded step the force equals the law at the recorded
    penetration δ = u_rail + r - z_w (zero where δ <= 0) to the Newton tolerance (1e-10 of the
    train weight, plus rounding of δ: 1e-6 of the static load)."""
    x = np.arange(-150.0, 200.0, 0.01)
    r = cosine_dip(x, 14.0, 0.5, 3e-3)
    case = ttbi.Case(train=ttbi.Train(speed_kmh=80.0), irregularity=ttbi.Irregularity(type="samples", x_m=tuple(x), r_m=tuple(r)),
                     solver=ttbi.Solver(contact=law))
    res = ttbi.simulate(case)
    f = res.contact_force
    assert f.min() >= 0.0
    assert res.summary()["contact"]["loss_of_contact"]
    zw = res.vehicle.displacement()[:, wheel_dof_columns(res)]
    delta = res.rail_displacement + res.irregularity - zw
    q = SEED_WHEELSET_LOAD_N
    if law == "hertz":
        expected = hertz_coefficient(0.42) * np.maximum(delta, 0.0) ** 1.5
    else:
        k = 1.5 * hertz_coefficient(0.42) ** (2 / 3) * q ** (1 / 3)
        expected = k * np.maximum(delta, 0.0)
    err = np.abs(f - expected).max()
    print(f"{law}: max |F - law(δ)| = {err:.3e} N, lost steps {int((f == 0).sum())}")
    assert err < 1e-6 * q
    assert np.all(f[delta <= 0] == 0.0)


def test_linear_and_bonded_agree_while_in_contact():
    """On a smooth track no wheel lifts, so `linear` and `bonded` with the same k_C solve the
    same equations: identical to round-off."""
    base = ttbi.Case(train=ttbi.Train(speed_kmh=80.0, cars=1))
    a = ttbi.simulate(base.replace(solver=ttbi.Solver(contact="linear")))
    b = ttbi.simulate(base.replace(solver=ttbi.Solver(contact="bonded")))
    assert a.contact_force.min() > 0
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(a.bridge.displacement(15.0), b.bridge.displacement(15.0), rtol=1e-12, atol=1e-18)


def test_hertz_and_its_tangent_linearization_agree_on_a_smooth_track():
    """Linear contact at the Hertz tangent stiffness is the first-order expansion of Hertz about
    the static load; on a smooth track force changes are < 3 % of it, so the deck response
    agrees to < 0.1 % of its peak (the contact spring is 20× stiffer than the track)."""
    base = ttbi.Case(train=ttbi.Train(speed_kmh=80.0))
    h = ttbi.simulate(base)
    l = ttbi.simulate(base.replace(solver=ttbi.Solver(contact="linear")))
    dh, dl = h.bridge.displacement(15.0), l.bridge.displacement(15.0)
    assert np.abs(dh - dl).max() < 1e-3 * np.abs(dh).max()


def test_truncated_unit_load_columns_do_not_change_results():
    """The stepper stores each unit-load response K̂⁻¹e_d only where it exceeds 1e-13 of its
    peak. Against no truncation, on the seed train over FRA class 6 with a dip (loss of contact):
    deck, contact and vehicle histories agree to 1e-9 of their peaks (round-off accumulated over
    7 000 steps; the dropped entries are 1e-13 of the peak)."""
    import json
    case = ttbi.Case(train=ttbi.Train(speed_kmh=80.0),
                     irregularity=ttbi.Irregularity(type="fra", fra_class=6, seed=2, shapes=({"type": "dip", "x0_m": 14.0, "length_m": 0.5, "depth_m": 0.003},)))
    spec = ttbi.build_spec(case)
    a = ttbi._core.simulate(json.dumps(spec))
    spec["solver"]["response_drop_tolerance"] = 0.0
    b = ttbi._core.simulate(json.dumps(spec))
    assert a["info"]["columns_computed"] == b["info"]["columns_computed"]
    for k in ("section_displacement", "section_acceleration", "contact_force", "vehicle_acceleration"):
        scale = np.abs(b[k]).max()
        assert np.abs(a[k] - b[k]).max() <= 1e-9 * scale, k
    assert (a["contact_force"] == 0).sum() > 0
