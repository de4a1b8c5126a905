"""Ensemble benchmark (issue 11): passages per core-second of ``ttbi.simulate_many`` on
lockstep ensembles of 1, 4, 8, 16 and 32 members, against the same passages run one by one
through ``ttbi.simulate`` IN THE SAME PROCESS (interleaved, best of the repetitions, so a slow
spell of the machine hits both), and the peak resident memory of a process that runs only the
ensemble.

Ensembles: the seed case at 80 km/h on FRA class 6 with a different seed per member (same
speed: every member's wheels sit on the same functionals), and a mixed group at 35-80 km/h
(different seeds and speeds: members end at different steps and share no wheel positions).

    python benches/bench_ensemble.py            # full
    python benches/bench_ensemble.py --smoke    # short passages, ensembles of 1 and 4 (CI)
"""
import json
import os
import resource
import subprocess
import sys
import time
import warnings

import numpy as np

import ttbi

warnings.simplefilter("ignore", ttbi.ResolutionWarning)


def fra(seed):
    return ttbi.Irregularity(type="fra", fra_class=6, seed=seed, dx_m=0.1)


def ensemble(kind, k, smoke):
    solver = ttbi.Solver(approach_m=2.0, departure_m=0.0, dt_s=2e-3) if smoke else ttbi.Solver()
    base = ttbi.Case(solver=solver)
    if kind == "seed":
        return [base.replace(irregularity=fra(s + 1)).with_speed_kmh(80.0) for s in range(k)]
    speeds = np.linspace(35.0, 80.0, k) if k > 1 else [57.5]
    return [base.replace(irregularity=fra(s + 1)).with_speed_kmh(float(v)) for s, v in enumerate(speeds)]


def peak_mb_of(kind, k, smoke):
    """Peak RSS (MB) of a fresh process that builds and runs only this ensemble."""
    code = ("import resource, sys, warnings; sys.path.insert(0, %r); import bench_ensemble as b, ttbi; "
            "warnings.simplefilter('ignore'); ttbi.simulate_many(b.ensemble(%r, %d, %r)); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)") % (os.path.dirname(os.path.abspath(__file__)), kind, k, smoke)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(smoke):
    sizes = (1, 4) if smoke else (1, 4, 8, 16, 32)
    reps = 1 if smoke else 2
    print(f"{'ensemble':<24} {'k':>3} {'steps':>7} {'alone s':>8} {'ensemble s':>10} {'alone p/cs':>10} {'ens p/cs':>9} {'gain':>6} {'peak MB':>8}")
    for kind in ("seed", "mixed"):
        for k in sizes:
            cases = ensemble(kind, k, smoke)
            best_alone, best_ens = float("inf"), float("inf")
            for _ in range(reps):
                t0 = time.process_time()
                alone = [ttbi.simulate(c) for c in cases]
                best_alone = min(best_alone, time.process_time() - t0)
                t0 = time.process_time()
                many = ttbi.simulate_many(cases)
                best_ens = min(best_ens, time.process_time() - t0)
            assert [r.info["ensemble_size"] for r in many] == [k] * k
            assert all(np.array_equal(a.contact_force, b.contact_force) for a, b in zip(alone, many))
            steps = sum(r.n_steps for r in many)
            peak = peak_mb_of(kind, k, smoke) if (k == 16 or smoke) else float("nan")
            name = "seed 80 km/h, seeds" if kind == "seed" else "mixed 35-80 km/h"
            print(f"{name:<24} {k:>3} {steps:>7} {best_alone:>8.2f} {best_ens:>10.2f} {k / best_alone:>10.2f} {k / best_ens:>9.2f} "
                  f"{best_alone / best_ens:>5.2f}x {peak:>8.0f}")
    print("(p/cs = passages per core-second: process CPU time, best of %d; alone = the same passages one by one "
          "through ttbi.simulate in this process)" % reps)
    if smoke:
        print("(smoke run: shortened passages)")


if __name__ == "__main__":
    main("--smoke" in sys.argv)
