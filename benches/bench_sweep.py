"""Throughput of ttbi.sweep: sequential in this process vs 2 local worker processes vs a 2-worker
Dask LocalCluster, on the same grid (speeds x FRA seeds), in the same process.

    python benches/bench_sweep.py            # 200 runs of one seed car over the 30 m span (~0.2 s each)
    python benches/bench_sweep.py --smoke    # 20 runs of a sprung mass on a bare 20 m beam (seconds)

The process pool's start-up (spawned workers importing ttbi) is inside its timing; the Dask
cluster's start-up is printed apart (a cluster is started once for many sweeps). Every variant's
numbers are checked equal to the sequential run's.
"""
import argparse
import os
import sys
import time
import warnings

import numpy as np

import ttbi

CAR = {"train": {"cars": 1}, "track": {"extension_m": 5.0}, "irregularity": {"type": "fra"},
       "solver": {"dt_s": 0.002, "approach_m": 5.0, "departure_m": 5.0}}
TINY = {"train": {"vehicles": [{"type": "sprung_mass"}]}, "track": {"preset": "none"}, "bridge": {"spans_m": [20.0]},
        "irregularity": {"type": "fra"}, "solver": {"dt_s": 0.002, "approach_m": 0.0, "departure_m": 0.0}}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true", help="20 tiny runs: checks the bench works in a few seconds")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    warnings.simplefilter("ignore", ttbi.ResolutionWarning)
    case = ttbi.Case.from_dict(TINY if args.smoke else CAR)
    n_speeds, n_seeds = (4, 5) if args.smoke else (10, 20)
    grid = {"train.speed_kmh": list(np.linspace(35.0, 80.0, n_speeds).round(3)), "irregularity.seed": range(n_seeds)}
    n = n_speeds * n_seeds
    cols = lambda df: df.drop(columns=["wall_time_s"])
    print(f"bench_sweep: {n} runs ({'sprung mass, bare 20 m beam' if args.smoke else 'one seed car, 30 m span, FRA 6, dt 2 ms'}), "
          f"{os.cpu_count()} cores on this machine, {args.workers} workers")

    t = time.perf_counter()
    seq = ttbi.sweep(case, grid, executor="serial")
    t_seq = time.perf_counter() - t
    step = lambda df: f"stepping {df['wall_time_s'].mean():.3f} s/run"  # per-run core time: shows CPU contention
    print(f"  sequential (this process): {t_seq:7.2f} s  {n / t_seq:7.1f} runs/s  (1.00x)  {step(seq)}")

    t = time.perf_counter()
    pool = ttbi.sweep(case, grid, workers=args.workers)
    t_pool = time.perf_counter() - t
    assert cols(pool).equals(cols(seq)), "process pool numbers differ from the sequential run"
    print(f"  process pool, {args.workers} workers:   {t_pool:7.2f} s  {n / t_pool:7.1f} runs/s  ({t_seq / t_pool:.2f}x, pool start-up included)  {step(pool)}")

    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        print("  dask: not installed (pip install \"ttbi[distributed]\")")
        return 0
    t = time.perf_counter()
    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        t_up = time.perf_counter() - t
        t = time.perf_counter()
        dask = ttbi.sweep(case, grid, scheduler=client)
        t_dask = time.perf_counter() - t
    assert cols(dask).equals(cols(seq)), "Dask numbers differ from the sequential run"
    print(f"  Dask LocalCluster, {args.workers} workers: {t_dask:7.2f} s  {n / t_dask:7.1f} runs/s  ({t_seq / t_dask:.2f}x; cluster start-up {t_up:.1f} s apart)  {step(dask)}")
    print(f"  load average (1 min) at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
