"""The ``ttbi`` command: run a case, list presets, show a resolved case.

Exit codes: 0 success, 2 bad input, 1 failure during the run, 130 interrupted (Ctrl-C)."""
from __future__ import annotations

import argparse
import os
import sys
import warnings

from . import presets
from .config import case_to_toml, load_case
from .io import atomic_write_json
from .model import Case, CaseError


def _load(path):
    return Case() if path is None else load_case(path)


def summary_table(summary: dict, case: Case) -> str:
    """The headline figures of a run as a compact two-column table."""
    rows = [("speed", f"{summary['speed_kmh']:.1f} km/h"), ("track", case.track.preset),
            ("irregularity", case.irregularity.type + (f" class {case.irregularity.fra_class}, seed {case.irregularity.seed}" if case.irregularity.type in ("fra", "fra_rad") else "")),
            ("DOFs / steps", f"{summary['n_dof']} / {summary['n_steps']}  (dt {summary['dt_s'] * 1e3:g} ms)"),
            ("wall time", f"{summary['wall_time_s']:.2f} s")]
    for s in summary["spans"]:
        rows.append((f"span {s['index'] + 1} ({s['length_m']:g} m) midspan max deflection", f"{s['midspan_max_deflection_m'] * 1e3:.3f} mm"))
        rows.append((f"span {s['index'] + 1} midspan max |acceleration|", f"{s['midspan_max_abs_acceleration_mps2']:.4f} m/s²"))
    c = summary["contact"]
    rows.append(("contact force min / max", f"{c['min_force_N'] / 1e3:.2f} / {c['max_force_N'] / 1e3:.2f} kN"))
    rows.append(("loss of contact", "yes" + f" ({c['loss_time_s'] * 1e3:.1f} ms)" if c["loss_of_contact"] else "no"))
    rows.append(("car body max |acceleration|", f"{summary['vehicles']['max_abs_body_acceleration_mps2']:.4f} m/s²"))
    w = max(len(a) for a, _ in rows)
    return "\n".join(f"  {a:<{w}}  {b}" for a, b in rows)


def _progress_bar(quiet: bool):
    """A tqdm bar that only appears for runs longer than about two seconds."""
    if quiet:
        return None, None
    from tqdm import tqdm
    bar = tqdm(total=None, unit="step", delay=2.0, leave=False, file=sys.stderr, dynamic_ncols=True)

    def update(step, total):
        if bar.total != total:
            bar.total = total
        bar.update(step - bar.n)  # update() honours tqdm's delay; refresh() would not
    return bar, update


def cmd_run(args) -> int:
    from .simulate import simulate
    case = _load(args.case)
    if args.speed_kmh is not None:
        case = case.with_speed_kmh(args.speed_kmh)
    bar, update = _progress_bar(args.quiet)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = simulate(case, progress=update)
    finally:
        if bar is not None:
            bar.close()
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    summary = res.summary()
    out = args.out
    os.makedirs(out, exist_ok=True)
    written = [os.path.join(out, "summary.json"), os.path.join(out, "result.nc")]
    atomic_write_json(written[0], summary)
    res.to_netcdf(written[1])
    if not args.no_figures:
        from .plots import standard_figures
        written += standard_figures(res, out)
    print(f"ttbi run: {args.case or 'built-in seed case (Cat Linh - Ha Dong, 30 m span)'}")
    print(summary_table(summary, case))
    from .checks import table as checks_table
    print("design checks:\n" + checks_table(summary["checks"]))
    print("  wrote " + ", ".join(os.path.relpath(p) for p in written))
    return 0


def cmd_presets(args) -> int:
    from .model import Car
    from .spectra import SPECTRA
    print("trains:")
    for name, p in presets.TRAINS.items():
        car = Car(**p["car"])
        print(f"  {name}: {p['cars']} cars x {car.length_m:.2f} m, {car.total_mass_kg / 1e3:.1f} t per car, "
              f"static wheelset load {car.total_mass_kg * 9.81 / 4 / 1e3:.1f} kN, default {p['speed_kmh']:g} km/h  ({p['note']})")
    print("tracks (support chain on the bridge; the embankment is always ballasted):")
    for name, note in presets.TRACKS.items():
        print(f"  {name}: {note}")
    print("bridges:")
    for name, b in presets.BRIDGES.items():
        print(f"  {name}: spans {list(b['spans_m'])} m, EI {b['E_Pa'] * b['I_m4']:.3e} N m², "
              f"{b['mass_per_length_kg_per_m']:g} kg/m, damping {b['damping_ratio'] * 100:g} %  ({b['note']})")
    print("irregularity spectra ([irregularity] type = ...):")
    from . import irregularity as irr
    examples = {"fra": irr.fra(6), "fra_rad": irr.fra_rad(6), "german": irr.german("low"), "sncf": irr.sncf("good"), "chinese_hsr": irr.chinese_hsr()}
    for name, note in SPECTRA.items():
        s = examples[name]
        print(f"  {name}: {note}; e.g. {s.name}: rms {s.rms() * 1e3:.2f} mm over {s.band_m[0]:g}-{s.band_m[1]:g} m")
    return 0


def cmd_show(args) -> int:
    print(case_to_toml(_load(args.case)), end="")
    return 0


def cmd_modes(args) -> int:
    """Natural frequencies, resonance speeds of the train's regular spacings, mode-shape figure."""
    from .modes import modes, modes_figure, resonance_speeds_kmh
    from .trains import regular_spacings_m
    case = _load(args.case)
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


def cmd_check(args) -> int:
    """The design checks over speeds and library trains: governing train and speed per check."""
    import time
    from . import checks as ch
    from . import trains as library
    case = _load(args.case)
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
    bar, update = _progress_bar(args.quiet)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            df = ch.design_sweep(case, speeds, names, progress=update)
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    os.makedirs(args.out, exist_ok=True)
    from .io import atomic_write_bytes
    csv = os.path.join(args.out, "checks_sweep.csv")
    atomic_write_bytes(csv, df.to_csv(index=False).encode("utf-8"))
    gov = ch.governing(df)
    atomic_write_json(os.path.join(args.out, "checks_governing.json"), gov)
    print(f"ttbi check: {args.case or 'built-in seed case'}, {len(names)} train(s) x {len(speeds)} speed(s) = {len(df)} runs in {wall:.1f} s")
    w = max(len(k) for k in gov) if gov else 10
    for k, g in gov.items():
        lim = "-" if g["limit"] is None or g["limit"] != g["limit"] else f"{g['limit']:.4g}"
        verdict = {True: "all pass", False: "FAILS", None: "no limit"}[g["all_passed"]]
        print(f"  {k:<{w}}  worst {g['value']:.4g} (limit {lim}) with {g['train']} at {g['speed_kmh']:g} km/h  [{verdict}]")
    written = [csv]
    if not args.no_figures:
        written.append(ch.envelope_figure(df, os.path.join(args.out, "deck_acceleration_envelope.png")))
    print("  wrote " + ", ".join(os.path.relpath(p) for p in written))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ttbi", description="2D train-track-bridge dynamic interaction (ttbi)")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a case and write summary.json, result.nc and figures",
                       description="Run a case (default: the built-in seed case). Writes DIR/summary.json, DIR/result.nc "
                                   "and the standard figures, and prints the headline figures.")
    r.add_argument("case", nargs="?", help="TOML case file (default: the built-in seed case)")
    r.add_argument("--speed-kmh", type=float, help="override the train speed (km/h)")
    r.add_argument("--out", default="out", help="output directory (default: ./out)")
    r.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)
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
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CaseError as e:
        print(f"ttbi: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("ttbi: interrupted; no result files were written", file=sys.stderr)
        return 130
    except RuntimeError as e:
        print(f"ttbi: run failed: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
