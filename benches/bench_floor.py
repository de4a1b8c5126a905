"""The seed passage against the floor (issue 33): CPU time of ``ttbi.simulate`` of the seed case
at 80 km/h with FRA 6 over one forward–backward solve with the stored effective factor
(``ttbi._core.timing_references``: faer's simplicial substitution, median of 200 blocks of 10),
both in this process. CPU time for the passage, not wall: on a shared machine the process's own
time moves less with the load. Each of ``reps`` rounds (after a warm-up) times one passage and
then the floor, so that a ratio compares a passage with a solve timed moments later under the
same load; printed: every round's ratio, the best and the median.

    python benches/bench_floor.py [label] [--reps N]      # N = 5 by default
"""
import json
import os
import statistics
import sys
import time
import warnings

import ttbi

warnings.simplefilter("ignore", ttbi.ResolutionWarning)


def main(label: str, reps: int) -> None:
    fra6 = ttbi.Irregularity(type="fra", fra_class=6, seed=1, dx_m=0.1)
    case = ttbi.Case(irregularity=fra6).with_speed_kmh(80.0)
    spec = json.dumps(ttbi.build_spec(case))
    ttbi.simulate(case)
    load0 = os.getloadavg()[0]
    ratios, passages, solves = [], [], []
    res = None
    for _ in range(reps):
        c0 = time.process_time()
        res = ttbi.simulate(case)
        passages.append(time.process_time() - c0)
        solves.append(ttbi._core.timing_references(spec, 2000, 1)[0])
        ratios.append(passages[-1] / res.n_steps / solves[-1])
    best = min(range(reps), key=lambda i: ratios[i])
    print(f"{label}: load {load0:.2f} -> {os.getloadavg()[0]:.2f}; {res.n_steps} steps; rounds: "
          + ", ".join(f"{r:.2f}x" for r in ratios))
    print(f"{label}: best {ratios[best]:.2f}x the floor (passage CPU {passages[best]:.3f} s, "
          f"{1e6 * passages[best] / res.n_steps:.1f} us per step, one solve {1e6 * solves[best]:.1f} us), "
          f"median {statistics.median(ratios):.2f}x; columns {res.info['columns_computed']}")


if __name__ == "__main__":
    args = sys.argv[1:]
    n = 5
    if "--reps" in args:
        i = args.index("--reps")
        n = int(args[i + 1])
        del args[i:i + 2]
    main(args[0] if args else "this build", n)
