"""Streamed records (issue 33, item 3): ``ttbi.simulate(case, stream_to=path)`` writes the records
to the netCDF file a chunk at a time instead of holding them.

The reference is the held run of the same case written by ``Result.to_netcdf`` (its own writer,
one chunk per variable): the streamed file must read back with xarray as the same Dataset, every
array bit for bit, every variable's attributes equal, and the file's attributes equal except
those that time the run (``wall_time_s``, the timings in ``info_json`` and ``summary_json``) and
``stream_json``, which says it was streamed. The summary (the core's every-step peaks) must be
the same. A failure, an interruption or an exception while writing leaves no file under the
final name and no temporary file.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pytest
import xarray as xr

import ttbi
from ttbi import _core
from ttbi.errors import OutputError
from ttbi.fe import stream

# The attributes and keys that time a run (two runs of one case differ in them).
TIMINGS = {"wall_time_s", "setup_s", "stepping_s"}


def _short_line(spans: int = 3) -> ttbi.Case:
    # A short multi-span line, every step recorded: many chunks (more records than one chunk holds).
    solver = ttbi.Solver(approach_m=0.5, departure_m=0.0)
    return ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * spans), solver=solver).with_speed_kmh(80.0)


def _untimed(attrs: dict) -> dict:
    out = {}
    for k, v in attrs.items():
        if k in TIMINGS:
            continue
        if k in ("info_json", "summary_json"):
            v = {a: b for a, b in json.loads(v).items() if a not in TIMINGS}
        if k == "window_json":  # how it was stepped: what the held run stepped (the full model here), the same note
            v = json.loads(v)
            assert not v["used"]  # these lines are too short for a window (tests/test_window_stream.py: a window)
        out[k] = v
    return out


def _open(path) -> xr.Dataset:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def _moving_forces() -> ttbi.Case:
    # HSLM-A1 as moving forces: no vehicle DOFs (histories of 0 columns), a short passage.
    solver = ttbi.Solver(approach_m=0.5, departure_m=0.0)
    return ttbi.Case(train=ttbi.Train(preset="hslm_a1"), solver=solver).with_speed_kmh(250.0)


@pytest.fixture(scope="module", params=["seed", "3 spans", "moving forces"])
def pair(request, tmp_path_factory):
    case = {"seed": ttbi.Case, "3 spans": _short_line, "moving forces": _moving_forces}[request.param]()
    d = tmp_path_factory.mktemp("stream")
    held = ttbi.simulate(case)
    held.to_netcdf(d / "held.nc")
    streamed = ttbi.simulate(case, stream_to=d / "streamed.nc")
    return held, streamed, _open(d / "held.nc"), _open(d / "streamed.nc"), d


def test_the_streamed_file_is_the_held_file_bit_for_bit(pair):
    held, streamed, a, b, _ = pair
    info = streamed.attrs["stream"]
    assert info["records"] == held.t.size and info["records"] > 2 * info["chunk_records"]  # several chunks
    assert set(a.variables) == set(b.variables) and set(a.coords) == set(b.coords) and dict(a.sizes) == dict(b.sizes)
    for name in a.variables:
        x, y = a[name].values, b[name].values
        assert (x.dtype, x.shape) == (y.dtype, y.shape), name
        same = list(x.ravel()) == list(y.ravel()) if x.dtype == object else x.tobytes() == y.tobytes()
        assert same, name
        assert a[name].attrs == b[name].attrs and a[name].dims == b[name].dims, name
    assert set(b.attrs) - set(a.attrs) == {"stream_json"} and set(a.attrs) <= set(b.attrs)
    assert _untimed(a.attrs) == _untimed({k: v for k, v in b.attrs.items() if k != "stream_json"})
    assert json.loads(b.attrs["stream_json"]) == {"chunk_records": info["chunk_records"], "records": info["records"]}
    assert b.encoding["unlimited_dims"] >= {"time"}


def test_the_streamed_result_is_the_held_result(pair):
    held, streamed, _, _, d = pair
    assert _untimed(streamed.summary()) == _untimed(held.summary())  # the core's every-step peaks, and the rest
    x = float(held.bridge.sections_m[len(held.bridge.sections_m) // 2])
    for what in ("displacement", "acceleration", "bending_moment"):
        assert getattr(streamed.bridge, what)(x).tobytes() == getattr(held.bridge, what)(x).tobytes(), what
    assert np.asarray(streamed.contact_force).tobytes() == held.contact_force.tobytes()
    assert float(streamed.t[-1]) == float(held.t[-1]) and streamed.t.max() == held.t.max()
    back = ttbi.load_result(d / "streamed.nc")
    assert back.attrs["stream"]["records"] == held.t.size
    assert back.vehicle.acceleration().tobytes() == held.vehicle.acceleration().tobytes()


def _listing(d):
    return sorted(p.name for p in d.iterdir())


def test_a_python_exception_in_the_sink_stops_the_run_at_once():
    model, _, facts = ttbi.fe.simulate.prepare(_short_line())
    calls = []

    def sink(chunk):
        calls.append(len(chunk["t"]))
        raise ZeroDivisionError("the sink failed")

    with pytest.raises(ZeroDivisionError, match="the sink failed"):
        _core.run_streamed(model, sink)
    assert len(calls) == 1  # stopped on its first chunk, not at the end of the run


@pytest.mark.parametrize("fault", [OSError(28, "No space left on device"), RuntimeError("broken writer")])
def test_a_failed_write_leaves_nothing_and_the_old_file_stands(fault, tmp_path, monkeypatch):
    target = tmp_path / "run.nc"
    target.write_bytes(b"the previous result")
    real, seen = stream.StreamFile.append, []

    def failing(self, chunk):
        seen.append(1)
        if len(seen) == 2:
            raise fault
        return real(self, chunk)

    monkeypatch.setattr(stream.StreamFile, "append", failing)
    with pytest.raises(OutputError if isinstance(fault, OSError) else RuntimeError) as e:
        ttbi.simulate(_short_line(), stream_to=target)
    if isinstance(fault, OSError):
        assert str(target) in str(e.value) and "no space left" in str(e.value)
    assert _listing(tmp_path) == ["run.nc"] and target.read_bytes() == b"the previous result"


@pytest.mark.parametrize("stop_with", [KeyboardInterrupt, RuntimeError])
def test_an_interrupted_or_failed_run_leaves_nothing(stop_with, tmp_path):
    # (Ctrl-C reaches the run as KeyboardInterrupt from the progress check; any exception there
    # stops the run the same way a failure of the core does: through the stream's cleanup.)
    def stop(step, total):
        if step > 2000:
            raise stop_with("stopped")

    with pytest.raises(stop_with):
        ttbi.simulate(_short_line(), stream_to=tmp_path / "run.nc", progress=stop)
    assert _listing(tmp_path) == []


def _cli(tmp_path, *args):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "ttbi.cli", "run", *args, "--no-figures", "--quiet"], capture_output=True,
                          text=True, cwd=tmp_path, timeout=300, env=dict(os.environ, RUST_BACKTRACE="0"))


def test_ttbi_run_stream_writes_the_same_result_nc(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text("[train]\ncars = 1\nspeed_kmh = 80.0\n")
    for out, extra in (("held", ()), ("streamed", ("--stream",))):
        p = _cli(tmp_path, str(case), "--out", out, *extra)
        assert p.returncode == 0, p.stderr
    a, b = _open(tmp_path / "held" / "result.nc"), _open(tmp_path / "streamed" / "result.nc")
    assert all(a[n].values.tobytes() == b[n].values.tobytes() for n in a.variables if a[n].dtype != object)
    assert _untimed(a.attrs) == _untimed({k: v for k, v in b.attrs.items() if k != "stream_json"})
    assert "checks" in json.loads(b.attrs["summary_json"])  # the command's summary, with its checks
    assert json.loads(b.attrs["window_json"]) == json.loads(a.attrs["window_json"])  # what ran, and why: the held run's
    assert _listing(tmp_path / "streamed") == _listing(tmp_path / "held")  # no temporary folder left


@pytest.mark.parametrize("toml_text, needles", [
    ("[output]\nfull_field = true\n", ("--stream", "output.full_field")),
    ("[solver]\nrecord_every = 100000\n", ("solver.record_every",))])  # refused as the model is prepared
def test_ttbi_run_stream_refusals_leave_no_folder(toml_text, needles, tmp_path):
    case = tmp_path / "case.toml"
    case.write_text(toml_text)
    p = _cli(tmp_path, str(case), "--out", "out", "--stream")
    assert p.returncode == 2 and all(n in p.stderr for n in needles), p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "out").exists()


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
@pytest.mark.parametrize("delay_s", [0.0, 0.5])
def test_a_signal_during_a_streamed_run_leaves_nothing(sig, delay_s, tmp_path):
    # SIGTERM (exit 143) or Ctrl-C (KeyboardInterrupt) while the chunks are written, or while the
    # core steps between them; never a crash of HDF5 (-11), never a file left.
    import signal
    import subprocess
    import sys
    import time
    child = ("import ttbi; ttbi.simulate(ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * 8)).with_speed_kmh(80.0), "
             f"stream_to={str(tmp_path / 'run.nc')!r})")
    p = subprocess.Popen([sys.executable, "-c", child], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not any(n.endswith(stream.TMP_SUFFIX) and (tmp_path / n).stat().st_size > 0 for n in os.listdir(tmp_path)):
        assert p.poll() is None and time.monotonic() < deadline, "the run ended before its first chunk was written"
        time.sleep(0.05)
    time.sleep(delay_s)
    p.send_signal(getattr(signal, sig))  # while it writes: chunks are on disk under the temporary name
    code = p.wait(timeout=60)
    assert code == (143 if sig == "SIGTERM" else -signal.SIGINT) or (sig == "SIGINT" and code == 1), (code, p.stderr.read())
    assert _listing(tmp_path) == []


# A disk that fills while the run writes: HDF5 must never see the failed write (its library crashes
# the process when it closes or frees a file after one: exit 139). Injected in a child process (so
# that a crash is seen as one), and on a real 2 MB tmpfs where one can be mounted.
_FILLING_DISK = """
import errno, os, sys
import ttbi
from ttbi.errors import OutputError
from ttbi.fe import stream
real = stream._NoFailFile.__init__
def init(self, path):
    real(self, path)
    fh, budget = self.fh, [1 << 20]
    class Full:
        def __getattr__(self, name):
            return getattr(fh, name)
        def write(self, b):
            budget[0] -= len(b)
            if budget[0] < 0:
                raise OSError(errno.ENOSPC, "No space left on device")
            return fh.write(b)
    self.fh = Full()
stream._NoFailFile.__init__ = init
try:
    ttbi.simulate(ttbi.Case(), stream_to=sys.argv[1])
except OutputError as e:
    print("refused:", e)
"""


def test_a_disk_filling_during_the_run_stops_it_cleanly(tmp_path):
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-c", _FILLING_DISK, str(tmp_path / "run.nc")], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, (p.returncode, p.stderr[-2000:])  # not 139
    assert "refused:" in p.stdout and "no space left" in p.stdout and str(tmp_path / "run.nc") in p.stdout, p.stdout
    assert "Traceback" not in p.stderr and _listing(tmp_path) == []


def test_a_real_full_disk_stops_the_streamed_run_cleanly(tmp_path, full_disk):
    p = _cli(tmp_path, "--out", str(full_disk / "o"), "--stream")
    assert p.returncode == 4, (p.returncode, p.stderr[-2000:])  # not 139
    assert "no space left on device" in p.stderr and str(full_disk / "o" / "result.nc") in p.stderr, p.stderr
    assert os.listdir(full_disk) == []  # the folder it made for the run is gone too


def test_a_run_too_large_to_hold_can_be_streamed():
    # 4 spans at 3 km/h with dt = 20 us: 15 million steps, ~33 GB of records. Held, the run-size
    # guard refuses it (more than half the machine's memory); streamed, the records are not held,
    # so the model is built (not run here) — and a model built to stream refuses to run held.
    from ttbi.fe.simulate import prepare
    solver = ttbi.Solver(dt_s=2e-5, max_steps=30_000_000)
    case = ttbi.Case(bridge=ttbi.Bridge(spans_m=(30.0,) * 4), solver=solver).with_speed_kmh(3.0)
    try:
        prepare(case)
    except ttbi.CaseError as e:
        assert "half the machine's memory" in str(e)
    else:
        pytest.skip("this machine holds 33 GB of records: the guard is not reached")
    model, _, facts = prepare(case, streamed=True)
    assert facts["record_bytes"] > 30e9
    with pytest.raises(ttbi.CaseError, match="output.streamed"):
        _core.run([model])
