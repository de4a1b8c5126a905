"""A track laid beyond the decks only (``track.laid_beyond_decks_m``, moving forces): the deck
responds as on the track under the whole train, and each axle takes up and gives back its load
as the core says (sin² over ``load_ramp_m`` at either end of the track, nothing off it).

The reference of the first test is an independent run of the same passage on the track laid
under the whole train (the model every other verification test checks), not a formula shared with
the truncation. Tolerance 1e-6 of each history's own peak: every axle within 40 m of the deck
carries its whole load, and an axle 30 m short of a deck moves it by 1.7e-5 of its peak
acceleration and 2.5e-6 of its peak deflection, 3.5e-9 at 60 m (measured on 8 × 30 m with the
seed train); measured here 1.7e-7 and 3.2e-7 (acceleration at 160 and 300 km/h), at most 5e-8 for
the rest (docs/model.md §6)."""
from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

import ttbi
from ttbi.schema.trains import hslm_a_axles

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
    sw, sl = whole.summary(), laid.summary()
    for k, v in sw.items():
        if k.startswith(("bridge", "deck", "max_deck", "max_bridge")) and isinstance(v, float) and math.isfinite(v) and v:
            assert abs(sl[k] - v) <= 1e-6 * abs(v), (k, v, sl[k])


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
