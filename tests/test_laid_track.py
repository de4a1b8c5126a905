"""A track laid beyond the decks only (``track.laid_beyond_decks_m``, moving forces): the deck
responds as on the track under the whole train, and each axle takes up and gives back its load
as the core says (sin² over ``load_ramp_m`` at either end of the track, nothing off it).

The reference of the first test is an independent run of the same passage on the track laid
under the whole train (the model every other verification test checks), not a formula shared with
the truncation. Tolerance 1e-6 of each history's own peak: every axle within 40 m of the deck
carries its whole load, and the load the laid track leaves out is 40 m and more from the deck,
where a deck feels a train at about 3e-7 of its peak deflection (log-linear between 2.5e-6 at
30 m and 3.5e-9 at 60 m ahead of the front axle, measured on 8 × 30 m with the seed train:
rust/fe/stepper/window/mod.rs, DEFAULT_AHEAD_M). Measured here: 1.7e-7 and 3.2e-7 (acceleration
at 160 and 300 km/h), at most 5e-8 for the rest (docs/model.md §6)."""
from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

import ttbi
from ttbi.schema.trains import hslm_a_axles

INF = float("inf")

DECK_HISTORIES = ("section_displacement", "section_velocity", "section_acceleration", "section_moment", "section_shear",
                  "section_rotation", "deck_end_displacement", "deck_end_rotation")


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ttbi.ResolutionWarning)
        yield


def _hslm_case(speed_kmh: float) -> ttbi.Case:
    x, p = hslm_a_axles(1)  # HSLM-A1: 400 m of axles, far longer than the 30 m span
    mf = ttbi.MovingForce(axle_loads_N=tuple(p), axle_offsets_m=tuple(x), length_m=x[-1])
    return ttbi.Case(train=ttbi.Train(speed_kmh=speed_kmh, vehicles=(mf,)))


def _laid(case: ttbi.Case, beyond_m: float) -> ttbi.Case:
    return case.replace(track=dataclasses.replace(case.track, laid_beyond_decks_m=beyond_m))


@pytest.mark.parametrize("speed_kmh", [160.0, 300.0])
def test_the_deck_responds_as_on_the_track_under_the_whole_train(speed_kmh):
    whole = ttbi.simulate(_hslm_case(speed_kmh))
    laid = ttbi.simulate(_laid(_hslm_case(speed_kmh), 60.0))  # the least the core allows
    assert laid.n_dof < 0.4 * whole.n_dof  # (what it is for: the track under 400 m of train is gone)
    a, b = whole._arrays(), laid._arrays()
    for k in DECK_HISTORIES:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        assert x.shape == y.shape and x.size, k
        peak = np.abs(x).max(axis=0)
        live = peak > 0  # (the end displacement on rigid supports is 0 on both)
        assert live.any() or k == "deck_end_displacement", k
        err = (np.abs(x - y).max(axis=0)[live] / peak[live]).max() if live.any() else np.abs(y).max()
        assert err <= 1e-6, (k, err)
    # The every-step peaks (between samples too) and the summary's span peaks.
    for k in ("section_displacement", "section_velocity", "section_acceleration", "section_moment", "section_rotation"):
        x, y = getattr(whole.peaks, k, None), getattr(laid.peaks, k, None)
        if x is None:
            continue
        x, y = np.asarray(x), np.asarray(y)
        assert x.shape == y.shape and x.size, k
        assert np.abs(x - y).max() <= 1e-6 * np.abs(x).max(), k
    # A moving force's largest load is its load (no parabola over the ramp's corner), its least 0 (off the track).
    loads = np.asarray(whole.static_contact_force)
    assert laid.summary()["contact"]["max_force_N"] == loads.max() == whole.summary()["contact"]["max_force_N"]
    assert laid.summary()["contact"]["min_force_N"] == 0.0
    sw, sl = whole.summary()["spans"], laid.summary()["spans"]
    assert len(sw) == len(sl) == 1
    for k in ("midspan_max_deflection_m", "midspan_max_abs_acceleration_mps2"):
        assert sw[0][k] > 0 and abs(sl[0][k] - sw[0][k]) <= 1e-6 * sw[0][k], (k, sw[0][k], sl[0][k])


def test_an_axle_takes_up_its_load_as_sin2_over_the_ramp_and_none_off_the_track():
    P = 1.7e5
    mf = ttbi.MovingForce(axle_loads_N=(P,), axle_offsets_m=(0.0,))
    # The axle starts 70 m before the deck (off a track laid 60 m beyond it) and ends 110 m past
    # the deck's start (off its far end, 90 m): both ramps and both bare stretches are passed.
    case = ttbi.Case(train=ttbi.Train(speed_kmh=72.0, vehicles=(mf,)), track=dataclasses.replace(ttbi.Case().track, laid_beyond_decks_m=60.0),
                     solver=dataclasses.replace(ttbi.Case().solver, approach_m=70.0, departure_m=80.0))
    r = ttbi.simulate(case)
    facts = ttbi.resolve(case)  # (the core's facts of the model it runs)
    first, last = facts["load_zone_m"]
    ramp = facts["load_ramp_m"]
    sleepers = facts["sleeper_x_m"]
    # The running surface spans the sleepers, laid from 60 m before the deck to 60 m after it.
    assert (first, last) == (sleepers[0], sleepers[-1])
    spacing = case.track.sleeper_spacing_m
    assert abs(first + 60.0) <= spacing and abs(last - 90.0) <= spacing
    x = np.asarray(r.wheel_x)[:, 0]
    f = np.asarray(r.contact_force)[:, 0]
    s = np.clip(np.minimum(x - first, last - x) / ramp, 0.0, 1.0)
    want = P * np.sin(0.5 * np.pi * s) ** 2
    assert np.abs(f - want).max() <= 1e-9 * P
    assert (f[x < first] == 0).all() and (f[x > last] == 0).all() and (x < first).any() and (x > last).any()
    mid = (x > first + ramp) & (x < last - ramp)
    assert mid.any() and (f[mid] == P).all()


def test_the_screenings_fe_cross_check_runs_on_a_laid_track_and_says_so():
    a = ttbi.assess(ttbi.Case(), 160.0, figures=False, interaction=False, universal=["HSLM-A1"], engine="screen")
    note = a.checks["deck_acceleration"]["note"]
    assert "track laid 100 m beyond the decks" in note, note


def test_an_axle_on_the_ramp_at_the_start_bends_the_rail_by_its_fraction_of_the_load():
    """The static state at t = 0 (rust/fe/statics.rs) with the axle on the ramp, read from the rail
    under it, against the whole track with the whole load: the fraction sin²(π s / 2) times the
    deflection (linear statics). Tolerance 1e-5: the only other difference is the laid rail's free
    end 8 m from the axle, where the rail's bending under it has died out (1.4e-7 measured)."""
    P, x0 = 1.7e5, -52.0  # 8 m into the ramp of a track laid 60 m beyond the deck: s = 0.4
    mf = ttbi.MovingForce(axle_loads_N=(P,), axle_offsets_m=(0.0,))
    base = ttbi.Case(train=ttbi.Train(speed_kmh=72.0, vehicles=(mf,)), solver=dataclasses.replace(ttbi.Case().solver, approach_m=-x0))
    whole, laid = ttbi.simulate(base), ttbi.simulate(_laid(base, 60.0))
    first = ttbi.resolve(_laid(base, 60.0))["load_zone_m"][0]
    frac = math.sin(0.5 * math.pi * (x0 - first) / ttbi.resolve(base)["load_ramp_m"]) ** 2
    assert 0.2 < frac < 0.5
    w, lw = float(np.asarray(whole.rail_displacement)[0, 0]), float(np.asarray(laid.rail_displacement)[0, 0])
    assert w < 0 and abs(lw - frac * w) <= 1e-5 * abs(w), (lw, frac * w)


def test_a_case_laid_beyond_the_decks_is_assessed():
    """The user's own laid track is the one its moving forces run on (the cross-check's too); the
    bare deck's frequencies are read off the track under the whole train."""
    x, p = hslm_a_axles(1)
    mf = ttbi.MovingForce(axle_loads_N=tuple(p), axle_offsets_m=tuple(x), length_m=x[-1])
    c = ttbi.Case(train=ttbi.Train(speed_kmh=160.0, vehicles=(mf,)), track=dataclasses.replace(ttbi.Case().track, laid_beyond_decks_m=80.0))
    a = ttbi.assess(c, 160.0, figures=False, interaction=False, universal=["HSLM-A1"], engine="screen")
    assert "track laid 80 m beyond the decks" in a.checks["deck_acceleration"]["note"]
    assert not a.failed_runs


_MF = {"type": "moving_force", "axle_loads_N": [1e5, 1e5], "axle_offsets_m": [0.0, 2.5]}


@pytest.mark.parametrize("d, needle", [
    # The bad-input catalogue's contract (tests/test_bad_input_catalogue.py) for the core's rule
    # (rust/spec/rules.rs): at least 60 m (the 20 m load ramp and 40 m more), on a rail, not with
    # max_train_length_m, for moving forces only.
    pytest.param({"track": {"laid_beyond_decks_m": 30.0}, "train": {"vehicles": [_MF]}}, "track.laid_beyond_decks_m = 30.0: must be a length of at least 60 m",
                 id="laid_too_short"),
    pytest.param({"track": {"laid_beyond_decks_m": INF}, "train": {"vehicles": [_MF]}}, "track.laid_beyond_decks_m = inf: must be finite",
                 id="laid_inf"),
    pytest.param({"track": {"laid_beyond_decks_m": 100.0}}, "track.laid_beyond_decks_m = 100.0: vehicle 0 of the train is not a moving force",
                 id="laid_under_cars"),
    pytest.param({"track": {"laid_beyond_decks_m": 100.0, "max_train_length_m": 500.0}, "train": {"vehicles": [_MF]}},
                 "track.laid_beyond_decks_m = 100.0 with track.max_train_length_m set", id="laid_and_max_train_length"),
    pytest.param({"track": {"laid_beyond_decks_m": 100.0, "preset": "none"}, "train": {"vehicles": [_MF]}},
                 "track.laid_beyond_decks_m = 100.0: track.preset = 'none' has no track to lay", id="laid_without_rail"),
])
def test_a_laid_track_is_refused_for_what_it_cannot_carry(d, needle):
    """Refused when the case is made (ttbi.CaseError naming the field, the value and what is
    allowed), each branch of the rule by its own words."""
    with pytest.raises(ttbi.CaseError) as e:
        ttbi.Case.from_dict(d)
    assert needle in str(e.value), (needle, str(e.value))
