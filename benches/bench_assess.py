"""Assessment benchmark (issues 26, 37): the whole ``ttbi.assess`` of the seed case (no figures,
no interaction tier, its output folder written, as ``ttbi assess --out DIR`` runs) against the
core time of its own screening passages, IN THE SAME PROCESS, at the seed's line speed of
80 km/h and at 250 km/h (target: within 2x at both, in wall time). The core calls
``ttbi._core.screen`` the assessment makes are recorded (their arguments) and timed inside the
assessment; after it, the same calls are replayed alone (the core screening of the same
passages, nothing else). Prints both, the ratio, the CPU model and the load average. The
assessment's overhead is everything else: the flowchart and frequencies, the speed grids, the
rows, the FE re-run of the governing passage, the LM71 influence lines, the report files.

The target is the wall ratio (what the user waits for): the assessment computes the static
checks, the envelopes and the report's runs table in a second thread while the core steps the FE
cross-check passage (the core releases the GIL), so on an idle machine its CPU ratio (printed
below it) is above its wall ratio. The FE passage's own core time (``_core.run``) is printed
too: it is work the screening does not do, so 1 + its share of the core screening is the least
ratio any Python could reach.

    python benches/bench_assess.py                        # V = 80 and 250 km/h, best of 3 turns
    python benches/bench_assess.py --line-speed-kmh=300 --repeats=5
    python benches/bench_assess.py --smoke                # V = 160 km/h, one turn
Also prints the core builds (models, decks) of one assessment (``_core.build_counts``).

Beside the wall times, the same ratio in CPU time (``time.process_time``: this process, every
thread): on a machine shared with other jobs the screening's threads (every core by default) wait
for cores while the single-threaded parts (the FE passage, the Python) lose less, so the wall
ratio moves by ±30 % from turn to turn (measured 2.3-3.9x for one build within minutes at load
2-4 on 2 cores); the CPU ratio counts the work each side does, not who had the cores. On an idle
machine the wall ratio is the one a user sees (the screening then has every core to itself).
"""
import os
import sys
import tempfile
import time
import warnings

from bench_screen import cpu_facts

import ttbi
from ttbi import _core

warnings.simplefilter("ignore", ttbi.ResolutionWarning)


class Recorder:
    """Wraps ``_core.<name>`` (``screen``, ``run``): keeps every call's arguments and the time
    spent in it."""

    def __init__(self, name="screen"):
        self.calls, self.seconds, self._screen = [], 0.0, getattr(_core, name)

    def __call__(self, *args, **kwargs):
        self.calls.append((args, kwargs))
        t = time.perf_counter()
        try:
            return self._screen(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - t


def one_turn(line_speed_kmh):
    rec, fe = Recorder(), Recorder("run")
    _core.screen, _core.run = rec, fe
    try:
        t, c = time.perf_counter(), time.process_time()
        counts = getattr(_core, "build_counts", lambda: {"model": 0, "deck": 0})  # (absent before issue 37)
        builds = dict(counts())
        with tempfile.TemporaryDirectory() as out:
            a = ttbi.assess(ttbi.Case(), line_speed_kmh, figures=False, interaction=False, out=out)
            whole, whole_cpu = time.perf_counter() - t, time.process_time() - c
        builds = {k: v - builds[k] for k, v in counts().items()}
    finally:
        _core.screen, _core.run = rec._screen, fe._screen
    t, c = time.perf_counter(), time.process_time()
    for args, kwargs in rec.calls:  # the same passages, the core alone
        _core.screen(*args, **kwargs)
    replay, replay_cpu = time.perf_counter() - t, time.process_time() - c
    return whole, rec.seconds, replay, len(a.runs), len(rec.calls), builds, whole_cpu, replay_cpu, fe.seconds


def main(speeds_kmh, repeats):
    model, _, load = cpu_facts()  # (one reader of the CPU's facts: bench_screen's)
    ncpu = os.cpu_count()
    print(f"CPU: {model}; {ncpu} cores; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} "
          "(a loaded machine slows both sides; the ratio is what counts)")
    with tempfile.TemporaryDirectory() as out:  # warm-up: imports (the writers' too: pyarrow)
        ttbi.assess(ttbi.Case(), 100.0, figures=False, interaction=False, universal=["HSLM-A1"], out=out)
    for v in speeds_kmh:
        report(v, repeats)


def report(line_speed_kmh, repeats):
    turns = [one_turn(line_speed_kmh) for _ in range(repeats)]
    whole = min(t[0] for t in turns)
    inside = min(t[1] for t in turns)
    replay = min(t[2] for t in turns)
    rows, calls, builds = turns[0][3], turns[0][4], turns[0][5]
    print(f"seed case, V = {line_speed_kmh:g} km/h: {rows} screening rows (speed x bound x train) in {calls} core calls; "
          f"best of {repeats}")
    print(f"  ttbi.assess (no figures, no interaction, output folder written): {whole:.2f} s  (of which in "
          f"_core.screen: {inside:.2f} s); core builds: {builds['model']} models, {builds['deck']} decks")
    print(f"  core screening of the same passages alone: {replay:.2f} s")
    fe = min(t[8] for t in turns)
    print(f"  the FE cross-check passage inside it (_core.run): {fe:.2f} s = {fe / replay:.2f}x the core screening "
          f"(the floor of the ratio is 1 + this)")
    print(f"  ratio whole / core screening (wall): {whole / replay:.2f}x  (target <= 2x)")
    print("  per turn (whole, in core, core alone): " + "; ".join(f"{a:.2f} {b:.2f} {c:.2f}" for a, b, c, *_ in turns)
          + "; each turn's own ratio (its assessment, then its replay): "
          + ", ".join(f"{t[0] / t[2]:.2f}x" for t in turns))
    wc, rc = min(t[6] for t in turns), min(t[7] for t in turns)
    print(f"  CPU time (every thread): whole {wc:.2f} s, core screening alone {rc:.2f} s: ratio {wc / rc:.2f}x; per turn "
          + "; ".join(f"{t[6]:.2f} {t[7]:.2f}" for t in turns))


if __name__ == "__main__":
    args = dict(a.lstrip("-").split("=", 1) if "=" in a else (a.lstrip("-"), "1") for a in sys.argv[1:])
    smoke = "smoke" in args
    speeds = [160.0] if smoke else [float(args["line-speed-kmh"])] if "line-speed-kmh" in args else [80.0, 250.0]
    main(speeds, 1 if smoke else int(args.get("repeats", 3)))
