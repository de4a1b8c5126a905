"""The run store of a study: one file per finished run, ``out/runs/<run_id>.json`` (and its kept
histories in ``<run_id>.npz``), named by a hash of the ttbi version and the resolved case, so a
re-run computes only what is missing."""
from __future__ import annotations

import hashlib
import json
import math
import os
import warnings
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from ttbi._core import __version__
from ttbi.files.case_toml import case_to_toml
from ttbi.schema.case import Case

RUNS_DIR = "runs"


def run_id(case: Case) -> str:
    """Name of a run's files: a hash of the ttbi version and the resolved case's identity (its
    TOML, canonical, with the fields the case does not use reset: ``Case.identity``); the content
    of an irregularity file counts too, so an edited file is not a stale hit."""
    h = hashlib.sha256(f"ttbi {__version__}\n".encode())
    h.update(case_to_toml(case.identity()).encode())
    f = case.irregularity.file
    if f is not None and os.path.exists(f):
        with open(f, "rb") as fh:
            h.update(fh.read())
    return h.hexdigest()[:20]


def _record(case: Case, status: str, error: Optional[str], summary: Optional[dict], wall: float, warns) -> dict:
    return {"run_id": run_id(case), "ttbi_version": __version__, "status": status, "error": error,
            "wall_time_s": wall, "summary": summary, "warnings": sorted(set(warns)), "case_toml": case_to_toml(case)}


# ----------------------------------------------------------------------------- files
def _run_paths(out: str, rid: str) -> Tuple[str, str]:
    d = os.path.join(out, RUNS_DIR)
    return os.path.join(d, rid + ".json"), os.path.join(d, rid + ".npz")


def _write_run(out: str, record: dict, hist: Dict[str, np.ndarray]) -> None:
    """Histories first, then the record: a record on disk always has its histories."""
    import io as _io

    from ttbi.files.atomic import atomic_write_bytes, atomic_write_json, signals_held
    js, npz = _run_paths(out, record["run_id"])
    if hist:
        buf = _io.BytesIO()
        # Stored uncompressed: a run's float64 histories compress by about 7 % (the seed's FE
        # cross-check at 87.6 km/h: 3.73 MB, 3.46 MB zipped) at 0.18 s, 2 ms unzipped.
        # Ctrl-C / SIGTERM acted on after the archive is built: raised inside numpy's zip writer,
        # its close fails ("Close the writing handle before closing the zip") and that error
        # replaces the signal's exit (seen: exit 70 instead of 143 in the signal test).
        with signals_held():
            np.savez(buf, **hist)  # type: ignore[arg-type]
        atomic_write_bytes(npz, buf.getvalue())
    record = dict(record, kept=sorted(k for k in hist if k != "t"))
    atomic_write_json(js, record)


class StoreWarning(UserWarning):
    """A stored run file was not a valid run record (truncated, edited, another tool's): it is
    recomputed, and this says which file."""


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# The summary's figures a stored record must hold, as read back by the study's table.
_SPAN_KEYS = ("x_start_m", "length_m", "midspan_max_deflection_m", "midspan_max_abs_acceleration_mps2")


def record_problem(rec, rid: str) -> Optional[str]:
    """Why ``rec`` is not a valid run record for ``rid`` (None when it is): the schema of
    ``_record`` — status ok with a summary of finite figures, or failed with its error."""
    if not isinstance(rec, dict):
        return f"a {type(rec).__name__}, not a table"
    if rec.get("run_id") != rid:
        return f"run_id {rec.get('run_id')!r} is not the file's {rid!r}"
    status = rec.get("status")
    if status == "failed":
        return None if isinstance(rec.get("error"), str) else "a failed run without its error"
    if status != "ok":
        return f"status {status!r} is neither 'ok' nor 'failed'"
    s = rec.get("summary")
    if not isinstance(s, dict):
        return "no summary"
    for k in ("speed_kmh", "dt_s", "n_steps", "n_dof", "wall_time_s"):
        if not _finite(s.get(k)):
            return f"summary.{k} = {s.get(k)!r} is not a finite number"
    spans = s.get("spans")
    if not isinstance(spans, list) or not spans or not all(isinstance(x, dict) for x in spans):
        return "summary.spans is not a list of span tables"
    for i, sp in enumerate(spans):
        for k in _SPAN_KEYS:
            if not _finite(sp.get(k)):
                return f"summary.spans[{i}].{k} = {sp.get(k)!r} is not a finite number"
    c, v = s.get("contact"), s.get("vehicles")
    if not isinstance(c, dict) or not all(_finite(c.get(k)) for k in ("max_force_N", "min_force_N")) \
            or not isinstance(c.get("loss_of_contact"), bool):
        return "summary.contact lacks its forces or loss_of_contact"
    if not isinstance(v, dict) or not _finite(v.get("max_abs_body_acceleration_mps2")):
        return "summary.vehicles lacks max_abs_body_acceleration_mps2"
    if "checks" in s and not isinstance(s["checks"], dict):
        return "summary.checks is not a table"
    return None


def _read_run(out: str, rid: str, keep: Sequence[str], checks: bool = False) -> Optional[dict]:
    """The stored record of a run, or None when missing, unreadable, lacking a kept history, or
    (``checks``) a finished run whose summary has no design checks. A file that is there but is not a valid record (``record_problem``) is reported with a
    ``StoreWarning`` and recomputed."""
    js, _ = _run_paths(out, rid)
    if not os.path.exists(js):
        return None
    try:
        with open(js, encoding="utf-8") as fh:
            rec = json.load(fh)
        why = record_problem(rec, rid)
    except (OSError, ValueError) as e:
        why = f"unreadable: {str(e).splitlines()[0] if str(e) else type(e).__name__}"
    if why is not None:
        warnings.warn(f"{js}: not a valid run record ({why}); recomputed", StoreWarning, stacklevel=3)
        return None
    if rec.get("status") == "ok" and not set(keep) <= set(rec.get("kept", ())):
        return None
    if checks and rec.get("status") == "ok" and "checks" not in (rec.get("summary") or {}):
        return None
    if rec.get("status") == "ok" and rec.get("kept"):  # its histories: there and readable, else recomputed
        npz = _run_paths(out, rid)[1]
        try:
            with np.load(npz) as z:
                missing: object = (set(rec["kept"]) | {"t"}) - set(z.files)
        except Exception as e:  # missing, truncated, not a zip: any of them means recompute
            missing = f"unreadable: {type(e).__name__}"
        if missing:
            warnings.warn(f"{npz}: histories of the run record missing or unreadable ({missing}); recomputed",
                          StoreWarning, stacklevel=3)
            return None
    return rec


def load_histories(out, rid: str) -> Dict[str, np.ndarray]:
    """The histories a sweep kept for the run ``rid`` (the DataFrame's run_id column): name -> array,
    plus ``t`` (s)."""
    _, npz = _run_paths(os.fspath(out), rid)
    with np.load(npz) as z:
        return {k: z[k] for k in z.files}


def _remove_orphans(runs_dir: str, before: float) -> None:
    """Temporary files of atomic writes (io.atomic_write_*) that a killed sweep left behind: any
    older than this sweep's start cannot be a write in progress (those last milliseconds)."""
    for name in os.listdir(runs_dir):
        path = os.path.join(runs_dir, name)
        try:
            if name.startswith(".tmp-") and os.stat(path).st_mtime < before:
                os.unlink(path)
        except OSError:  # removed meanwhile by another sweep: fine
            pass


def stored_warnings(out, rid: str) -> List[str]:
    """The warnings a stored run raised (empty when it has no record)."""
    rec = _read_run(os.fspath(out), rid, ())
    return list(rec.get("warnings", ())) if rec else []
