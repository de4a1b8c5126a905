"""``solver.window`` as its margins (issue 33; python/ttbi/schema/window.py): the case's table
``{ahead_m, behind_m}`` runs the moving window with those margins, the same run as the core's
``window_margins`` (``ttbi._core.run([model], window_margins=(ahead_m, behind_m))``, which was the only
way to give them before), bit for bit; the case file reads and writes it; the result says what was
asked. Refusals of bad margins are in tests/test_bad_input_catalogue.py.

Settings: 10 × 30 m, the seed train at 80 km/h, dt 2 ms, one record every 10 steps, approach and
departure cut short (a few seconds of stepping).
"""
from __future__ import annotations

import numpy as np
from window_common import SOLVER, _quiet  # noqa: F401 (an autouse fixture)

import ttbi
from ttbi import _core
from ttbi.fe.simulate import prepare
from ttbi.files.case_toml import case_from_toml, case_to_toml
from ttbi.schema.window import WindowMargins


def _case(window) -> ttbi.Case:
    return ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * 10),
                     solver=ttbi.Solver(window=window, **SOLVER)).with_speed_kmh(80.0)


def test_the_case_reads_and_writes_its_margins():
    case = _case({"ahead_m": 45.0, "behind_m": 20})
    assert case.solver.window == WindowMargins(ahead_m=45.0, behind_m=20.0)
    text = case_to_toml(case)
    assert "[solver.window]" in text and case_from_toml(text) == case
    assert ttbi.Case.from_dict(ttbi.case_to_dict(case)) == case
    least = float(_core.WINDOW_MIN_MARGIN_M)
    assert least == 10.0  # (the core's MIN_MARGIN_M: the catalogue's refusals are about it)
    _case({"ahead_m": least, "behind_m": least})  # the least margin itself is allowed


def test_margins_run_the_cores_window_margins_bit_for_bit():
    """The case's margins against the core called with the same margins on the same model: the
    same arrays, bit for bit, and the result's window says what was asked and that it ran."""
    res = ttbi.simulate(_case({"ahead_m": 45.0, "behind_m": 20.0}))
    model, _, _ = prepare(_case("auto"))
    raw = _core.run([model], False, None, "auto", (45.0, 20.0))[0]
    w = res.attrs["window"]
    assert w["used"] is True and w["mode"] == {"ahead_m": 45.0, "behind_m": 20.0}
    assert w["ahead_m"] >= 45.0 and w["behind_m"] >= 20.0 and w["jumps"] == raw["window"]["jumps"]
    for key, got in (("section_displacement", res.bridge._d), ("section_acceleration", res.bridge._a),
                     ("contact_force", res.contact_force)):
        assert np.asarray(got).tobytes() == np.asarray(raw[key]).tobytes(), key
    auto = ttbi.simulate(_case("auto"))  # other margins, another run: the margins were used
    assert auto.attrs["window"]["used"] is True
    assert auto.bridge._a.tobytes() != res.bridge._a.tobytes()


def test_an_ensemble_passes_each_cases_margins():
    cases = [_case({"ahead_m": 45.0, "behind_m": 20.0}), _case("off")]
    many = ttbi.simulate_many(cases)
    one = ttbi.simulate(cases[0])
    assert many[0].attrs["window"]["used"] is True and many[1].attrs["window"]["used"] is False
    assert many[0].bridge._d.tobytes() == one.bridge._d.tobytes()
