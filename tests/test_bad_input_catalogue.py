"""The bad-input catalogue (issue 12, "runs that cannot hurt").

Every entry is a bad input a user can give ttbi through one of its three doors, with the
behaviour the user must get:

* the API (``ttbi.Case(...)``, ``ttbi.simulate``): a ``ttbi.CaseError`` whose message names the
  field (its key path), the value and what is allowed, raised before any computation;
* case files (``ttbi.load_case``): the same, with the key path as written in the file;
* the command line (``python -m ttbi.cli run``): exit code 2, the key named on stderr, no
  traceback, nothing written.

Entries that fail today are marked ``xfail(strict=True, reason="needs guard: ...")``: the mark
comes off when the guard lands (a strict xfail that starts passing fails the suite, so a mark
cannot outlive its guard). Inputs that would abort the interpreter or eat the machine's memory
today run in a child process with an address-space limit and a timeout (``_run_guarded``).

The allowed ranges are stated here, independently of ttbi's validators: ``ZERO_ALLOWED`` lists
the quantities for which 0 is physical (dampings, lengths that may vanish), ``ANY_SIGN`` those
that may be negative. Everything else must be > 0. Every quantity must be finite.
"""
from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import textwrap

import pytest

import ttbi
from ttbi import CaseError

# ----------------------------------------------------------------------------- helpers
NAN, INF = float("nan"), float("inf")


def needs_guard(reason: str):
    return pytest.mark.xfail(reason=f"needs guard: {reason}", strict=True)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, (int,)):
        return str(v)
    if isinstance(v, str):
        return '"' + v + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def _assert_names(msg: str, *needles: str) -> None:
    for n in needles:
        assert n in msg, f"{n!r} not in the error message {msg!r}"


def _run_cli(tmp_path, toml_text=None, args=(), timeout=60):
    """``python -m ttbi.cli run [case.toml] --out OUT ...`` in a child process."""
    argv = [sys.executable, "-m", "ttbi.cli", "run"]
    if toml_text is not None:
        case = tmp_path / "case.toml"
        case.write_text(toml_text)
        argv.append(str(case))
    argv += list(args)
    if "--out" not in args:
        argv += ["--out", str(tmp_path / "out")]
    argv += ["--no-figures", "--quiet"]
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, cwd=tmp_path,
                          env=dict(os.environ, RUST_BACKTRACE="0"))


def _assert_cli_refuses(p, *needles, out_dir=None):
    assert p.returncode == 2, f"exit code {p.returncode}, stderr:\n{p.stderr}"
    assert "Traceback" not in p.stderr, p.stderr
    _assert_names(p.stderr, *needles)
    if out_dir is not None:
        assert not out_dir.exists(), f"{out_dir} was written"


# A child that would abort (SIGABRT on a failed allocation) or run away with the memory gets at
# most this much address space and this long. Importing ttbi peaks at about 150 MB of address
# space; a guard that refuses the case before any work needs well under a second.
CHILD_ADDRESS_SPACE_BYTES = 1 << 30
CHILD_TIMEOUT_S = 10.0


def _limit_child():
    resource.setrlimit(resource.RLIMIT_AS, (CHILD_ADDRESS_SPACE_BYTES, CHILD_ADDRESS_SPACE_BYTES))


def _run_guarded(argv):
    try:
        return subprocess.run(argv, capture_output=True, text=True, timeout=CHILD_TIMEOUT_S, preexec_fn=_limit_child,
                              env=dict(os.environ, RUST_BACKTRACE="0"))
    except subprocess.TimeoutExpired:
        pytest.fail(f"no answer within {CHILD_TIMEOUT_S} s (the run started instead of being refused)")


# ============================================================================ 1. physical quantities
# (key path in a case file, allowed range). "positive": > 0; "zero_ok": >= 0; "any": finite.
QUANTITIES = {
    "train.speed_kmh": "positive",
    **{f"train.car.{f}": "positive" for f in (
        "body_mass_kg", "body_pitch_inertia_kgm2", "bogie_mass_kg", "bogie_pitch_inertia_kgm2", "wheelset_mass_kg",
        "bogie_distance_m", "wheelbase_m", "primary_stiffness_N_per_m", "secondary_stiffness_N_per_m")},
    # end_length_m = 0 puts the end axles outside the car: refused by the geometry rule, so not zero_ok.
    "train.car.end_length_m": "positive",
    "train.car.primary_damping_Ns_per_m": "zero_ok",
    "train.car.secondary_damping_Ns_per_m": "zero_ok",
    "train.vehicles[0].mass_kg@sprung_mass": "positive",
    "train.vehicles[0].stiffness_N_per_m@sprung_mass": "positive",
    "train.vehicles[0].damping_Ns_per_m@sprung_mass": "zero_ok",
    "train.vehicles[0].wheel_mass_kg@sprung_mass": "zero_ok",
    "train.vehicles[0].length_m@sprung_mass": "zero_ok",
    "train.vehicles[0].mass_kg@moving_mass": "positive",
    "train.vehicles[0].length_m@moving_mass": "zero_ok",
    "train.vehicles[0].axle_loads_N[0]@moving_force": "any",
    "train.vehicles[0].axle_offsets_m[0]@moving_force": "zero_ok",
    **{f"track.{f}": "positive" for f in (
        "rail_E_Pa", "rail_I_m4", "rail_mass_per_length_kg_per_m", "sleeper_spacing_m", "pad_stiffness_N_per_m",
        "sleeper_mass_kg", "ballast_mass_kg", "ballast_stiffness_N_per_m", "subballast_stiffness_N_per_m",
        "under_sleeper_pad_stiffness_N_per_m")},
    **{f"track.{f}": "zero_ok" for f in (
        "rail_damping_ratio", "pad_damping_Ns_per_m", "ballast_damping_Ns_per_m", "subballast_damping_Ns_per_m",
        "under_sleeper_pad_damping_Ns_per_m", "extension_m")},
    "bridge.spans_m[0]": "positive",
    "bridge.E_Pa": "positive",
    "bridge.I_m4": "positive",
    "bridge.mass_per_length_kg_per_m": "positive",
    "bridge.damping_ratio": "zero_ok",
    "bridge.support_vertical_stiffness_N_per_m": "positive",
    "bridge.support_rotational_stiffness_Nm_per_rad": "zero_ok",
    "bridge.modal_damping_cutoff_hz": "positive",
    "irregularity.dx_m": "positive",
    "irregularity.wavelength_min_m": "positive",
    "irregularity.wavelength_max_m": "positive",
    "solver.dt_s": "positive",
    "solver.contact_stiffness_N_per_m": "positive",
    "solver.wheel_radius_m": "positive",
    "solver.approach_m": "any",
    "solver.departure_m": "zero_ok",
    "solver.free_vibration_s": "zero_ok",
    "solver.newmark_beta": "positive",
    "solver.newmark_gamma": "positive",
}


def _bad_values(rule):
    vals = [NAN, INF, -INF]
    if rule != "any":
        vals.append(-1.0)
    if rule == "positive":
        vals.append(0.0)
    return vals


QUANTITY_CASES = [pytest.param(key, v, id=f"{key.split('@')[0]}={v!r}") for key, rule in QUANTITIES.items() for v in _bad_values(rule)]


def _split(key):
    """'train.vehicles[0].mass_kg@sprung_mass' -> (path, vehicle type or None, leaf, list index or None)."""
    path, _, vtype = key.partition("@")
    leaf = path.split(".")[-1]
    index = None
    if leaf.endswith("]"):
        leaf, _, i = leaf[:-1].partition("[")
        index = int(i)
    return path, vtype or None, leaf, index


def _api_case(key, v) -> ttbi.Case:
    path, vtype, leaf, index = _split(key)
    value = (v,) if index is not None else v
    table = path.split(".")[0]
    if vtype is not None:
        cls = {"sprung_mass": ttbi.SprungMass, "moving_mass": ttbi.MovingMass, "moving_force": ttbi.MovingForce}[vtype]
        return ttbi.Case(train=ttbi.Train(vehicles=(cls(**{leaf: value}),)))
    if path.startswith("train.car."):
        return ttbi.Case(train=ttbi.Train(car=ttbi.Car(**{leaf: value})))
    cls = {"train": ttbi.Train, "track": ttbi.Track, "bridge": ttbi.Bridge, "irregularity": ttbi.Irregularity,
           "solver": ttbi.Solver}[table]
    return ttbi.Case(**{table: cls(**{leaf: value})})


def _toml_for(key, v) -> str:
    path, vtype, leaf, index = _split(key)
    value = [v] if index is not None else v
    if vtype is not None:
        return f'[[train.vehicles]]\ntype = "{vtype}"\n{leaf} = {_toml_value(value)}\n'
    section = path.rsplit(".", 1)[0]
    return f"[{section}]\n{leaf} = {_toml_value(value)}\n"


@pytest.mark.parametrize("key, v", QUANTITY_CASES)
def test_quantity_out_of_range_through_the_api(key, v):
    path, vtype, leaf, index = _split(key)
    with pytest.raises(CaseError) as e:
        _api_case(key, v)
    # A MovingForce checks its own lists when it is built, before it knows where it sits: it can
    # name the field but not the table path.
    where = f"{leaf}[{index}]" if vtype == "moving_force" else path
    _assert_names(str(e.value), where, repr(v), "must")


@pytest.mark.parametrize("key, v", QUANTITY_CASES)
def test_quantity_out_of_range_in_a_case_file(key, v, tmp_path):
    path, *_ = _split(key)
    f = tmp_path / "case.toml"
    f.write_text(_toml_for(key, v))
    with pytest.raises(CaseError) as e:
        ttbi.load_case(f)
    _assert_names(str(e.value), path, repr(v), "must")


# One quantity per table through the command line (a child process each, ~0.5 s).
@pytest.mark.parametrize("key, v", [
    ("train.speed_kmh", 0.0), ("train.car.wheelset_mass_kg", NAN), ("track.pad_stiffness_N_per_m", -1.0),
    ("bridge.E_Pa", INF), ("bridge.spans_m[0]", 0.0), ("irregularity.dx_m", -1.0), ("solver.dt_s", NAN),
    ("solver.approach_m", -INF),
])
def test_quantity_out_of_range_on_the_command_line(key, v, tmp_path):
    p = _run_cli(tmp_path, _toml_for(key, v))
    _assert_cli_refuses(p, _split(key)[0], out_dir=tmp_path / "out")


# ============================================================================ 2. counts and choices
@pytest.mark.parametrize("d, needle", [
    ({"train": {"cars": 0}}, "train.cars"),
    ({"train": {"cars": 2.5}}, "train.cars"),
    ({"train": {"cars": True}}, "train.cars"),
    ({"train": {"preset": "eurostar"}}, "train.preset"),
    ({"track": {"preset": "slab"}}, "track.preset"),
    ({"track": {"rail_elements_per_sleeper": 0}}, "track.rail_elements_per_sleeper"),
    ({"bridge": {"elements_per_sleeper": 0}}, "bridge.elements_per_sleeper"),
    ({"bridge": {"preset": "golden_gate"}}, "bridge.preset"),
    ({"bridge": {"damping_ratio": 1.0}}, "bridge.damping_ratio"),
    ({"bridge": {"modal_damping_cutoff_hz": 30.0, "rayleigh_frequencies_hz": [3.0, 30.0]}}, "bridge.modal_damping_cutoff_hz"),
    ({"solver": {"record_every": 0}}, "solver.record_every"),
    ({"solver": {"contact": "spring"}}, "solver.contact"),
    ({"solver": {"initial_state": "moving"}}, "solver.initial_state"),
    ({"solver": {"window": "on"}}, "solver.window"),
    ({"solver": {"window": True}}, "solver.window"),
    ({"solver": {"window": 120.0}}, "solver.window"),
    # solver.window as its margins (schema/window.py): each finite, at least _core.WINDOW_MIN_MARGIN_M (10 m), both given.
    pytest.param({"solver": {"window": {"ahead_m": 5.0, "behind_m": 200.0}}}, "solver.window.ahead_m", id="window_margin_small"),
    pytest.param({"solver": {"window": {"ahead_m": 60.0, "behind_m": INF}}}, "solver.window.behind_m", id="window_margin_inf"),
    pytest.param({"solver": {"window": {"ahead_m": 60.0, "behind_m": "far"}}}, "solver.window.behind_m", id="window_margin_text"),
    pytest.param({"solver": {"window": {"ahead_m": 60.0}}}, "solver.window", id="window_margin_missing"),
    pytest.param({"solver": {"window": {"ahead_m": 60.0, "behind_m": 40.0, "ahaed_m": 1.0}}}, "solver.window",
                 id="window_margin_unknown_key"),
    # (track.laid_beyond_decks_m's refusals: tests/test_laid_track.py)
    ({"solver": {"newmark_beta": 0.1}}, "solver.newmark_beta"),
    ({"solver": {"newmark_gamma": 0.4}}, "newmark_gamma"),
    ({"irregularity": {"type": "fractal"}}, "irregularity.type"),
    ({"irregularity": {"type": "fra", "fra_class": 7}}, "irregularity.fra_class"),
    ({"irregularity": {"type": "german", "level": "medium"}}, "irregularity.level"),
    ({"irregularity": {"seed": -1}}, "irregularity.seed"),
    # Found by benches/fuzz_case_loader.py: fra_class is checked only for the fra types, so None
    # (from a dict) is accepted, dropped on writing, and reads back as 6: the round trip changes the case.
    pytest.param({"irregularity": {"fra_class": None}}, "irregularity.fra_class", id="unused_fra_class_none"),
    pytest.param({"irregularity": {"fra_class": "six"}}, "irregularity.fra_class", id="unused_fra_class_string"),
    ({"irregularity": {"type": "fra", "dx_m": 0.5}}, "irregularity.dx_m"),
    ({"irregularity": {"shapes": [{"type": "crater", "x0_m": 1.0}]}}, "irregularity.shapes[0].type"),
    ({"irregularity": {"shapes": [{"type": "dip", "x0_m": 1.0, "length_m": 0.5}]}}, "irregularity.shapes[0].depth_m"),
    ({"irregularity": {"shapes": [{"type": "dip", "x0_m": 1.0, "length_m": 0.0, "depth_m": 1e-3}]}}, "irregularity.shapes[0].length_m"),
    ({"irregularity": {"shapes": [{"type": "joint", "x0_m": 1.0, "step_m": 1e-3, "ramp_m": -0.1}]}}, "irregularity.shapes[0].ramp_m"),
    ({"irregularity": {"shapes": [{"type": "bump", "x0_m": NAN, "length_m": 0.5, "height_m": 1e-3}]}}, "irregularity.shapes[0].x0_m"),
    ({"train": {"vehicles": []}}, "train.vehicles"),
    ({"train": {"vehicles": [{"type": "moving_force", "axle_loads_N": [1e5, 1e5], "axle_offsets_m": [0.0]}]}}, "train.vehicles[0].axle_loads_N"),
])
def test_counts_and_choices(d, needle):
    with pytest.raises(CaseError) as e:
        ttbi.Case.from_dict(d)
    _assert_names(str(e.value), needle)


# ============================================================================ 3. inconsistent geometry
@pytest.mark.parametrize("d, needle", [
    pytest.param({"train": {"car": {"wheelbase_m": 13.0}}}, "train.car.wheelbase_m", id="wheelbase>bogie_distance"),
    pytest.param({"train": {"car": {"end_length_m": 1.0}}}, "train.car.end_length_m", id="end_axles_outside_the_car"),
    pytest.param({"output": {"sections_m": [40.0]}}, "output.sections_m[0]", id="section_past_the_deck"),
    pytest.param({"output": {"sections_m": [15.0, -0.5]}}, "output.sections_m[1]", id="section_before_the_deck"),
    pytest.param({"bridge": {"spans_m": [20.0, 25.0]}, "output": {"sections_m": [45.5]}}, "output.sections_m[0]", id="section_past_two_spans"),
    pytest.param({"solver": {"approach_m": -31.0}}, "solver.approach_m", id="start_beyond_the_bridge"),
    pytest.param({"irregularity": {"wavelength_min_m": 30.0, "wavelength_max_m": 3.0}}, "irregularity.wavelength_min_m", id="band_reversed"),
    pytest.param({"irregularity": {"type": "samples", "x_m": [0.0, 1.0, 2.0], "r_m": [0.0, 0.0]}}, "irregularity", id="samples_unequal_lengths"),
    pytest.param({"irregularity": {"shapes": [{"type": "corrugation", "wavelength_m": 0.05, "amplitude_m": 1e-4,
                                               "x_start_m": 20.0, "x_end_m": 10.0}]}},
                 "irregularity.shapes[0].x_start_m", id="corrugation_start_after_end"),
])
def test_inconsistent_geometry(d, needle):
    with pytest.raises(CaseError) as e:
        ttbi.Case.from_dict(d)
    _assert_names(str(e.value), needle)


@pytest.mark.parametrize("shape, needle", [
    ({"type": "dip", "x0_m": 1e9, "length_m": 0.5, "depth_m": 3e-3}, "irregularity.shapes[0].x0_m"),
    ({"type": "bump", "x0_m": -1e6, "length_m": 0.5, "height_m": 3e-3}, "irregularity.shapes[0].x0_m"),
    ({"type": "joint", "x0_m": 1e6, "step_m": 1e-3}, "irregularity.shapes[0].x0_m"),
    ({"type": "corrugation", "wavelength_m": 0.05, "amplitude_m": 1e-4, "x_start_m": 1e6}, "irregularity.shapes[0].x_start_m"),
    ({"type": "corrugation", "wavelength_m": 0.05, "amplitude_m": 1e-4, "x_end_m": -1e6}, "irregularity.shapes[0].x_end_m"),
], ids=["dip_far_ahead", "bump_far_behind", "joint_far_ahead", "corrugation_starts_beyond", "corrugation_ends_before"])
def test_defect_off_the_wheel_path_refused_before_the_run(shape, needle):
    # Where the wheels travel is the core's fact (ttbi.resolve: wheel_travel_m), so the guard is
    # applied when the case is resolved, before any time step.
    case = ttbi.Case.from_dict({"irregularity": {"shapes": [shape]}})
    calls = []
    with pytest.raises(CaseError) as e:
        ttbi.simulate(case, progress=lambda s, n: calls.append(s))
    _assert_names(str(e.value), needle, "no wheel reaches it")
    assert calls == [], "the run started"
    lo, hi = ttbi.resolve(case)["wheel_travel_m"]
    assert f"{lo:.2f}" in str(e.value) and f"{hi:.2f}" in str(e.value)


def test_defect_at_the_edge_of_the_wheel_path_is_accepted():
    base = ttbi.Case.from_dict({"solver": {"approach_m": 1.0, "departure_m": 1.0}})
    lo, hi = ttbi.resolve(base)["wheel_travel_m"]  # shapes do not change the travel
    case = ttbi.Case.from_dict({"irregularity": {"shapes": [{"type": "dip", "x0_m": hi - 0.1, "length_m": 0.5, "depth_m": 1e-3}]},
                                "solver": {"approach_m": 1.0, "departure_m": 1.0}})
    ttbi.build_spec(case)  # resolved and sampled without refusal


# ============================================================================ 4. profiles not covering the path
def test_samples_shorter_than_the_wheel_path_through_the_api():
    calls = []
    case = ttbi.Case(irregularity=ttbi.Irregularity(type="samples", x_m=(0.0, 10.0), r_m=(0.0, 0.0)))
    with pytest.raises(CaseError) as e:
        ttbi.simulate(case, progress=lambda s, n: calls.append(s))
    _assert_names(str(e.value), "irregularity", "missing")
    assert calls == [], "the run started"


def test_profile_file_shorter_than_the_wheel_path(tmp_path):
    (tmp_path / "profile.csv").write_text("x_m,r_m\n0,0\n10,0.001\n30,0\n")
    (tmp_path / "case.toml").write_text('[irregularity]\ntype = "samples"\nfile = "profile.csv"\n')
    with pytest.raises(CaseError) as e:
        ttbi.simulate(ttbi.load_case(tmp_path / "case.toml"))
    _assert_names(str(e.value), "irregularity", "missing")


def test_samples_shorter_than_the_wheel_path_on_the_command_line(tmp_path):
    p = _run_cli(tmp_path, '[irregularity]\ntype = "samples"\nx_m = [0.0, 10.0]\nr_m = [0.0, 0.0]\n')
    _assert_cli_refuses(p, "irregularity", "missing", out_dir=tmp_path / "out")


def test_samples_not_increasing():
    with pytest.raises(CaseError) as e:
        ttbi.simulate(ttbi.Case(irregularity=ttbi.Irregularity(type="samples", x_m=(-100.0, 50.0, 40.0, 200.0), r_m=(0, 0, 0, 0))))
    _assert_names(str(e.value), "irregularity", "increasing")


def test_missing_profile_file(tmp_path):
    with pytest.raises(CaseError) as e:
        ttbi.simulate(ttbi.Case(irregularity=ttbi.Irregularity(type="samples", file=str(tmp_path / "nope.csv"))))
    _assert_names(str(e.value), "nope.csv")


# ============================================================================ 5. wrong types in case files
@pytest.mark.parametrize("toml_text, needle", [
    pytest.param('[train]\nspeed_kmh = "fast"\n', "train.speed_kmh", id="string_for_number"),
    pytest.param('[solver]\ndt_s = "1e-3"\n', "solver.dt_s", id="numeric_string_for_number"),
    pytest.param("[train]\nspeed_kmh = [35.0]\n", "train.speed_kmh", id="list_for_number"),
    pytest.param("[train]\nspeed_kmh = { value = 35.0 }\n", "train.speed_kmh", id="table_for_number"),
    pytest.param("[train]\nspeed_kmh = true\n", "train.speed_kmh", id="bool_for_number"),
    pytest.param("train = [1, 2]\n", "train", id="list_for_table"),
    pytest.param("[train]\ncar = 3\n", "train.car", id="number_for_table"),
    pytest.param("[bridge]\nspans_m = 30.0\n", "bridge.spans_m", id="number_for_list"),
    pytest.param('[bridge]\nspans_m = [30.0, "x"]\n', "bridge.spans_m[1]", id="string_in_list"),
    pytest.param('[bridge]\ncontinuous = "yes"\n', "bridge.continuous", id="string_for_bool"),
    pytest.param("[output]\nfull_field = 1\n", "output.full_field", id="int_for_bool"),
    pytest.param("[track]\npreset = 3\n", "track.preset", id="number_for_name"),
    pytest.param('[[train.vehicles]]\ntype = "sprung_mass"\nmass_kg = "heavy"\n', "train.vehicles[0].mass_kg", id="string_in_vehicle"),
    pytest.param('[train.vehicles]\ntype = "car"\n', "train.vehicles", id="table_for_list_of_tables"),
    pytest.param("[irregularity]\nshapes = [1.0]\n", "irregularity.shapes[0]", id="number_for_shape_table"),
    pytest.param("[irregularity]\nseed = 1.5\n", "irregularity.seed", id="float_for_seed"),
    pytest.param("[irregularity]\nfile = 3\ntype = \"samples\"\n", "irregularity.file", id="number_for_path"),
])
def test_wrong_types_in_a_case_file(toml_text, needle, tmp_path):
    _load_refuses(toml_text, needle, tmp_path)


# Found by tests/test_properties.py (its known_bug filter skips these until they pass).
@pytest.mark.parametrize("toml_text, needle", [
    pytest.param("[train]\npreset = []\n", "train.preset", id="list_for_train_preset"),
    pytest.param("[bridge]\npreset = {}\n", "bridge.preset", id="table_for_bridge_preset"),
    pytest.param("[[train.vehicles]]\ntype = []\n", "train.vehicles[0].type", id="list_for_vehicle_type"),
])
def test_unhashable_name_in_a_case_file(toml_text, needle, tmp_path):
    _load_refuses(toml_text, needle, tmp_path)


# Found by benches/fuzz_case_loader.py.
@pytest.mark.parametrize("door", ["case_file", "dict"])
def test_deeply_nested_arrays(door, tmp_path):
    depth = 1000
    with pytest.raises(CaseError) as e:
        if door == "case_file":
            f = tmp_path / "case.toml"
            f.write_text("[solver]\ndt_s = " + "[" * depth + "]" * depth + "\n")
            ttbi.load_case(f)
        else:
            nested = []
            for _ in range(depth * 3):
                nested = [nested]
            ttbi.Case.from_dict({"solver": {"dt_s": nested}})
    _assert_names(str(e.value), "solver.dt_s" if door == "dict" else "case.toml")


def _load_refuses(toml_text, needle, tmp_path):
    f = tmp_path / "case.toml"
    f.write_text(toml_text)
    with pytest.raises(CaseError) as e:
        ttbi.load_case(f)
    _assert_names(str(e.value), needle)


@pytest.mark.parametrize("toml_text, needle", [
    pytest.param('[train]\nspeed_kmh = "fast"\n', "train.speed_kmh", id="string_for_number"),
    pytest.param("train = [1, 2]\n", "train", id="list_for_table"),
    pytest.param("[trian]\n", "trian", id="unknown_table"),
    pytest.param("[solver]\ndt = 0.001\n", "solver.dt", id="unknown_key"),
    pytest.param("[solver\ndt_s = 0.001\n", "not valid TOML", id="toml_syntax_error"),
])
def test_wrong_types_on_the_command_line(toml_text, needle, tmp_path):
    _assert_cli_refuses(_run_cli(tmp_path, toml_text), needle, out_dir=tmp_path / "out")


# ============================================================================ 6. unknown keys
@pytest.mark.parametrize("d, needle", [
    ({"trian": {}}, "case.trian"),
    ({"train": {"sped_kmh": 35.0}}, "train.sped_kmh"),
    ({"train": {"car": {"body_mass": 22400.0}}}, "train.car.body_mass"),
    ({"train": {"vehicles": [{"type": "sprung_mass", "mas_kg": 1.0}]}}, "train.vehicles[0].mas_kg"),
    ({"train": {"vehicles": [{"type": "tram"}]}}, "train.vehicles[0].type"),
    ({"track": {"pad_stiffness": 6.5e7}}, "track.pad_stiffness"),
    ({"bridge": {"span_m": 30.0}}, "bridge.span_m"),
    ({"irregularity": {"class": 6}}, "irregularity.class"),
    ({"irregularity": {"shapes": [{"type": "dip", "x0_m": 1.0, "length_m": 0.5, "depth_m": 1e-3, "width_m": 1.0}]}}, "irregularity.shapes[0].width_m"),
    ({"solver": {"timestep": 0.001}}, "solver.timestep"),
    ({"output": {"section_m": [15.0]}}, "output.section_m"),
    ({1: {}}, "case.1"),
])
def test_unknown_keys(d, needle):
    with pytest.raises(CaseError) as e:
        ttbi.Case.from_dict(d)
    _assert_names(str(e.value), needle, "unknown")


# ============================================================================ 7. files that are not case files
def test_case_file_missing(tmp_path):
    with pytest.raises(CaseError) as e:
        ttbi.load_case(tmp_path / "nope.toml")
    _assert_names(str(e.value), "nope.toml")


def test_case_file_missing_on_the_command_line(tmp_path):
    p = _run_cli(tmp_path, None, args=[str(tmp_path / "nope.toml")])
    _assert_cli_refuses(p, "nope.toml", out_dir=tmp_path / "out")


def test_case_file_is_a_directory(tmp_path):
    with pytest.raises(CaseError) as e:
        ttbi.load_case(tmp_path)
    _assert_names(str(e.value), str(tmp_path))


def test_case_file_not_utf8(tmp_path):
    f = tmp_path / "case.toml"
    f.write_bytes(b"\xff\xfe[train]\n")
    with pytest.raises(CaseError) as e:
        ttbi.load_case(f)
    _assert_names(str(e.value), "case.toml")


def test_not_a_case_object():
    with pytest.raises(CaseError) as e:
        ttbi.simulate({"train": {}})
    _assert_names(str(e.value), "ttbi.Case")


# ============================================================================ 8. the known offenders of issue 12
# Runs that would abort the interpreter or exhaust memory today: child process, 1 GiB, 10 s.
_CHILD_API = textwrap.dedent("""
    import sys, warnings
    warnings.simplefilter("ignore")
    import ttbi
    try:
        ttbi.simulate({expr}, progress=lambda s, n: print("STEP", s, flush=True))
    except ttbi.CaseError as e:
        print("CaseError:", e)
        sys.exit(0)
    print("RAN")
    sys.exit(3)
""")

SIZE_BOMBS = [
    pytest.param("ttbi.Case(solver=ttbi.Solver(dt_s=1e-9))", "solver.dt_s", id="dt_1e-9_aborts"),
    pytest.param("ttbi.Case(solver=ttbi.Solver(dt_s=1e-6))", "solver.dt_s", id="dt_1e-6_eats_memory"),
    pytest.param("ttbi.Case(solver=ttbi.Solver(approach_m=1e7))", "solver.approach_m", id="approach_10000_km"),
    pytest.param("ttbi.Case(solver=ttbi.Solver(free_vibration_s=1e7))", "solver.free_vibration_s", id="free_vibration_4_months"),
    pytest.param("ttbi.Case(train=ttbi.Train(speed_kmh=1e-6))", "train.speed_kmh", id="speed_1mm_per_hour"),
    pytest.param("ttbi.Case(train=ttbi.Train(cars=100000))", "train.cars", id="cars_100000"),
    pytest.param("ttbi.Case(bridge=ttbi.Bridge(spans_m=(1e6,)))", "bridge.spans_m", id="span_1000_km"),
    pytest.param("ttbi.Case(track=ttbi.Track(sleeper_spacing_m=1e-6))", "track.sleeper_spacing_m", id="sleeper_spacing_1um"),
    pytest.param("ttbi.Case(track=ttbi.Track(rail_elements_per_sleeper=10**6))", "track.rail_elements_per_sleeper", id="rail_elements_1e6"),
    pytest.param("ttbi.Case(irregularity=ttbi.Irregularity(type='fra', dx_m=1e-9))", "irregularity.dx_m", id="profile_dx_1nm"),
]


@pytest.mark.parametrize("expr, field", SIZE_BOMBS)
def test_size_bombs_are_refused_before_any_work(expr, field):
    p = _run_guarded([sys.executable, "-c", _CHILD_API.format(expr=expr)])
    assert p.returncode == 0, f"exit code {p.returncode} (-6 = SIGABRT); stdout {p.stdout[-300:]!r} stderr {p.stderr[-300:]!r}"
    assert "STEP" not in p.stdout
    _assert_names(p.stdout, field)


def test_dt_1e9_on_the_command_line(tmp_path):
    (tmp_path / "case.toml").write_text("[solver]\ndt_s = 1e-9\n")
    out = tmp_path / "out"
    p = _run_guarded([sys.executable, "-m", "ttbi.cli", "run", str(tmp_path / "case.toml"), "--out", str(out), "--no-figures", "--quiet"])
    _assert_cli_refuses(p, "solver.dt_s", out_dir=out)


def test_time_step_too_coarse_to_mean_anything():
    calls = []
    with pytest.raises(CaseError) as e:
        ttbi.simulate(ttbi.Case(solver=ttbi.Solver(dt_s=0.5)), progress=lambda s, n: calls.append(s))
    _assert_names(str(e.value), "solver.dt_s", "0.5")
    assert calls == []


def test_speed_too_high_to_mean_anything():
    with pytest.raises(CaseError) as e:
        ttbi.simulate(ttbi.Case().with_speed_kmh(1e6))
    _assert_names(str(e.value), "speed_kmh")


def test_speed_too_high_on_the_command_line(tmp_path):
    _assert_cli_refuses(_run_cli(tmp_path, None, args=["--speed-kmh", "1e6"]), "speed", out_dir=tmp_path / "out")


@pytest.mark.parametrize("speed", ["nan", "-5", "0", "inf"])
def test_bad_speed_flag(speed, tmp_path):
    _assert_cli_refuses(_run_cli(tmp_path, None, args=["--speed-kmh", speed]), "speed_kmh", out_dir=tmp_path / "out")


def test_speed_flag_not_a_number(tmp_path):
    _assert_cli_refuses(_run_cli(tmp_path, None, args=["--speed-kmh", "fast"]), "--speed-kmh", out_dir=tmp_path / "out")


_SHORT_RUN = "[train]\ncars = 1\nspeed_kmh = 80.0\n"


def test_out_is_a_file(tmp_path):
    f = tmp_path / "taken"
    f.write_text("keep me\n")
    p = _run_cli(tmp_path, _SHORT_RUN, args=["--out", str(f)])
    _assert_cli_refuses(p, "--out", str(f))
    assert f.read_text() == "keep me\n"
    assert "ttbi run:" not in p.stdout  # no summary: refused before the run


def test_out_under_a_file(tmp_path):
    f = tmp_path / "taken"
    f.write_text("keep me\n")
    p = _run_cli(tmp_path, _SHORT_RUN, args=["--out", str(f / "sub")])
    _assert_cli_refuses(p, "--out", str(f))
    assert f.read_text() == "keep me\n"


@pytest.mark.parametrize("target, needle", [  # ttbi.simulate(case, stream_to=...): refused before any computation
    ("missing/run.nc", "does not exist"), ("run.h5", "must end in .nc"), ("run", "must end in .nc"), (".", "is a folder"),
    (b"run.nc", "a str or os.PathLike"), ("full_field", "output.full_field")])
def test_bad_stream_to(target, needle, tmp_path, monkeypatch):
    monkeypatch.setattr(ttbi.fe.simulate, "prepare", lambda *a: pytest.fail("the model was built"))
    case = ttbi.Case(output=ttbi.Output(full_field=True)) if target == "full_field" else ttbi.Case()
    arg = target if isinstance(target, bytes) else tmp_path / ("run.nc" if target == "full_field" else target)
    with pytest.raises(CaseError, match="stream_to") as e:
        ttbi.simulate(case, stream_to=arg)
    _assert_names(str(e.value), needle)
    assert os.listdir(tmp_path) == []


def test_stream_to_with_an_ensemble(tmp_path):
    with pytest.raises(CaseError, match="stream_to.*ttbi.simulate"):
        ttbi.simulate_many([ttbi.Case()] * 2, stream_to=str(tmp_path / "run.nc"))
