"""Moving forces on a track laid beyond the decks (``track.laid_beyond_decks_m``) against the track
under the whole train, in one process: the passage's time (best of ``--repeats``), its ratio to
the whole track's, the DOFs, and the largest difference of every deck history over its own peak
(acceleration apart from the rest). The passages: the seed assessment's FE cross-check (the
governing screening passage re-run on the FE model, captured from ``ttbi.assess`` at the line
speeds given) and HSLM-A1 as moving forces on the seed case.

    python benches/bench_laid_track.py                     # line speeds 80 and 250 km/h, D = 60, 100, 150 m
    python benches/bench_laid_track.py --speeds=80 --laid=100 --repeats=5
"""
import dataclasses
import os
import sys
import tempfile
import time
import warnings

import numpy as np
from bench_screen import cpu_facts

import ttbi
from ttbi.assessment import tiers
from ttbi.schema.trains import hslm_a_axles

warnings.simplefilter("ignore", ttbi.ResolutionWarning)
HISTORIES = ("section_displacement", "section_velocity", "section_acceleration", "section_moment", "section_shear",
             "section_rotation", "deck_end_rotation")


def cross_check_case(line_speed_kmh):
    """The case of the assessment's FE cross-check passage, on the track under the whole train."""
    seen = []
    real = tiers.run_sweep

    def keep(base, *args, **kwargs):
        seen.append(base)
        return real(base, *args, **kwargs)
    tiers.run_sweep = keep
    try:
        with tempfile.TemporaryDirectory() as out:
            ttbi.assess(ttbi.Case(), line_speed_kmh, figures=False, interaction=False, out=out)
    finally:
        tiers.run_sweep = real
    c = seen[-1]
    return c.replace(track=dataclasses.replace(c.track, laid_beyond_decks_m=None))


def timed(case, repeats):
    best, res = float("inf"), None
    for _ in range(repeats):
        t = time.perf_counter()
        res = ttbi.simulate(case)
        best = min(best, time.perf_counter() - t)
    return res, best


def errors(whole, laid):
    a, b = whole._arrays(), laid._arrays()
    acc, rest = 0.0, 0.0
    for k in HISTORIES:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        peak = np.abs(x).max(axis=0)
        live = peak > 0
        if not live.any():
            continue
        e = float((np.abs(x - y).max(axis=0)[live] / peak[live]).max())
        acc, rest = (max(acc, e), rest) if k == "section_acceleration" else (acc, max(rest, e))
    return acc, rest


def compare(label, case, laid_m, repeats):
    whole, tw = timed(case, repeats)
    print(f"{label}: whole track {whole.n_dof} DOFs, {whole.n_steps} steps, {tw:.3f} s")
    for d in laid_m:
        laid, tl = timed(case.replace(track=dataclasses.replace(case.track, laid_beyond_decks_m=d)), repeats)
        acc, rest = errors(whole, laid)
        print(f"  laid {d:g} m beyond the decks: {laid.n_dof} DOFs, {tl:.3f} s = {tl / tw:.2f}x the whole track's; "
              f"largest difference over its peak: acceleration {acc:.1e}, the other histories {rest:.1e}")


def main():
    args = dict(a.lstrip("-").split("=", 1) for a in sys.argv[1:] if "=" in a)
    speeds = [float(v) for v in args.get("speeds", "80,250").split(",")]
    laid_m = [float(v) for v in args.get("laid", "60,100,150").split(",")]
    repeats = int(args.get("repeats", 3))
    model, _, load = cpu_facts()
    print(f"CPU: {model}; {os.cpu_count()} cores; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; best of {repeats}")
    for v in speeds:
        c = cross_check_case(v)
        compare(f"seed assessment at {v:g} km/h, its FE cross-check ({c.train.speed_kmh:.2f} km/h)", c, laid_m, repeats)
    x, p = hslm_a_axles(1)
    mf = ttbi.MovingForce(axle_loads_N=tuple(p), axle_offsets_m=tuple(x), length_m=x[-1])
    for v in (160.0, 300.0):
        compare(f"HSLM-A1 as moving forces on the seed case, {v:g} km/h",
                ttbi.Case(train=ttbi.Train(speed_kmh=v, vehicles=(mf,))), laid_m, repeats)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
