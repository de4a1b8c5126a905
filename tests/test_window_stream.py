"""A streamed run with the moving window (issue 33, item 3): ``ttbi.simulate(case, stream_to=path)``
steps what the held run steps (window::plan, the one rule; rust/fe/stepper/window/streamed.rs), so
on a line where ``solver.window = "auto"`` runs the window held, the streamed run runs it too.

The references: the held windowed run's own file (``Result.to_netcdf``: the streaming must change
nothing, so bit for bit), and an independent run of the full model (``"off"``, held) for the
window's truncation (every history within 1e-4 of its own peak, issue 33's tolerance).
Settings: 10 × 30 m (the shortest seed line "auto" runs in a window), the seed train at 80 km/h,
dt 2 ms, the approach and departure cut short, every step recorded so that the records fill
several chunks (a chunk is ~4 MiB of records, ``STREAM_CHUNK_BYTES``).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest
import xarray as xr
from window_common import summary_peaks as _peaks

import ttbi
from ttbi import _core
from ttbi.errors import CaseError
from ttbi.fe.simulate import prepare

# How much a streamed run's resident set may grow over the second half of its stepping (bytes):
# two chunks of records (STREAM_CHUNK_BYTES = 4 MiB), whatever the records made meanwhile.
GROWTH = 8 * 2**20
# The attributes and keys that time a run (two runs of one case differ in them).
TIMINGS = {"wall_time_s", "setup_s", "stepping_s"}


def _line(window: str = "auto", spans: int = 10) -> ttbi.Case:
    solver = ttbi.Solver(approach_m=0.5, departure_m=0.0, dt_s=2e-3, record_every=1, window=window)
    return ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * spans), solver=solver).with_speed_kmh(80.0)


def _open(path) -> xr.Dataset:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def _untimed(attrs: dict) -> dict:
    out = {}
    for k, v in attrs.items():
        if k in TIMINGS or k == "stream_json":
            continue
        if k in ("info_json", "summary_json"):
            v = {a: b for a, b in json.loads(v).items() if a not in TIMINGS}
        out[k] = v
    return out






@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("window_stream")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ttbi.ResolutionWarning)
        held = ttbi.simulate(_line())
        held.to_netcdf(d / "held.nc")
        streamed = ttbi.simulate(_line(), stream_to=d / "streamed.nc")
    return held, streamed, _open(d / "held.nc"), _open(d / "streamed.nc")


def test_a_streamed_run_steps_the_window_and_writes_the_held_file(runs):
    held, streamed, a, b = runs
    w, info = streamed.attrs["window"], streamed.attrs["stream"]
    assert held.attrs["window"]["used"] is True and w["used"] is True and w["decks_continued"] > 0
    assert "moving window" in w["note"] and w == held.attrs["window"]  # the same plan, the same run
    assert info["records"] == held.t.size and info["records"] > 2 * info["chunk_records"]  # several chunks
    assert set(a.variables) == set(b.variables) and dict(a.sizes) == dict(b.sizes)
    for name in a.variables:
        x, y = a[name].values, b[name].values
        same = list(x.ravel()) == list(y.ravel()) if x.dtype == object else x.tobytes() == y.tobytes()
        assert same, name
    assert _untimed(a.attrs) == _untimed(b.attrs)  # window_json included: it says a window was used
    assert json.loads(b.attrs["window_json"])["used"] is True
    assert json.loads(b.attrs["stream_json"]) == {"chunk_records": info["chunk_records"], "records": info["records"]}


def test_the_streamed_window_agrees_with_the_full_model(runs):
    """Against an independent held run of the full model: every recorded history (the file's)
    within 1e-4 of its own peak per column, every summary peak within 1e-6 relative."""
    _, streamed, _, b = runs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ttbi.ResolutionWarning)
        off = ttbi.simulate(_line("off"))
    assert off.attrs["window"]["used"] is False
    for name, x in (("deck_displacement", off.bridge._d), ("deck_acceleration", off.bridge._a),
                    ("bending_moment", off.bridge._m), ("contact_force", off.contact_force)):
        y = b[name].values
        assert y.shape == x.shape, name
        scale = np.max(np.abs(x), axis=0)
        assert np.max(np.abs(y - x) / np.where(scale > 0, scale, 1.0)) <= 1e-4, name
    ps, pf = dict(_peaks(streamed.summary())), dict(_peaks(off.summary()))
    assert ps.keys() == pf.keys() and len(pf) >= 10 * 2
    for k, v in pf.items():
        assert abs(ps[k] - v) <= 1e-6 * abs(v), (k, ps[k], v)


def test_a_model_built_for_streaming_is_refused_held_with_the_window():
    """``output.streamed`` models hold one chunk of records: run held (through the window too),
    they are refused before any step, naming the field (their records are not guarded)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ttbi.ResolutionWarning)
        model, _, _ = prepare(_line(), streamed=True)
    with pytest.raises(CaseError, match="output.streamed"):
        _core.run([model], window="auto")



_CHILD = textwrap.dedent("""
    import json, sys, warnings
    import ttbi
    warnings.simplefilter("ignore")
    spans, path = int(sys.argv[1]), sys.argv[2]
    case = ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * spans)).with_speed_kmh(80.0)  # every step recorded
    rss = lambda: int(open("/proc/self/status").read().split("VmRSS:")[1].split()[0]) * 1024
    seen = []  # (step, resident bytes) at every progress call of the stepping (every 256 steps)
    res = ttbi.simulate(case, stream_to=path, progress=lambda step, total: seen.append((step, rss())))
    print(json.dumps(dict(seen=seen, record_bytes=ttbi.resolve(case)["record_bytes"], used=res.attrs["window"]["used"])))
""")


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="reads the resident set from /proc")
def test_a_streamed_window_run_does_not_grow_with_its_records(tmp_path):
    """16 × 30 m, the whole passage in the window, every step recorded (113 MiB), streamed, in a
    fresh process: over the second half of the stepping (56 MiB of records made) the resident
    set grows by at most ``GROWTH`` (two chunks of 4 MiB); held, it would grow by those records.
    (The process's peak is reached earlier, when the reduced tail builds its first block bases:
    docs/model.md; measured 2026-12-24: resident 220 MiB flat from the first third on.)"""
    out = subprocess.run([sys.executable, "-c", _CHILD, "16", str(tmp_path / "line.nc")],
                         capture_output=True, text=True, env=os.environ, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["used"] is True and r["record_bytes"] / 2 > 50 * 2**20
    seen = r["seen"]
    half = seen[len(seen) // 2][1]
    assert max(b for _, b in seen[len(seen) // 2:]) - half <= GROWTH, seen[len(seen) // 2:]
