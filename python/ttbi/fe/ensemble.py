"""Many passages at once: ``simulate_many(cases)`` returns one ``Result`` per case, in order.

Cases whose effective infrastructure matrix is identical (same bridge, track, approach and
departure lengths as resolved for the train, time step and Newmark parameters) step in lockstep
through one factorization: each step does one multi-right-hand-side solve and one Newmark
right-hand side for the whole group, while every case keeps its own vehicles, contact forces,
recorder and end time; groups hold at most ``_core.MAX_ENSEMBLE`` (16) cases (BENCHMARKS.md).
The grouping is decided in the Rust core from the assembled matrices
(``InfraFingerprint``, ``rust/stepper/groups.rs``); cases that fit no group run alone. Each result is bit for bit the one
``simulate`` gives for that case (``tests/test_ensemble.py``). A case whose own run steps the
moving window (``solver.window``, docs/model.md) steps it alone in the same call: on a line
long enough the window costs less per step than a lockstep lane of the whole line
(``rust/fe/stepper/window/many.rs``; tests/test_window.py checks each such member against
``simulate``).
"""
from __future__ import annotations

import time
from typing import Any, Callable, List, Optional, Sequence

from ttbi import _core
from ttbi.errors import CaseError, DivergenceError
from ttbi.fe.result import Result
from ttbi.fe.simulate import prepare, window_args, wrap_result
from ttbi.schema.case import Case


def simulate_many(cases: Sequence[Case], *, progress: Optional[Callable[[int, int], None]] = None,
                  stream_to: None = None) -> List[Result]:
    """Run every case; the i-th ``Result`` equals ``simulate(cases[i])``: a case whose own run
    steps the moving window (``solver.window``, a line long enough) steps it alone, the others
    step the full model together in lockstep groups (``attrs["window"]`` says which and why).

    ``progress(steps done, total)`` counts the time steps of all cases (about every 256 steps).
    Every case is checked before any computation (``CaseError`` names the case index); a run
    that diverges raises ``RuntimeError`` naming its case; Ctrl-C raises ``KeyboardInterrupt``.
    ``Result.wall_time_s`` is the call's wall time shared evenly among the cases (they ran
    together); ``Result.info["ensemble_size"]`` is the size of the lockstep group a case ran in.
    ``stream_to`` is refused (``CaseError``): an ensemble holds its records; one run streams
    (``ttbi.simulate(case, stream_to=...)``).
    """
    if stream_to is not None:
        raise CaseError(f"simulate_many(stream_to={stream_to!r}): an ensemble's runs hold their records; stream one run "
                        "at a time with ttbi.simulate(case, stream_to=path)")
    if isinstance(cases, (Case, str, bytes, dict)) or not hasattr(cases, "__iter__"):
        raise CaseError(f"simulate_many(cases): expected a list of ttbi.Case, got {type(cases).__name__}")
    cases = list(cases)
    for i, c in enumerate(cases):
        if not isinstance(c, Case):
            raise CaseError(f"simulate_many(cases): case {i}: expected a ttbi.Case, got {type(c).__name__}")
    models, profiles, facts = [], [], []
    for i, c in enumerate(cases):
        try:
            model, profile, f = prepare(c)
        except CaseError as e:
            raise CaseError(f"case {i}: {e}") from None
        models.append(model)
        profiles.append(profile)
        facts.append(f)
    results: List[Any] = [None] * len(cases)  # the core's raw output per case (RunRecords)
    t0 = time.perf_counter()
    # The core takes one full_field flag and one window mode per call: a call per pair present.
    offset = 0
    for full, window in sorted({(bool(c.output.full_field), window_args(c)) for c in cases}, key=repr):
        idx = [i for i, c in enumerate(cases) if (bool(c.output.full_field), window_args(c)) == (full, window)]
        cb = None
        if progress is not None:
            def cb(done, total, _off=offset):
                progress(_off + done, _off + total)
        try:
            raws = _core.run([models[i] for i in idx], full, cb, *window)
        except (CaseError, DivergenceError) as e:
            # "case j: ..." names the index within this call: name the caller's index (a call
            # with one model gives no index).
            msg = str(e)
            if len(idx) == 1 and not msg.startswith("case "):
                msg = f"case 0: {msg}"
            if msg.startswith("case "):
                j, _, rest = msg[5:].partition(": ")
                if j.isdigit():
                    msg = f"case {idx[int(j)]}: {rest}"
            raise type(e)(msg) from None
        for i, raw in zip(idx, raws):
            results[i] = raw
        offset += sum(int(r["info"]["n_steps"]) for r in raws)
    wall = (time.perf_counter() - t0) / max(len(cases), 1)
    out = []
    for c, profile, f, raw in zip(cases, profiles, facts, results):
        assert raw is not None  # every group ran or raised
        out.append(wrap_result(c, profile, f, raw, wall))
    return out
