"""The ``ttbi`` command: run a case, list presets, show a resolved case, sweeps, modes, checks.

Every failure is one line on stderr, ``ttbi: error: <what, where, what to do>``, and an exit
code (``EXIT_CODES``); ``--debug`` or ``TTBI_DEBUG=1`` add the traceback."""
from __future__ import annotations

import argparse
import os
import sys
import warnings
from typing import Optional

from ttbi.cli.progress import PlainProgress, _hms, _progress_bar, _sweep_progress  # noqa: F401
from ttbi.cli.stopped import Stage, message, study_kept
from ttbi.cli.typed import terminal_streams
from ttbi.errors import CaseError, OutputError
from ttbi.files.atomic import atomic_write_json, check_output_dir, write_result_dir
from ttbi.files.case_toml import case_to_toml, load_case
from ttbi.schema import presets, trains
from ttbi.schema.case import Case
from ttbi.studies.grid import MAX_POINTS

EXIT_CODES = {
    0: "success",
    1: "a run failed (diverged), or some runs of a sweep failed; ttbi assess: incomplete (a run failed, or a required check not evaluated)",
    2: "bad input: a case field, a command-line option, a case file, an output folder, the environment",
    3: "ttbi check: at least one design check fails; ttbi assess: a check the code requires fails",
    4: "a file could not be written (no space left, not writable) or read (a damaged result file)",
    5: "ttbi assess --verify: the rerun's results differ from the report's (results_sha256)",
    70: "internal error (please report it, with the output of --debug)",
    130: "interrupted (Ctrl-C, SIGINT); the line says what is kept (a study's finished runs: the same command resumes)",
    141: "standard output closed early (e.g. piped into head): a normal end, nothing more is printed",
    143: "terminated (SIGTERM); nothing half-written is left, and the line says what is kept",
}
# One error line stays readable: a message longer than this (a huge value echoed) is cut.
MAX_MESSAGE_CHARS = 2000


def _load(path, command: str = "run"):
    if path is None:
        return Case()
    from ttbi.files.case_toml import sweep_table_note
    note = sweep_table_note(path, command)
    if note:
        print(note, file=sys.stderr)
    return load_case(path)


def summary_table(summary: dict, case: Case, window: Optional[dict] = None) -> str:
    """The headline figures of a run as a compact two-column table; ``window``: the run's
    ``attrs["window"]`` (what was stepped: the full model or the moving window)."""
    rows = [("speed", f"{summary['speed_kmh']:.1f} km/h"), ("track", case.track.preset),
            ("irregularity", case.irregularity.type + (f" class {case.irregularity.fra_class}, seed {case.irregularity.seed}" if case.irregularity.type in ("fra", "fra_rad") else "")),
            ("DOFs / steps", f"{summary['n_dof']} / {summary['n_steps']}  (dt {summary['dt_s'] * 1e3:g} ms)"),
            ("wall time", f"{summary['wall_time_s']:.2f} s")]
    if window is not None and window["used"]:
        behind = (f"{window['decks_continued']} decks left it >= {window['behind_m']:.0f} m behind into its reduced tail"
                  if window.get("decks_continued") else "no deck left it")
        rows.append(("model", f"moving window, >= {window['ahead_m']:.0f} m ahead, {behind}, estimated error "
                              f"{window['estimated_error']:.1e} (solver.window = 'off': the full model)"))
    elif window is not None:
        rows.append(("model", "full model"))
    for s in summary["spans"]:
        rows.append((f"span {s['index'] + 1} ({s['length_m']:g} m) midspan max deflection", f"{s['midspan_max_deflection_m'] * 1e3:.3f} mm"))
        rows.append((f"span {s['index'] + 1} midspan max |acceleration|", f"{s['midspan_max_abs_acceleration_mps2']:.4f} m/s²"))
    c = summary["contact"]
    cb = c.get("bridge") or {}
    if cb.get("max_force_N") is not None:
        rows.append(("contact force min / max on the bridge", f"{cb['min_force_N'] / 1e3:.2f} / {cb['max_force_N'] / 1e3:.2f} kN"))
        rows.append(("max unloading dQ/Q on the bridge", f"{cb['max_unloading_ratio']:.3f}  (wheelset {cb['max_unloading']['wheelset']} at x = {cb['max_unloading']['x_m']:.2f} m)"))
        rows.append(("loss of contact on the bridge", "yes" + f" ({cb['loss_time_s'] * 1e3:.1f} ms)" if cb["loss_of_contact"] else "no"))
    rows.append(("contact force min / max, whole run", f"{c['min_force_N'] / 1e3:.2f} / {c['max_force_N'] / 1e3:.2f} kN"))
    rows.append(("loss of contact, whole run", "yes" + f" ({c['loss_time_s'] * 1e3:.1f} ms)" if c["loss_of_contact"] else "no"))
    rows.append(("car body max |acceleration|", f"{summary['vehicles']['max_abs_body_acceleration_mps2']:.4f} m/s²"))
    w = max(len(a) for a, _ in rows)
    return "\n".join(f"  {a:<{w}}  {b}" for a, b in rows)


def _one_value_sets(items):
    """``--set key=value`` items of a command that runs one case, as {path: value}."""
    from ttbi.studies.grid import parse_values
    changes = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not key.strip():
            raise CaseError(f"--set {item!r}: expected key=value, e.g. --set track.preset=ballastless")
        values = parse_values(text.strip(), key.strip())
        if len(values) != 1:
            raise CaseError(f"--set {item!r}: takes key=value with one value (ttbi sweep runs several; "
                            "a list value is written [a, b])")
        changes[key.strip()] = values[0]
    return changes


def _stream_dir(args, case):
    """``ttbi run --stream``: a temporary folder in ``--out`` (made if need be, as ``.ttbi-tmp-<pid>-*``,
    which the next write removes if this process is killed) for the streamed result.nc, and
    whether ``--out`` was made for it; (None, False) without ``--stream``. The case's
    ``stream_to`` refusals (``output.full_field``) come first, before any folder is made."""
    if not args.stream:
        return None, False
    import tempfile

    from ttbi.fe.stream import refuse_full_field
    from ttbi.files.atomic import TMP_DIR_PREFIX
    refuse_full_field(case.output.full_field, "--stream")
    made = not os.path.exists(Stage.out)
    os.makedirs(Stage.out, exist_ok=True)
    return tempfile.mkdtemp(prefix=f"{TMP_DIR_PREFIX}{os.getpid()}-", dir=Stage.out), made


def _run_and_write(args, case, had_results, figures):
    """cmd_run's run, checks and output folder; the figures drawn by ``figures`` (a
    FigureProcess) while this process evaluates the checks and writes result.nc. With
    ``--stream`` the run streams its records to result.nc (``ttbi.fe.stream``) in a temporary
    folder of ``--out``, moved into place with the other files."""
    import shutil
    stream_dir, made = _stream_dir(args, case)
    try:
        return _run_and_write_in(args, case, had_results, figures, stream_dir)
    except BaseException as e:
        if made:
            shutil.rmtree(Stage.out, ignore_errors=True)
        if stream_dir is not None and isinstance(e, OutputError):  # the file as the user will look for it
            err = OutputError(str(e).replace(stream_dir, Stage.out))
            err.errno, err.filename = e.errno, (e.filename or "").replace(stream_dir, Stage.out)
            raise err from None
        raise
    finally:
        if stream_dir is not None:
            shutil.rmtree(stream_dir, ignore_errors=True)


def _run_and_write_in(args, case, had_results, figures, stream_dir):
    from ttbi.fe.simulate import simulate
    bar, update = _progress_bar(args.quiet)
    Stage.name = "run"
    streamed = None if stream_dir is None else os.path.join(stream_dir, "result.nc")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            on_prepared = None if figures is None else (lambda facts, profile: figures.prepared(case, facts, profile))
            res = simulate(case, progress=update, on_prepared=on_prepared, stream_to=streamed)
    finally:
        if bar is not None:
            bar.close()
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    if figures is not None:
        figures.start(res)
    from ttbi.evaluation.checks import evaluate, references
    refs = references(case)
    summary = res.summary(checks=evaluate(res, references=refs))
    conv = None
    if args.convergence:
        from ttbi.studies.convergence import study_for_run
        Stage.name = "run"
        from ttbi.evaluation.checks import evaluate_with_references  # each mesh level with its own references
        conv = study_for_run(case, res, args.convergence, quiet=args.quiet, assess=evaluate_with_references)

    def write(tmp):
        from ttbi.files.atomic import atomic_write_bytes
        atomic_write_json(os.path.join(tmp, "summary.json"), summary)
        if streamed is None:
            res.to_netcdf(os.path.join(tmp, "result.nc"), summary=summary)
        names = ["summary.json", "result.nc"]
        if conv is not None:
            from ttbi.studies.convergence import write_csv
            names.append(os.path.basename(write_csv(conv, os.path.join(tmp, "convergence.csv"))))
        if figures is not None:
            for name, png in figures.result():
                atomic_write_bytes(os.path.join(tmp, name), png)
                names.append(name)
        if streamed is not None:  # (after the figures: their process reads the streamed file)
            from ttbi.fe.stream import set_summary
            set_summary(streamed, summary)
            os.replace(streamed, os.path.join(tmp, "result.nc"))
        return names

    Stage.name = "write" if not had_results else "rewrite"
    written = write_result_dir(Stage.out, write)
    Stage.name = "done"
    return written, summary, conv, res.attrs["window"]


def cmd_run(args) -> int:
    case = _load(args.case)
    if args.speed_kmh is not None:
        case = case.with_speed_kmh(args.speed_kmh)
    if args.set:
        from ttbi.studies.grid import apply_changes
        case = apply_changes(case, _one_value_sets(args.set))
    Stage.watch(check_output_dir(args.out), ["manifest.json"])  # before the run: a bad --out must not cost the run
    had_results = os.path.exists(os.path.join(args.out, "manifest.json"))
    figures = None
    if not args.no_figures:  # forked now: its matplotlib import overlaps the simulation
        from ttbi.plots.figure_process import FigureProcess
        figures = FigureProcess()
    try:
        written, summary, conv, window = _run_and_write(args, case, had_results, figures)
    finally:
        if figures is not None:
            figures.close()
    print(f"ttbi run: {args.case or 'built-in seed case (Cat Linh - Ha Dong, 30 m span)'}")
    print(summary_table(summary, case, window))
    from ttbi.evaluation.checks import table as checks_table
    print("design checks:\n" + checks_table(summary["checks"]))
    if conv is not None:
        from ttbi.studies.convergence import text_table
        print(text_table(conv))
    print("  wrote " + ", ".join(os.path.relpath(p) for p in written))
    return 0


def cmd_presets(args) -> int:
    from ttbi.excitation.spectra import SPECTRA
    from ttbi.fe.simulate import resolve
    from ttbi.schema.case import Train
    print("trains:")
    for name, p in trains.train_presets().items():
        f = resolve(Case(train=Train(preset=name)))
        n_veh, loads = len(f["vehicles"]), f["wheel_static_load_N"]
        length = sum(v["length_m"] for v in f["vehicles"])
        mass_t = sum(loads) / f["gravity_mps2"] / 1e3
        print(f"  {name}: {n_veh} vehicles, {length:.2f} m, {len(loads)} axles, {mass_t:.1f} t, "
              f"axle loads {min(loads) / 1e3:.1f}-{max(loads) / 1e3:.1f} kN, default {p['speed_kmh']:g} km/h  ({p['note']})")
    print("tracks (support chain on the bridge; the embankment is always ballasted):")
    for name, note in presets.TRACKS.items():
        print(f"  {name}: {note}")
    print("bridges:")
    for name, b in presets.BRIDGES.items():
        print(f"  {name}: spans {list(b['spans_m'])} m, EI {b['E_Pa'] * b['I_m4']:.3e} N m², "
              f"{b['mass_per_length_kg_per_m']:g} kg/m, damping {b['damping_ratio'] * 100:g} %  ({b['note']})")
    print("irregularity spectra ([irregularity] type = ...):")
    from ttbi.excitation import irregularity as irr
    examples = {"fra": irr.fra(6), "fra_rad": irr.fra_rad(6), "german": irr.german("low"), "sncf": irr.sncf("good"), "chinese_hsr": irr.chinese_hsr()}
    for name, note in SPECTRA.items():
        s = examples[name]
        print(f"  {name}: {note}; e.g. {s.name}: rms {s.rms() * 1e3:.2f} mm over {s.band_m[0]:g}-{s.band_m[1]:g} m")
    return 0


def cmd_show(args) -> int:
    print(case_to_toml(_load(args.case, "show")), end="")
    return 0


SWEEP_HELP = """Run a case at every point of a grid of changes and collect one row per run.

--set KEY=VALUES (repeatable) sets a case field by its dotted path (train.speed_kmh,
track.preset, track.pad_stiffness_N_per_m, irregularity.seed, solver.dt_s, ...); the runs are the
product of all --set lists (and of a [sweep] grid in the case file, which --set extends/replaces).
VALUES: a,b,c (a list) or start:stop[:step] (step 1 by default): every start + k*step up to stop,
stop INCLUDED when it lands on the grid, for integers and floats alike:
  35:80:15 -> 35, 50, 65, 80      0:19 -> 0, 1, ..., 19 (20 seeds)      0.5:1:0.25 -> 0.5, 0.75, 1.0
Every case is validated before anything runs. Each finished run is written at once to
DIR/runs/<id>.json (id: hash of the resolved case); running the same command again computes only
what is missing. Writes DIR/sweep.csv (and sweep.parquet with pyarrow) and, for sweeps over
train.speed_kmh, the figures sweep_acceleration.png, sweep_deflection.png, sweep_contact_force.png
and the table sweep_loss_of_contact.csv. A grid of more than --max-points runs (100 000) is refused
before anything is expanded. Exit code 1 when any run failed (exit codes: ttbi --help)."""


def _add_sweep_parser(sub) -> None:
    w = sub.add_parser("sweep", help="run a grid of cases (speeds, tracks, seeds, ...) into one table and figures",
                       description=SWEEP_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    w.add_argument("case", nargs="?", help="TOML case file, optionally with a [sweep] grid (default: the built-in seed case)")
    w.add_argument("--set", action="append", default=[], metavar="KEY=VALUES", help="a grid axis, e.g. train.speed_kmh=35:80:15")
    w.add_argument("--out", required=True, help="output directory (re-used: finished runs are not recomputed)")
    w.add_argument("--workers", type=int, help="local worker processes, >= 1 (default: all cores)")
    w.add_argument("--max-points", type=int, default=MAX_POINTS, metavar="N",
                   help=f"refuse a grid of more than N runs before anything is expanded (default {MAX_POINTS:,})")
    w.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (needs ttbi[distributed])")
    w.add_argument("--keep", action="append", default=[], metavar="HISTORY",
                   help="store a history per run in DIR/runs/<id>.npz, e.g. bridge.acceleration@15.0 or contact_force")
    w.add_argument("--retry-failed", action="store_true", help="run again the runs recorded as failed")
    w.add_argument("--no-figures", action="store_true", help="skip the figures")
    w.add_argument("--quiet", action="store_true", help="no progress")
    w.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    from ttbi.evaluation.checks import evaluate_with_references
    from ttbi.studies import grid, runstore
    from ttbi.studies import sweep as study
    if args.case is None:
        case, grids = Case(), []  # type: Case, list
    else:
        case, grids = grid.load_sweep(args.case)
    grids = grid.merge_sets(grids, args.set)
    if args.workers is not None and args.workers < 1:
        raise CaseError(f"--workers {args.workers}: must be >= 1 (leave it out to use all cores)")
    grid.check_size(grids, args.max_points, "--max-points")
    points = grid.grid_points(grids, args.max_points)
    check_output_dir(args.out)  # before any run: a bad --out must not cost the sweep
    Stage.watch(args.out, ["sweep.csv"])  # what Ctrl-C or SIGTERM leaves: the finished runs, said from the disk
    Stage.kept = study_kept(os.path.join(args.out, "runs"), "table", "the same command computes the rest")
    for g in grids:
        print("ttbi sweep: " + "; ".join(f"{k} = {_show_values(grid.grid_points({k: v}, args.max_points), k)}" for k, v in g.items())
              + f"  ({grid.count_points(g)} runs)" if g else "ttbi sweep: one run (no grid)")
    bar, update = _sweep_progress(args.quiet)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", runstore.StoreWarning)
            warnings.showwarning = lambda m, *a, **k: print(f"warning: {m}", file=sys.stderr)
            df = study.sweep(case, grids, out=args.out, scheduler=args.scheduler, keep=tuple(args.keep), workers=args.workers,
                             progress=update, retry_failed=args.retry_failed, assess=evaluate_with_references,
                             max_points=args.max_points)
    finally:
        if bar is not None:
            bar.close()
    written = [os.path.join(args.out, "sweep.csv")] + ([os.path.join(args.out, "sweep.parquet")]
                                                       if os.path.exists(os.path.join(args.out, "sweep.parquet")) else [])
    print(study.text_table(df))
    warns = sorted({w for rid in df["run_id"] for w in runstore.stored_warnings(args.out, rid)})
    for w in warns:
        print(f"warning: {w}", file=sys.stderr)
    if not args.no_figures and "train.speed_kmh" in df.attrs["grid_keys"] and df["train.speed_kmh"].nunique() > 1:
        from ttbi.plots.sweep_figures import sweep_figures
        written += sweep_figures(df, args.out)
    print("  wrote " + ", ".join(os.path.relpath(p) for p in written) + f", {os.path.relpath(args.out)}/runs/ ({len(points)} runs)")
    n_failed = int((df["status"] != "ok").sum())
    if n_failed:
        print(f"ttbi sweep: {n_failed} of {len(df)} runs failed (see the error column)", file=sys.stderr)
        return 1
    return 0


def _show_values(points, key) -> str:
    vals = [p[key] for p in points]
    return ", ".join(map(str, vals)) if len(vals) <= 8 else f"{vals[0]}, {vals[1]}, ..., {vals[-1]} ({len(vals)} values)"
def cmd_modes(args) -> int:
    """Natural frequencies, resonance speeds of the train's regular spacings, mode-shape figure."""
    from ttbi.fe.modes import modes, regular_spacings_m, resonance_speeds_kmh
    from ttbi.plots.figures import modes_figure
    case = _load(args.case, "modes")
    if args.n < 1:
        raise CaseError(f"--n {args.n}: the number of modes must be >= 1")
    if not args.no_figures:
        Stage.watch(check_output_dir(args.out), [f"modes_{args.system}.png"])  # before computing
    Stage.name = "run"
    freqs, shapes = modes(case, n=args.n, system=args.system)
    print(f"ttbi modes: {args.case or 'built-in seed case'}, system = {args.system}")
    for j, f in enumerate(freqs):
        print(f"  mode {j + 1}: {f:9.4f} Hz")
    print(f"resonance speeds v = f1 d / i (f1 = {freqs[0]:.4f} Hz), km/h:")
    spacings = regular_spacings_m(case.train)
    for (name, d), vs in zip(spacings.items(), resonance_speeds_kmh(freqs[0], spacings).values()):
        print(f"  {name} d = {d:g} m: " + ", ".join(f"i={i + 1}: {v:.1f}" for i, v in enumerate(vs)))
    if not args.no_figures:
        path = modes_figure(freqs, shapes, os.path.join(args.out, f"modes_{args.system}.png"),
                            title=f"mode shapes, {args.system} system")
        print(f"  wrote {os.path.relpath(path)}")
    return 0


def _speeds(text: str):
    """'100:420:5' (start:stop:step, stop included) or '35,80' (km/h)."""
    import numpy as np
    try:
        if ":" in text:
            a, b, c = (float(v) for v in text.split(":"))
            if c <= 0 or b < a:
                raise ValueError
            return [float(v) for v in np.round(np.arange(a, b + c / 2, c), 9)]
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise CaseError(f"--speeds-kmh = {text!r}: give start:stop:step (step > 0, stop >= start) or a comma list, km/h") from None


def governing_lines(gov: dict) -> list:
    """``ttbi check``'s line per check: the worst value and its limit in the check's unit (4
    significant digits, as the assessment prints them), the run, and the verdict over every run
    in the verdict vocabulary (``evaluation.catalogue.VERDICT_WORDS``)."""
    from ttbi.assessment.display import value_in_unit
    from ttbi.evaluation.catalogue import VERDICT_WORDS
    w = max(len(k) for k in gov) if gov else 10
    out = []
    for k, g in gov.items():
        lim = None if g["limit"] is None or g["limit"] != g["limit"] else g["limit"]
        verdict = {True: f"{VERDICT_WORDS['pass']} (every run)", False: VERDICT_WORDS["fails"],
                   None: VERDICT_WORDS["no_limit"] if lim is None else VERDICT_WORDS["not_evaluated"]}[g["all_passed"]]
        out.append(f"  {k:<{w}}  worst {value_in_unit(g['value'], g.get('unit', ''))} (limit {value_in_unit(lim, g.get('unit', ''))}) "
                   f"with {g['train']} at {g['speed_kmh']:g} km/h  [{verdict}]")
    return out


def cmd_check(args) -> int:
    """The design checks over speeds and library trains: governing train and speed per check."""
    import time

    from ttbi.schema import trains as library
    from ttbi.studies import design
    case = _load(args.case, "check")
    if args.dt_s is not None:
        import dataclasses
        case = case.replace(solver=dataclasses.replace(case.solver, dt_s=args.dt_s))
    speeds = _speeds(args.speeds_kmh)
    names = []
    for t in args.trains.split(","):
        t = t.strip()
        names += list(library.HSLM) if t.upper() == "HSLM" else [t]
    for t in names:
        if t not in library.LIBRARY:
            raise CaseError(f"--trains: {t!r} unknown; the library has: HSLM, {', '.join(library.LIBRARY)}")
    Stage.watch(check_output_dir(args.out), ["checks_sweep.csv", "checks_governing.json", "deck_acceleration_envelope.png"])
    bar, update = _progress_bar(args.quiet, "ttbi check: runs", "run")
    t0 = time.perf_counter()
    Stage.name = "runs"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            df = design.design_sweep(case, speeds, names, progress=update)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    Stage.name = "write"
    os.makedirs(args.out, exist_ok=True)
    from ttbi.files.atomic import atomic_write_bytes
    csv = os.path.join(args.out, "checks_sweep.csv")
    atomic_write_bytes(csv, df.to_csv(index=False).encode("utf-8"))
    gov = design.governing(df)
    atomic_write_json(os.path.join(args.out, "checks_governing.json"), gov)
    print(f"ttbi check: {args.case or 'built-in seed case'}, {len(names)} train(s) x {len(speeds)} speed(s) = {len(df)} runs in {wall:.1f} s")
    for line in governing_lines(gov):
        print(line)
    written = [csv]
    if not args.no_figures:
        from ttbi.plots.sweep_figures import envelope_figure
        written.append(envelope_figure(df, os.path.join(args.out, "deck_acceleration_envelope.png")))
    Stage.name = "done"
    print("  wrote " + ", ".join(os.path.relpath(p) for p in written))
    failing = [k for k, g in gov.items() if g["all_passed"] is False]
    if failing:
        print(f"ttbi check: {len(failing)} check(s) fail: {', '.join(failing)} (exit code 3)", file=sys.stderr)
        return 3
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = _ArgumentParser(prog="ttbi", description="2D train-track-bridge dynamic interaction (ttbi)",
                                epilog="exit codes: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items()))
    p.add_argument("--debug", action="store_true", help="show the traceback of an error (also TTBI_DEBUG=1)")
    from ttbi._core import __version__
    p.add_argument("--version", action="version", version=f"ttbi {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a case and write summary.json, result.nc and figures",
                       description="Run a case (default: the built-in seed case). Writes DIR/summary.json, DIR/result.nc "
                                   "and the standard figures, and prints the headline figures.")
    r.add_argument("case", nargs="?", help="TOML case file (default: the built-in seed case)")
    r.add_argument("--speed-kmh", type=float, help="override the train speed (km/h)")
    r.add_argument("--out", default="out", help="output directory (default: ./out)")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set one case field by its dotted path, e.g. --set track.preset=ballastless (repeatable)")
    r.add_argument("--convergence", choices=("dt", "mesh", "both"),
                   help="also run the case with dt halved twice (dt), the elements per sleeper doubled twice (mesh) or "
                        "both together, and write DIR/convergence.csv: every output's Richardson extrapolation, observed "
                        "order and grid convergence index (GCI)")
    r.add_argument("--stream", action="store_true",
                   help="write the records to DIR/result.nc as the run makes them instead of holding them (peak memory "
                        "a constant whatever the run records; the same file, the same run: the moving window where the held "
                        "run steps it); not with output.full_field")
    r.set_defaults(func=cmd_run)
    _add_sweep_parser(sub)
    pr = sub.add_parser("presets", help="list the built-in trains, tracks, bridges and spectra",
                        description="List the built-in trains, tracks, bridges and irregularity spectra with their key numbers.")
    pr.set_defaults(func=cmd_presets)
    s = sub.add_parser("show", help="print the fully resolved case as TOML",
                       description="Print the fully resolved case (every default filled in) as TOML; the output reads back unchanged.")
    s.add_argument("case", nargs="?", help="TOML case file (default: the built-in seed case)")
    s.set_defaults(func=cmd_show)
    m = sub.add_parser("modes", help="natural frequencies, resonance speeds and mode shapes",
                       description="Lowest natural frequencies and mode shapes of the bare decks (--system bridge) or of "
                                   "the coupled track-bridge system, the resonance speeds v = f1 d / i of the train's "
                                   "regular spacings, and a figure of the first modes.")
    m.add_argument("case", nargs="?", help="TOML case file (default: the built-in seed case)")
    m.add_argument("--n", type=int, default=6, help="number of modes (default 6)")
    m.add_argument("--system", choices=("bridge", "coupled"), default="bridge", help="bare decks or track + decks")
    m.add_argument("--out", default="out", help="output directory for the figure (default: ./out)")
    m.add_argument("--no-figures", action="store_true", help="skip the PNG figure")
    m.set_defaults(func=cmd_modes)
    k = sub.add_parser("check", help="design checks over speeds and trains (governing train and speed)",
                       description="Run the case with library trains over a speed range, evaluate the design checks "
                                   "of every run, print the governing train and speed of every check, write "
                                   "DIR/checks_sweep.csv, DIR/checks_governing.json and the deck acceleration envelope.")
    k.add_argument("case", nargs="?", help="TOML case file (default: the built-in seed case)")
    k.add_argument("--speeds-kmh", default="100:420:5", help="start:stop:step or a comma list, km/h (default 100:420:5)")
    k.add_argument("--trains", default="HSLM", help="comma list of library trains; HSLM = hslm_a1..hslm_a10 (default HSLM)")
    k.add_argument("--out", default="out", help="output directory (default: ./out)")
    k.add_argument("--dt-s", type=float, help="override solver.dt_s (s). A coarser step is justified for moving-force trains "
                   "(no contact dynamics) if it keeps >= 20 steps per period of the acceleration cut-off, dt <= 1 / (20 f_c) "
                   "(Newmark period error <= 0.8 %% there), e.g. 1.6 ms for 30 Hz")
    k.add_argument("--no-figures", action="store_true", help="skip the PNG figure")
    k.add_argument("--quiet", action="store_true", help="no progress bar")
    k.set_defaults(func=cmd_check)
    from ttbi.cli.assess import add_parser as _add_assess_parser
    _add_assess_parser(sub)
    from ttbi.web.cli import add_parser as _add_serve_parser  # ttbi serve (python/ttbi/web, the [web] extra)
    _add_serve_parser(sub)
    return p


class _ArgumentParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (the usage is in --help) and exit code 2."""

    def error(self, message):
        raise CaseError(f"{self.prog}: {message} (see {self.prog} --help)")


def _terminated(signum, frame):
    raise SystemExit(143)


def main(argv=None) -> int:
    import signal
    argv = sys.argv[1:] if argv is None else list(argv)
    debug = "--debug" in argv or os.environ.get("TTBI_DEBUG", "") not in ("", "0")
    argv = [a for a in argv if a != "--debug"]  # accepted anywhere on the line
    terminal_streams()  # printable in any locale (LC_ALL=C), before anything runs
    Stage.reset()
    # SIGTERM unwinds like Ctrl-C (temporary files removed by the writers' finally blocks) and ends
    # with 143; only when this is the process's own handler to set.
    prev = signal.getsignal(signal.SIGTERM)
    if prev == signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminated)
    try:
        return _main(argv, debug)
    finally:
        if prev == signal.SIG_DFL:
            signal.signal(signal.SIGTERM, prev)


def _main(argv, debug: bool) -> int:
    from ttbi.errors import OutputError, ResultFileError

    def fail(code: int, msg: str) -> int:
        if debug:
            import traceback
            traceback.print_exc()
        if len(msg) > MAX_MESSAGE_CHARS:
            msg = f"{msg[:MAX_MESSAGE_CHARS]}… (cut: {len(msg):,} characters in all)"
        print(f"ttbi: {msg}", file=sys.stderr)
        return code
    try:
        args = build_parser().parse_args(argv)
        code = args.func(args)
        sys.stdout.flush()  # here, where a closed pipe is caught, not at the interpreter's exit
        return code
    except SystemExit as e:
        if e.code == 143:
            return fail(143, f"terminated{message()}")
        raise  # --help, --version
    except CaseError as e:
        return fail(2, f"error: {e}")
    except KeyboardInterrupt:
        return fail(130, f"interrupted{message()}")
    except BrokenPipeError:
        return _stdout_closed()
    except (OutputError, ResultFileError) as e:
        return fail(4, f"error: {e}")
    except OSError as e:
        where = f" {e.filename}" if getattr(e, "filename", None) else ""
        return fail(4, f"error:{where}: {e.strerror or e}")
    except UnicodeError as e:  # text this locale cannot hold (LC_ALL=C): the environment, not a bug
        return fail(2, f"error: {type(e).__name__}: {e}; run under a UTF-8 locale (e.g. LC_ALL=C.UTF-8) or with "
                       "PYTHONUTF8=1")
    except RuntimeError as e:
        return fail(1, f"run failed: {e}")
    except Exception as e:  # a bug: one line, and how to see more
        return fail(70, f"internal error: {type(e).__name__}: {e} (please report it; --debug shows the traceback)")


def _stdout_closed() -> int:
    """The reader of standard output went away (``ttbi presets | head -1``): a normal end, not an
    error. Standard output is pointed at /dev/null so that the interpreter's last flush at exit
    cannot fail again; the code is the shell's for a process ended by SIGPIPE."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass
    return 141
