"""The command line, case files, result files and figures, end to end."""
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

import ttbi

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLES = os.path.join(ROOT, "examples")


def ttbi_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "ttbi.cli", *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    p = ttbi_cli("run", os.path.join(EXAMPLES, "cat_linh_ha_dong_ballasted.toml"), "--speed-kmh", "80", "--out", str(out), "--quiet")
    assert p.returncode == 0, p.stderr
    return out, p


def test_run_writes_summary_netcdf_and_figures(run_dir):
    out, p = run_dir
    s = json.loads((out / "summary.json").read_text())
    assert s["speed_kmh"] == 80.0 and s["spans"][0]["midspan_max_deflection_m"] > 1e-3
    for line in ("midspan max deflection", "contact force min / max", "loss of contact", "wrote"):
        assert line in p.stdout
    import matplotlib.image as mpimg
    for name in ("deck_midspan", "contact_force_time", "contact_force_position", "body_acceleration", "model_sketch", "irregularity"):
        img = mpimg.imread(out / f"{name}.png")
        assert img.shape[0] >= 400 and img.shape[1] >= 800, name
        assert img[..., :3].std() > 0.03, f"{name} looks blank"
    assert not [f for f in os.listdir(out) if f.startswith(".tmp")]


def test_netcdf_reopens_equal_to_the_run(run_dir):
    import xarray as xr
    out, _ = run_dir
    res = ttbi.load_result(out / "result.nc")
    case = ttbi.load_case(os.path.join(EXAMPLES, "cat_linh_ha_dong_ballasted.toml")).with_speed_kmh(80)
    assert res.case == case
    again = ttbi.simulate(case)
    np.testing.assert_array_equal(res.contact_force, again.contact_force)
    np.testing.assert_array_equal(res.bridge.acceleration(15.0), again.bridge.acceleration(15.0))
    s1, s2 = res.summary(), again.summary()
    s1.pop("wall_time_s"), s2.pop("wall_time_s")
    assert s1 == s2
    with xr.open_dataset(out / "result.nc", engine="h5netcdf") as ds:
        assert ds["contact_force"].dims == ("time", "wheelset")
        assert ds["deck_displacement"].attrs["units"] == "m"
        assert ds["time"].attrs["units"] == "s"
        assert "case_toml" in ds.attrs


def test_netcdf_file_is_the_one_xarray_writes(tmp_path):
    """Result.to_netcdf writes with h5netcdf directly; read back, the file is identical (values,
    dims, dtypes, attributes, coordinates) to xarray's own file of Result.to_xarray(), for a run
    with an irregularity profile and one without (an empty dimension)."""
    import xarray as xr
    for case in (ttbi.Case(train=ttbi.Train(cars=1)),
                 ttbi.Case(train=ttbi.Train(cars=1), irregularity=ttbi.Irregularity(type="fra", fra_class=6, seed=3))):
        res = ttbi.simulate(case)
        res.to_netcdf(tmp_path / "direct.nc")
        res.to_xarray().to_netcdf(tmp_path / "xarray.nc", engine="h5netcdf")
        with xr.open_dataset(tmp_path / "direct.nc", engine="h5netcdf") as a, \
                xr.open_dataset(tmp_path / "xarray.nc", engine="h5netcdf") as b:
            xr.testing.assert_identical(a.load(), b.load())
            assert a["contact_force"].encoding["zlib"] and a["contact_force"].encoding["shuffle"]
            assert json.loads(a.attrs["summary_json"]) == json.loads(json.dumps(res.summary()))


def test_dataframe_and_csv(tmp_path):
    res = ttbi.simulate(ttbi.Case(train=ttbi.Train(cars=1, speed_kmh=80)))
    df = res.to_dataframe()
    assert df.index.name == "time_s" and len(df) == res.t.size
    np.testing.assert_array_equal(df["deck_displacement_m@x=15m"].values, res.bridge.displacement(15.0))
    res.to_csv(tmp_path / "r.csv")
    import pandas as pd
    back = pd.read_csv(tmp_path / "r.csv", index_col=0)
    np.testing.assert_allclose(back["contact_force_N[wheelset 1]"].values, res.contact_force[:, 0], rtol=1e-12)


@pytest.mark.parametrize("name", ["cat_linh_ha_dong_ballasted.toml", "cat_linh_ha_dong_ballastless.toml", "viaduct_3x30_continuous_vs_simple.toml"])
def test_examples_load_and_round_trip_through_toml(name, tmp_path):
    case = ttbi.load_case(os.path.join(EXAMPLES, name))
    text = ttbi.case_to_toml(case)
    (tmp_path / "c.toml").write_text(text)
    assert ttbi.load_case(tmp_path / "c.toml") == case


def test_show_prints_the_resolved_case_that_reads_back(tmp_path):
    p = ttbi_cli("show", os.path.join(EXAMPLES, "viaduct_3x30_continuous_vs_simple.toml"), timeout=60)
    assert p.returncode == 0 and "[train.car]" in p.stdout and "body_mass_kg = 22400.0" in p.stdout
    (tmp_path / "resolved.toml").write_text(p.stdout)
    assert ttbi.load_case(tmp_path / "resolved.toml") == ttbi.load_case(os.path.join(EXAMPLES, "viaduct_3x30_continuous_vs_simple.toml"))


def test_presets_and_help():
    p = ttbi_cli("presets", timeout=60)
    assert p.returncode == 0 and "cat_linh_ha_dong" in p.stdout and "ballastless" in p.stdout and "FRA class 6: rms 7.28 mm" in p.stdout
    for cmd in ([], ["run"], ["presets"], ["show"]):
        h = ttbi_cli(*cmd, "--help", timeout=60)
        assert h.returncode == 0 and "usage: ttbi" in h.stdout


@pytest.mark.parametrize("content, code, needle", [
    ("[train]\nspeed_kmh = -3\n", 2, "train.speed_kmh = -3"),
    ("[trian]\n", 2, "case.trian: unknown key"),
    ("[bridge]\nspans_m = \"long\"\n", 2, "bridge.spans_m"),
    ("[train\n", 2, "not valid TOML"),
    ("[irregularity]\ntype = \"samples\"\nfile = \"missing.csv\"\n", 2, "cannot be read"),
])
def test_bad_input_exit_code_2_and_nothing_written(tmp_path, content, code, needle):
    f = tmp_path / "bad.toml"
    f.write_text(content)
    out = tmp_path / "out"
    p = ttbi_cli("run", str(f), "--out", str(out), timeout=60)
    assert p.returncode == code, p.stderr
    assert needle in p.stderr
    assert not out.exists()
    p = ttbi_cli("run", str(tmp_path / "nope.toml"), timeout=60)
    assert p.returncode == 2 and "not found" in p.stderr


def test_ctrl_c_stops_the_command_cleanly(tmp_path):
    """SIGINT during a run: exit code 130, a message, and no result files."""
    import signal
    import time
    f = tmp_path / "long.toml"
    f.write_text("[solver]\ndt_s = 0.0001\n")
    out = tmp_path / "out"
    # As from a terminal: SIGINT may be ignored by an inherited disposition (background CI shell).
    proc = subprocess.Popen([sys.executable, "-m", "ttbi.cli", "run", str(f), "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert not (out / "summary.json").exists() and not (out / "result.nc").exists()


FAST = ["--set", "train.cars=1", "--set", "solver.approach_m=5.0", "--set", "solver.departure_m=2.0", "--quiet"]


def test_result_folder_is_all_or_nothing_and_replaces_the_previous_run(tmp_path, monkeypatch, capsys):
    """A run's files land together with a manifest; a later run into the same folder removes the
    files the earlier one wrote and it does not (an irregularity figure after a smooth run), never
    a file no manifest lists; a run interrupted while writing leaves the previous results exactly
    as they were, no temporary folder, and says so."""
    from ttbi.cli import commands as cli
    out = tmp_path / "out"
    assert cli.main(["run", "--set", "irregularity.type=fra", "--out", str(out), *FAST]) == 0
    first = json.loads((out / "manifest.json").read_text())["files"]
    assert "irregularity.png" in first and (out / "irregularity.png").exists()
    (out / "my_notes.txt").write_text("the user's own file")
    assert cli.main(["run", "--out", str(out), *FAST]) == 0
    second = json.loads((out / "manifest.json").read_text())["files"]
    assert "irregularity.png" not in second and not (out / "irregularity.png").exists()
    assert (out / "my_notes.txt").read_text() == "the user's own file"
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    import ttbi.plots.figures
    def interrupted(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(ttbi.plots.figures, "response_figures", interrupted)
    capsys.readouterr()
    assert cli.main(["run", "--set", "train.speed_kmh=60", "--out", str(out), *FAST]) == 130
    assert "still holds the previous run's results" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_bad_out_is_refused_before_the_run(tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("not a folder")
    for out in (taken, taken / "below"):
        p = ttbi_cli("run", "--out", str(out), *FAST)
        assert p.returncode == 2 and "--out" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert taken.read_text() == "not a folder"


def test_ttbi_run_says_whether_it_ran_the_moving_window(tmp_path, capsys):
    """The printed table names what was stepped (res.attrs["window"]): the full model on the seed
    span, the moving window with its margins and estimated error on 10 spans."""
    from ttbi.cli import commands as cli
    quick = ["--no-figures", "--set", "solver.dt_s=2e-3", "--set", "solver.record_every=10"]
    assert cli.main(["run", "--out", str(tmp_path / "one"), *FAST, *quick]) == 0
    assert re.search(r"^\s+model\s+full model$", capsys.readouterr().out, re.M)
    ten = ["--set", "bridge.spans_m=[" + ", ".join(["30.0"] * 10) + "]"]
    assert cli.main(["run", "--out", str(tmp_path / "ten"), *FAST, *quick, *ten]) == 0
    assert re.search(r"^\s+model\s+moving window, >= 6\d m ahead, \d+ decks left it >= 30 m behind into its reduced tail, "
                     r"estimated error \d\.\de-\d\d ",
                     capsys.readouterr().out, re.M)
