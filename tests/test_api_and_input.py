"""The Python API contract (DESIGN §4) and the handling of bad input."""
import json
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import ttbi
from ttbi import CaseError


@pytest.fixture(scope="module")
def seed_result():
    return ttbi.simulate(ttbi.Case().with_speed_kmh(80.0))


def test_case_is_pure_picklable_data():
    c = ttbi.Case()
    assert pickle.loads(pickle.dumps(c)) == c
    c2 = c.with_speed_kmh(80)
    assert c2.train.speed_kmh == 80 and c.train.speed_kmh == 35.0
    assert ttbi.Case.from_dict({}) == c
    assert c.train.resolved_vehicles == (ttbi.Car(),) * 4


def test_dict_round_trip_of_a_rich_case():
    c = ttbi.Case(train=ttbi.Train(speed_kmh=50, vehicles=(ttbi.Car(body_mass_kg=20000.0), ttbi.SprungMass(length_m=3.0),
                                                             ttbi.MovingForce(axle_loads_N=(1e5, 2e5), axle_offsets_m=(0, 2.5)))),
                  track=ttbi.Track(preset="ballastless"), bridge=ttbi.Bridge(spans_m=(20.0, 25.0), support_vertical_stiffness_N_per_m=1e10),
                  solver=ttbi.Solver(contact="linear", contact_stiffness_N_per_m=1e9), output=ttbi.Output(sections_m=(5.0, 30.0)))
    d = c.to_dict()
    json.dumps(d)  # plain data
    assert ttbi.Case.from_dict(d) == c


def test_load_case_with_the_fixed_keys(tmp_path):
    p = tmp_path / "case.toml"
    p.write_text(textwrap.dedent("""
        [train]
        preset = "cat_linh_ha_dong"
        cars = 4
        speed_kmh = 35.0
        [track]
        preset = "ballasted"
        [bridge]
        spans_m = [30.0]
        E_Pa = 3.45e10
        I_m4 = 1.22126
        mass_per_length_kg_per_m = 11634.0
        damping_ratio = 0.01
        [irregularity]
        type = "smooth"
        [solver]
        dt_s = 0.001
        contact = "hertz"
        approach_m = 30.0
        departure_m = 30.0
        [output]
        sections_m = [15.0]
    """))
    c = ttbi.load_case(p)
    assert c == ttbi.Case(output=ttbi.Output(sections_m=(15.0,)))
    (tmp_path / "empty.toml").write_text("")
    assert ttbi.load_case(tmp_path / "empty.toml") == ttbi.Case()


def test_result_contract(seed_result):
    r = seed_result
    n_t = r.t.size
    assert n_t == r.n_steps + 1 and abs(r.t[-1] - r.n_steps * 1e-3) < 1e-9
    assert r.contact_force.shape == (n_t, 16)
    assert r.bridge.displacement(x=15.0).shape == (n_t,)
    assert r.bridge.acceleration(x=15.0).shape == (n_t,)
    assert r.vehicle.displacement().shape == (n_t, 40)
    assert r.vehicle.acceleration("vehicle0.body_z").shape == (n_t,)
    assert r.vehicle.body_acceleration.shape == (n_t, 4)
    # The deck goes down under the train (upward positive).
    assert r.bridge.displacement(15.0).min() < -1e-3
    with pytest.raises(KeyError, match="recorded"):
        r.bridge.displacement(x=11.0)
    s = r.summary()
    assert set(s) >= {"speed_kmh", "dt_s", "n_steps", "n_dof", "wall_time_s", "spans", "contact", "vehicles"}
    assert set(s["spans"][0]) >= {"index", "x_start_m", "length_m", "midspan_max_deflection_m", "midspan_max_abs_acceleration_mps2"}
    assert set(s["contact"]) >= {"max_force_N", "min_force_N", "loss_of_contact", "loss_time_s"}
    assert set(s["vehicles"]) >= {"max_abs_body_acceleration_mps2"}
    assert isinstance(s["n_steps"], int) and isinstance(s["contact"]["loss_of_contact"], bool)
    assert s["spans"][0]["midspan_max_deflection_m"] > 0
    json.dumps(s)


def test_repeated_runs_are_bit_identical(seed_result):
    again = ttbi.simulate(ttbi.Case().with_speed_kmh(80.0))
    assert np.array_equal(again.contact_force, seed_result.contact_force)
    assert np.array_equal(again.bridge.acceleration(15.0), seed_result.bridge.acceleration(15.0))


@pytest.mark.parametrize("make, field", [
    (lambda: ttbi.Case(train=ttbi.Train(speed_kmh=-5.0)), "train.speed_kmh"),
    (lambda: ttbi.Case(train=ttbi.Train(cars=0)), "train.cars"),
    (lambda: ttbi.Case(train=ttbi.Train(preset="eurostar")), "train.preset"),
    (lambda: ttbi.Case(train=ttbi.Train(car=ttbi.Car(wheelset_mass_kg=0.0))), "train.car.wheelset_mass_kg"),
    (lambda: ttbi.Case(train=ttbi.Train(vehicles=(ttbi.SprungMass(mass_kg=-1.0),))), "train.vehicles[0].mass_kg"),
    (lambda: ttbi.Case(train=ttbi.Train(vehicles=(ttbi.MovingForce(axle_loads_N=(1.0, 2.0), axle_offsets_m=(0.0,)),))), "train.vehicles[0].axle_loads_N"),
    (lambda: ttbi.Case(track=ttbi.Track(pad_stiffness_N_per_m=0.0)), "track.pad_stiffness_N_per_m"),
    (lambda: ttbi.Case(track=ttbi.Track(ballast_damping_Ns_per_m=-1.0)), "track.ballast_damping_Ns_per_m"),
    (lambda: ttbi.Case(track=ttbi.Track(preset="slab")), "track.preset"),
    (lambda: ttbi.Case(bridge=ttbi.Bridge(spans_m=())), "bridge.spans_m"),
    (lambda: ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0, -1.0))), "bridge.spans_m[1]"),
    (lambda: ttbi.Case(bridge=ttbi.Bridge(damping_ratio=-0.01)), "bridge.damping_ratio"),
    (lambda: ttbi.Case(solver=ttbi.Solver(dt_s=0.0)), "solver.dt_s"),
    (lambda: ttbi.Case(solver=ttbi.Solver(contact="spring")), "solver.contact"),
    (lambda: ttbi.Case(solver=ttbi.Solver(newmark_beta=0.1)), "solver.newmark_beta"),
    (lambda: ttbi.Case(output=ttbi.Output(sections_m=(40.0,))), "output.sections_m[0]"),
    (lambda: ttbi.Case(irregularity=ttbi.Irregularity(type="fractal")), "irregularity.type"),
])
def test_bad_fields_name_themselves(make, field):
    with pytest.raises(CaseError) as e:
        make()
    assert field in str(e.value)


@pytest.mark.parametrize("d, needle", [
    ({"trian": {}}, "case.trian: unknown key; known keys: train, track"),
    ({"train": {"sped_kmh": 3}}, "train.sped_kmh: unknown key"),
    ({"bridge": {"E_Pa": "big"}}, "bridge.E_Pa = 'big': must be a number"),
    ({"train": {"vehicles": [{"type": "tram"}]}}, "train.vehicles[0].type = 'tram'"),
    ({"train": {"vehicles": [{"type": "sprung_mass", "mas_kg": 1.0}]}}, "train.vehicles[0].mas_kg: unknown key"),
    ({"train": {"car": {"body_mass_kg": True}}}, "train.car.body_mass_kg = True: must be a number"),
    ({"solver": []}, "solver: must be a table"),
    ({"output": {"sections_m": 15.0}}, "output.sections_m = 15.0: must be a list of numbers"),
    ({"output": {"full_field": "yes"}}, "output.full_field = 'yes': must be true or false"),
    ({"train": {"vehicles": [{"type": "moving_force", "axle_loads_N": "big"}]}}, "train.vehicles[0].axle_loads_N = 'big': must be a list of numbers"),
    ({"irregularity": {"type": "samples", "x_m": ["a", "b"], "r_m": [0, 0]}}, "irregularity.x_m[0] = 'a': must be a number"),
    ({"irregularity": {"type": "samples", "file": 3}}, "irregularity.file = 3: must be a path"),
    ({"irregularity": {"shapes": {"type": "dip"}}}, "irregularity.shapes = {'type': 'dip'}: must be a list of tables"),
])
def test_case_file_errors_name_the_key_path(d, needle):
    with pytest.raises(CaseError) as e:
        ttbi.Case.from_dict(d)
    assert needle in str(e.value)


def test_irregularity_samples_are_checked_before_running(tmp_path):
    short = ttbi.Irregularity(type="samples", x_m=(0.0, 10.0), r_m=(0.0, 0.0))
    with pytest.raises(CaseError, match="missing"):
        ttbi.simulate(ttbi.Case(irregularity=short))
    with pytest.raises(CaseError, match="strictly increasing"):
        ttbi.simulate(ttbi.Case(irregularity=ttbi.Irregularity(type="samples", x_m=(0.0, 0.0, 1.0), r_m=(0, 0, 0))))
    with pytest.raises(CaseError, match="cannot be read"):
        ttbi.simulate(ttbi.Case(irregularity=ttbi.Irregularity(type="samples", file=str(tmp_path / "nope.csv"))))
    f = tmp_path / "p.csv"
    f.write_text("x_m,r_m\n-200,0\n0,0.001\nabc,1\n")
    with pytest.raises(CaseError, match="line 4"):
        ttbi.simulate(ttbi.Case(irregularity=ttbi.Irregularity(type="samples", file=str(f))))


def test_core_errors_arrive_as_python_exceptions():
    with pytest.raises(ValueError, match="model spec"):
        ttbi._core.simulate("{}")
    spec = ttbi.build_spec(ttbi.Case())
    spec["vehicles"][0]["body_mass_kg"] = -1.0
    with pytest.raises(ValueError, match=r"vehicles\[0\].body_mass_kg = -1"):
        ttbi._core.simulate(json.dumps(spec))
    spec = ttbi.build_spec(ttbi.Case())
    spec["decks"][0]["supports"] = spec["decks"][0]["supports"][:1]
    with pytest.raises(ValueError, match="mechanism"):
        ttbi._core.simulate(json.dumps(spec))


def test_progress_callback_and_its_errors():
    calls = []
    ttbi.simulate(ttbi.Case(train=ttbi.Train(cars=1, speed_kmh=80)), progress=lambda s, n: calls.append((s, n)))
    assert calls and calls[-1][0] == calls[-1][1]

    def boom(s, n):
        raise ZeroDivisionError("from the callback")
    with pytest.raises(ZeroDivisionError, match="from the callback"):
        ttbi.simulate(ttbi.Case(train=ttbi.Train(cars=1, speed_kmh=80)), progress=boom)


def test_ctrl_c_stops_a_run_cleanly():
    code = textwrap.dedent("""
        import os, signal, threading, warnings, ttbi
        warnings.simplefilter("ignore")
        threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        try:
            ttbi.simulate(ttbi.Case(solver=ttbi.Solver(dt_s=1e-4)))
            print("finished")
        except KeyboardInterrupt:
            print("interrupted cleanly")
    """)
    # Start the child as from a terminal: a parent started in the background by a non-interactive
    # shell (as CI may be) has SIGINT ignored, which children inherit.
    import signal
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert "interrupted cleanly" in out.stdout, out.stderr


def test_contact_resolution_warning_only_where_the_excitation_reaches_the_contact_mode():
    """The 1 ms seed dt resolves the ~183 Hz wheel-on-rail contact mode with ~5.5 steps; that
    matters only where the profile excites it. Smooth and FRA tracks (shortest wavelength
    1.524 m: 15 Hz at 80 km/h) give no warning; a 0.1 m dip (2v/L = 444 Hz) does, and a dt of
    0.5 ms (10.9 steps per period) silences it."""
    import warnings
    one_car = ttbi.Train(cars=1, speed_kmh=80)
    for irr in (ttbi.Irregularity(), ttbi.Irregularity(type="fra", fra_class=6, seed=1)):
        with warnings.catch_warnings():
            warnings.simplefilter("error", ttbi.ResolutionWarning)
            ttbi.simulate(ttbi.Case(train=one_car, irregularity=irr))
    dip = ttbi.Irregularity(shapes=(ttbi.Dip(x0_m=14.0, length_m=0.1, depth_m=5e-4),))
    with pytest.warns(ttbi.ResolutionWarning, match="steps per period"):
        ttbi.simulate(ttbi.Case(train=one_car, irregularity=dip))
    with warnings.catch_warnings():
        warnings.simplefilter("error", ttbi.ResolutionWarning)
        ttbi.simulate(ttbi.Case(train=one_car, irregularity=dip, solver=ttbi.Solver(dt_s=5e-4)))


def test_divergence_names_time_step_and_wheelset():
    """A contact Newton that cannot converge (here: an unreachable tolerance in the time loop)
    raises a RuntimeError naming the time, the step and the wheelset, not a crash; so does a
    failing static equilibrium (no iterations allowed)."""
    spec = ttbi.build_spec(ttbi.Case(train=ttbi.Train(cars=1, speed_kmh=80)))
    spec["solver"]["newton_tolerance"] = 1e-300
    with pytest.raises(RuntimeError, match=r"at t = 0\.001000 s \(step 1\), wheelset \d+: contact Newton did not converge"):
        ttbi._core.simulate(json.dumps(spec))
    spec = ttbi.build_spec(ttbi.Case(train=ttbi.Train(cars=1, speed_kmh=80)))
    spec["solver"]["newton_max_iterations"] = 0
    with pytest.raises(RuntimeError, match=r"static equilibrium: contact Newton failed at wheelset \d+"):
        ttbi._core.simulate(json.dumps(spec))
