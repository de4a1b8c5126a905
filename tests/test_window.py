"""The moving window (issue 33, rust/fe/stepper/window): ``solver.window = "auto"`` runs a long line
in a window of whole decks that travels with the train; ``"off"`` forces the full model. The
reference of every comparison here is an independent run of the full model (``"off"``: every span,
the same time loop), never the window itself.

Tolerances (issue 33): every summary peak within 1e-6 of itself, every recorded history within 1e-4
of its own peak (per column: section, deck end, wheelset, vehicle DOF). Settings: the coarsest the
model allows for the seed train at 80 km/h (dt 2 ms, the travel per step 0.044 m within one 0.3 m
rail element and 140 steps per period of the first deck mode), the approach and departure cut to the
minimum, one record every 10 steps: the window and the full model record and step the same way,
so the comparison is of the truncation alone.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from window_common import SOLVER, _quiet  # noqa: F401 (an autouse fixture)
from window_common import summary_peaks as _peaks

import ttbi
from ttbi import _core
from ttbi.fe.simulate import prepare, window_report


def _case(spans, window="auto", **solver):
    s = dict(SOLVER, window=window, **solver)
    return ttbi.Case(bridge=ttbi.Bridge(spans_m=tuple(spans)), solver=ttbi.Solver(**s)).with_speed_kmh(80.0)




def _compare_raw(win, full):
    """Worst relative errors of the core's outputs: (histories per column over that column's peak,
    every-step extremes per row over that row's largest magnitude)."""
    worst_h, worst_p = (0.0, ""), (0.0, "")
    for k, x in full.items():
        if not (isinstance(x, np.ndarray) and x.dtype.kind == "f" and x.ndim == 2) or k.endswith(("_t", "_x")):
            continue
        y = win[k]
        assert y.shape == x.shape, k
        if k.startswith("peak_"):
            scale = np.max(np.abs(x), axis=1, keepdims=True)
            e = float(np.max(np.abs(y - x) / np.where(scale > 0, scale, 1.0)))
            worst_p = max(worst_p, (e, k))
        else:
            scale = np.max(np.abs(x), axis=0)
            e = float(np.max(np.abs(y - x) / np.where(scale > 0, scale, 1.0)))
            worst_h = max(worst_h, (e, k))
    return worst_h, worst_p


def test_the_seed_case_runs_the_full_model_bit_for_bit():
    """One span: a window cannot pay, "auto" is the full model (the same arrays bit for bit as
    "off") and the result says so."""
    case = ttbi.Case(solver=ttbi.Solver(**SOLVER)).with_speed_kmh(80.0)
    assert case.solver.window == "auto"
    auto, off = ttbi.simulate(case), ttbi.simulate(_case(case.bridge.spans_m, "off"))
    for r, mode in ((auto, "auto"), (off, "off")):
        w = r.attrs["window"]
        assert w["used"] is False and w["estimated_error"] == 0.0 and w["mode"] == mode
        assert w["ahead_m"] is None and w["behind_m"] is None
    assert "too short" in auto.attrs["window"]["note"] and "full model" in off.attrs["window"]["note"]
    for a, b in ((auto.bridge._d, off.bridge._d), (auto.bridge._a, off.bridge._a), (auto.contact_force, off.contact_force),
                 (auto.vehicle._a, off.vehicle._a)):
        assert np.array_equal(a, b)


def test_sixteen_spans_in_the_window_agree_with_the_full_model():
    """16 × 30 m, the seed train: the default window against the full model. Decks enter it from
    rest 60 to 90 m ahead of the front axle and leave it 30 m behind the rear axle into the
    coupled reduced tail (every deck but the last one the train reaches: 15); every summary peak
    within 1e-6 relative, every history within 1e-4 of its peak (measured: histories 1.3e-5 (a
    deck acceleration, what the tail's modes left out), the summary's peaks 4.8e-8), and the
    estimate within a factor 2 of the measured history error (1.2e-5)."""
    auto, off = ttbi.simulate(_case([30.0] * 16)), ttbi.simulate(_case([30.0] * 16, "off"))
    w = auto.attrs["window"]
    assert w["used"] is True and w["mode"] == "auto" and w["ahead_m"] >= 59.9 and w["behind_m"] >= 30.0
    assert w["jumps"] > 0 and w["max_window_dofs"] <= auto.n_dof and 0.0 <= w["estimated_error"] < 1e-4
    assert w["decks_continued"] == 15 and "coupled reduced tail" in w["note"] and w["mode_sets_reused"] >= 12
    # The note states the margin ahead as run (the least seen, 60 m here), not the rule's 30 m
    # beyond the far end of the deck under the front axle.
    assert f"at least {np.floor(10 * w['ahead_m']) / 10:.1f} m ahead of the front axle" in w["note"], w["note"]
    assert w["factors_reused"] > 0 and 0 < w["max_tail_coords"] and w["tail_projection_error"] <= w["estimated_error"]
    # Tail blocks leave out modes as they decay (their steps then downdated, tail/system.rs), so the
    # comparison below covers that path too (measured: 2 181 modes left out).
    assert w["modes_pruned"] > 100
    # The wheels' unit-load columns are carried across the jumps, not computed again at each one:
    # about as many computed as the full model computes (measured 4 605 against 4 218 here, 1.09×;
    # 18 796, 4.5×, when every jump computed them anew).
    assert w["columns_kept_at_jumps"] > 10 * w["jumps"]
    assert auto.info["columns_computed"] <= 1.25 * off.info["columns_computed"]
    assert off.attrs["window"]["used"] is False
    pa, po = dict(_peaks(auto.summary())), dict(_peaks(off.summary()))
    assert pa.keys() == po.keys() and len(po) >= 16 * 2 + 4
    for k, v in po.items():
        assert abs(pa[k] - v) <= 1e-6 * abs(v), (k, pa[k], v)
    for name in ("_d", "_v", "_a", "_m", "_s", "_r"):
        x, y = getattr(off.bridge, name), getattr(auto.bridge, name)
        assert np.max(np.abs(y - x) / np.max(np.abs(x), axis=0)) <= 1e-4, name
    assert np.max(np.abs(auto.contact_force - off.contact_force) / np.max(np.abs(off.contact_force), axis=0)) <= 1e-4
    worst = max(float(np.max(np.abs(getattr(auto.bridge, n) - getattr(off.bridge, n))
                             / np.max(np.abs(getattr(off.bridge, n)), axis=0))) for n in ("_d", "_a", "_m"))
    assert worst <= 2.0 * w["estimated_error"], (worst, w["estimated_error"])


def _mixed_spec():
    """Simple spans of 30 m, a 3-span continuous unit of 3 × 30 m (one deck on four bearings), and
    simple spans again: 22 decks, 24 spans (the case's bridge cannot mix them; the core's spec can)."""
    case = _case([30.0] * 24)
    spec = ttbi.build_spec(case)
    decks = spec["decks"]
    unit = dict(decks[0], length_m=90.0, supports=[dict(decks[0]["supports"][0], x_m=x) for x in (0.0, 30.0, 60.0, 90.0)])
    spec["decks"] = decks[:6] + [unit] + decks[9:]
    spec["output"]["sections_m"] = [15.0 + 30.0 * i for i in range(24)]
    return spec


def test_a_continuous_unit_between_simple_spans_agrees_with_the_full_model():
    """A 3-span continuous unit enters the window as one block (a new factor where the window's
    contents differ: counted) and leaves it into the tail as one block: every extreme within 1e-6,
    every history within 1e-4 of its peak (measured: 1.7e-7 and 2.5e-5)."""
    spec = json.dumps(_mixed_spec())
    win = _core.run([_core.Model(spec)], window="auto")[0]
    full = _core.run([_core.Model(spec)], window="off")[0]
    assert win["window"]["used"] and win["window"]["jumps"] > 0 and not full["window"]["used"]
    assert win["window"]["factors_built"] >= 2
    (eh, kh), (ep, kp) = _compare_raw(win, full)
    assert eh <= 1e-4, (eh, kh)
    assert ep <= 1e-6, (ep, kp)


def test_given_margins_and_their_checks():
    """The margins can be given (the core's ``window_margins``, for checking): decks leave the
    window at the rear at that margin into the tail, as with the default. Margins below the least
    the window takes are refused, naming them, and so are margins with the window off."""
    model, _, _ = prepare(_case([30.0] * 12))
    w = _core.run([model], window_margins=(60.0, 40.0))[0]["window"]
    assert w["used"] and w["behind_m"] >= 40.0 and w["decks_continued"] > 0 and w["mode_sets_reused"] > 0
    assert "no deck left" not in window_report(_case([30.0] * 12), w)["note"]
    with pytest.raises(ttbi.CaseError, match="ahead_m = 5"):
        _core.run([model], window_margins=(5.0, 40.0))
    with pytest.raises(ValueError, match="window_margins given with window = 'off'"):  # was: margins won
        _core.run([model], window="off", window_margins=(60.0, 40.0))


def test_an_ensemble_on_a_short_line_runs_in_lockstep_and_says_why():
    rs = ttbi.simulate_many([_case([30.0] * 2), _case([30.0] * 2)])
    for r in rs:
        w = r.attrs["window"]
        assert w["used"] is False and w["mode"] == "auto" and "too short" in w["note"]
        assert r.info["ensemble_size"] == 2


def test_the_window_report_survives_the_result_file(tmp_path):
    r = ttbi.simulate(_case([30.0] * 12))
    p = tmp_path / "r.nc"
    r.to_netcdf(p)
    assert ttbi.load_result(p).attrs["window"] == r.attrs["window"]


def _window_paths():
    """Paths "auto" engages on besides equal spans with the seed car on a smooth track: a random
    irregularity (FRA class 4), moving forces (HSLM-A1, no vehicle DOFs), unequal simple spans
    (20, 25, 30 m: several factors and mode sets), and one record every step with the train
    approaching and leaving the line (30 m each way)."""
    irr = _case([30.0] * 12)
    yield "irregularity", ttbi.Case(bridge=irr.bridge, solver=irr.solver, train=irr.train,
                                    irregularity=ttbi.Irregularity(type="fra", fra_class=4, seed=1))
    yield "moving forces", ttbi.Case(train=ttbi.Train(preset="hslm_a1"), bridge=ttbi.Bridge(spans_m=(30.0,) * 24),
                                     solver=ttbi.Solver(**SOLVER)).with_speed_kmh(250.0)
    yield "unequal spans", _case([30.0, 20.0, 25.0] * 5)
    yield "every step, approach and departure", _case([30.0] * 12, record_every=1, approach_m=30.0, departure_m=30.0)


@pytest.mark.parametrize("name,case", list(_window_paths()), ids=[n for n, _ in _window_paths()])
def test_other_paths_auto_engages_on_agree_with_the_full_model(name, case):
    """Each path against an independent run of the full model, the issue's tolerances: every
    summary peak within 1e-6 relative, every history (bridge, contact force, vehicle
    accelerations) within 1e-4 of its column's peak (measured: 7.5e-5 in a deck acceleration history
    on the unequal spans, what the tail's modes left out)."""
    off_solver = ttbi.Solver(**{**{f: getattr(case.solver, f) for f in ("approach_m", "departure_m", "dt_s",
                                                                       "record_every")}, "window": "off"})
    off = ttbi.simulate(ttbi.Case(bridge=case.bridge, train=case.train, irregularity=case.irregularity,
                                  solver=off_solver))
    auto = ttbi.simulate(case)
    assert auto.attrs["window"]["used"] is True, (name, auto.attrs["window"]["note"])
    assert off.attrs["window"]["used"] is False
    pa, po = dict(_peaks(auto.summary())), dict(_peaks(off.summary()))
    assert pa.keys() == po.keys()
    for k, v in po.items():
        assert abs(pa[k] - v) <= 1e-6 * abs(v), (name, k, pa[k], v)
    hist = [(n, getattr(off.bridge, n), getattr(auto.bridge, n)) for n in ("_d", "_v", "_a", "_m", "_s", "_r")]
    hist += [("contact_force", off.contact_force, auto.contact_force), ("vehicle._a", off.vehicle._a, auto.vehicle._a)]
    for n, x, y in hist:
        assert y.shape == x.shape, (name, n)
        if x.size:
            scale = np.max(np.abs(x), axis=0)
            assert np.max(np.abs(y - x) / np.where(scale > 0, scale, 1.0)) <= 1e-4, (name, n)


def test_auto_engages_from_ten_seed_spans():
    """docs/model.md's threshold for the seed train: decks longer than the train, both margins, a
    deck each side and ``AUTO_SPARE_DECKS`` more, i.e. 10 or more 30 m spans (9: the full model,
    saying the line is too short)."""
    nine, ten = (ttbi.simulate(_case([30.0] * n)).attrs["window"] for n in (9, 10))
    assert nine["used"] is False and "too short" in nine["note"]
    assert ten["used"] is True
    doc = (Path(__file__).resolve().parents[1] / "docs" / "model.md").read_text(encoding="utf-8")
    assert "10 or more 30 m spans for the seed train" in doc.replace("\n", " ")


def test_an_ensemble_member_the_window_runs_is_its_simulate_bit_for_bit():
    """simulate_many's promise, ``simulate(cases[i])`` for every member: on 10 spans (where a
    single "auto" run steps the window) the member steps the window, the same bits as its own
    ``simulate``; a 2-span member of the same call steps the full model, as its ``simulate``."""
    cases = [_case([30.0] * 10), _case([30.0] * 2)]
    many = ttbi.simulate_many(cases)
    alone = [ttbi.simulate(c) for c in cases]
    assert [m.attrs["window"]["used"] for m in many] == [True, False]
    for m, a in zip(many, alone):
        assert m.attrs["window"] == a.attrs["window"]
        for x, y in ((m.bridge._d, a.bridge._d), (m.bridge._a, a.bridge._a), (m.contact_force, a.contact_force)):
            assert np.array_equal(x, y)


def test_a_convergence_study_reruns_a_windowed_base_in_the_full_model(monkeypatch):
    """``ttbi run --convergence`` hands its run as the coarsest level; the finer levels run in an
    ensemble, on the full model ("off"). A base that ran the window is run again with them, so that the
    levels differ by dt or mesh alone, not also by the window's truncation."""
    import ttbi.fe.ensemble as ensemble
    from ttbi.studies.convergence import convergence

    case = _case([30.0] * 10)
    base = ttbi.simulate(case)
    assert base.attrs["window"]["used"] is True
    calls = []

    class Ran(Exception):
        pass

    def record(cases, progress=None):
        calls.append(list(cases))
        raise Ran

    monkeypatch.setattr(ensemble, "simulate_many", record)
    with pytest.raises(Ran):
        convergence(case, refine="dt", base=base)
    assert [c.solver.dt_s for c in calls[0]] == [case.solver.dt_s]  # the coarsest level, run in an ensemble
    assert [c.solver.window for c in calls[0]] == ["off"]  # on the full model, as every level


@pytest.mark.parametrize("what", ["elastic bearings", "full field"])
def test_auto_runs_the_full_model_where_the_window_cannot_and_says_why(what):
    """docs/model.md's other exclusions of "auto", on a line long enough for the window: elastic
    bearings (a joint's two deck ends numbered side by side: no deck is one range of DOFs) and
    ``output.full_field`` (every DOF recorded)."""
    if what == "elastic bearings":
        case = _case([30.0] * 10).replace(bridge=ttbi.Bridge(spans_m=(30.0,) * 10, support_vertical_stiffness_N_per_m=5e9))
        needle = "no window for this layout"
    else:
        case = _case([30.0] * 10).replace(output=ttbi.Output(full_field=True))
        needle = "output.full_field"
    w = ttbi.simulate(case).attrs["window"]
    assert w["used"] is False and w["estimated_error"] == 0.0 and needle in w["note"] and "full model" in w["note"]


def test_auto_runs_spans_shorter_than_20_m_on_the_full_model():
    """On spans below 20 m the window misses the 1e-4 of the histories (measured with the window
    forced: 40 x 10 m 2.1e-4 of the first deck's acceleration peak as the track before the first
    deck leaves it, 24 x 15 m 2.0e-4; docs/model.md), so "auto" runs them on the full model and
    says why: the same bits as "off". 40 x 10 m at dt 1 ms, the line the miss was measured on."""
    case = ttbi.Case(bridge=ttbi.Bridge(spans_m=(10.0,) * 40),
                     solver=ttbi.Solver(**dict(SOLVER, dt_s=1e-3))).with_speed_kmh(80.0)
    off = ttbi.Case(bridge=case.bridge, train=case.train, solver=ttbi.Solver(**dict(SOLVER, dt_s=1e-3, window="off")))
    auto, full = ttbi.simulate(case), ttbi.simulate(off)
    w = auto.attrs["window"]
    assert w["used"] is False and "a span of 10 m" in w["note"] and "20 m" in w["note"] and "full model" in w["note"]
    assert auto.bridge._a.tobytes() == full.bridge._a.tobytes()
    assert auto.contact_force.tobytes() == full.contact_force.tobytes()
