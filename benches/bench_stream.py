"""Streamed against held records (issue 33, item 3): the seed train at 80 km/h over n × 30 m spans,
every step recorded, each run in a fresh process (its own peak resident memory, VmHWM).

held: ``res = ttbi.simulate(case); res.to_netcdf(path)`` (the records held, then written);
streamed: ``res = ttbi.simulate(case, stream_to=path)`` (a chunk of records at a time). Both then
``res.summary()``. Prints per run: DOFs, recorded MiB (``record_bytes``), peak MiB, wall time of
run + write + summary, file MB; and the ratio of the held peak to the streamed one, measured in
this one run. Prints the CPU model and the load average first (a shared machine). Both step
what ``solver.window`` asks (a streamed run steps what the held one steps: the full model with
"off", the default here; the moving window with "auto" from 10 spans on).

    python benches/bench_stream.py                 # 32 spans, the full model
    python benches/bench_stream.py --spans 8,32    # other lengths
    python benches/bench_stream.py --window auto   # the moving window (held and streamed)
    python benches/bench_stream.py --record-every 10
"""
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from bench_screen import cpu_facts  # noqa: E402

CHILD = """
import json, os, sys, time, warnings
import ttbi
warnings.simplefilter("ignore")
spans, mode, path, window, k = int(sys.argv[1]), sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5])
solver = ttbi.Solver(window=window, record_every=k)
case = ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * spans), solver=solver).with_speed_kmh(80.0)
facts = ttbi.resolve(case)
t0 = time.perf_counter()
if mode == "streamed":
    res = ttbi.simulate(case, stream_to=path)
else:
    res = ttbi.simulate(case)
    res.to_netcdf(path)
res.summary()
wall = time.perf_counter() - t0
peak = int(open("/proc/self/status").read().split("VmHWM:")[1].split()[0]) * 1024
print(json.dumps(dict(peak=peak, record_bytes=facts["record_bytes"], n_dof=facts["n_dof"], wall_s=wall,
                      file_bytes=os.path.getsize(path), window=res.attrs["window"]["used"])))
"""


def arg(name, default):
    return sys.argv[sys.argv.index(f"--{name}") + 1] if f"--{name}" in sys.argv else default


def main():
    spans = [int(s) for s in arg("spans", "32").split(",")]
    window, k = arg("window", "off"), arg("record-every", "1")
    model, l2, load = cpu_facts()
    print(f"CPU {model}, L2 {l2}, {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"seed train, 80 km/h, n x 30 m spans, solver.window = {window!r}, record_every = {k}")
    print("| spans | DOFs | window | recorded MiB | held peak MiB | streamed peak MiB | held / streamed peak | held s | streamed s | file MB held / streamed |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        for n in spans:
            r = {}
            for mode in ("held", "streamed"):
                out = subprocess.run([sys.executable, "-c", CHILD, str(n), mode, os.path.join(d, f"{mode}.nc"), window, k],
                                     capture_output=True, text=True, check=True)
                r[mode] = json.loads(out.stdout.strip().splitlines()[-1])
            h, s = r["held"], r["streamed"]
            mib = lambda b: b / 2**20
            used = "used" if h["window"] and s["window"] else ("not used" if h["window"] == s["window"] else "differs")
            print(f"| {n} | {h['n_dof']} | {used} | {mib(h['record_bytes']):.0f} | {mib(h['peak']):.0f} | {mib(s['peak']):.0f} | "
                  f"{h['peak'] / s['peak']:.2f} | {h['wall_s']:.1f} | {s['wall_s']:.1f} | "
                  f"{h['file_bytes'] / 1e6:.0f} / {s['file_bytes'] / 1e6:.0f} |")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
