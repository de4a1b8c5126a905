"""The assessment's second thread (``assessment.procedure``: what reads the deck and the trains
alone made while the screening runs, the static checks, the envelopes and the runs' table while
the FE cross-check steps): what it computes is what the assessment reports, in the same order; a
stop or an error on either side is raised as itself and leaves no thread behind."""
from __future__ import annotations

import threading

import pytest

import ttbi
from ttbi.assessment import procedure
from ttbi.errors import CaseError

QUICK = dict(figures=False, interaction=False, universal=["HSLM-A1"], engine="screen")


def _threads():
    return [t for t in threading.enumerate() if t.name.startswith("ttbi-statics")]


def test_the_second_threads_results_are_the_assessments(monkeypatch):
    """The statics computed beside the FE passage are the ones computed alone, after it."""
    a = ttbi.assess(ttbi.Case(), 160.0, **QUICK)
    o = ttbi.AssessOptions.from_keywords(line_speed_kmh=160.0, **QUICK)
    pre = procedure.preflight(ttbi.Case(), o)
    n0 = pre["freqs"]["nominal"][0][0]
    from ttbi.evaluation.checks import determinant_lengths_m
    rows = a.runs.to_dict(orient="records")
    def row_free():  # (computed here, after the rows, in this thread)
        return procedure._row_free_part(ttbi.Case(), pre["models"], o, 160.0, n0, pre["design"], pre["vmin"], pre["vmax"])
    enh, (lm71_c, lm71_d), (env, cat), annex_e = procedure._static_part(
        ttbi.Case(), rows, pre["models"], pre["freqs"], o, 160.0, n0, determinant_lengths_m(ttbi.Case().bridge), pre["design"],
        row_free)
    assert a.checks["design_enhancement"]["value"] == enh["value"]
    assert a.lm71 == lm71_d and a.annex_e == annex_e
    for k, c in lm71_c.items():
        assert a.checks[k]["value"] == c["value"]
    # The checks in the order they always had: the tier-1 checks, the tier-2 ones, then these.
    keys = list(a.checks)
    assert keys.index("design_enhancement") > keys.index("body_acceleration")
    assert keys.index("design_enhancement") < min(keys.index(k) for k in lm71_c)
    assert not _threads()


def test_a_stop_during_the_fe_passage_is_raised_and_leaves_no_thread(monkeypatch):
    def stop(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(procedure, "_fe_cross_check", stop)
    with pytest.raises(KeyboardInterrupt):
        ttbi.assess(ttbi.Case(), 160.0, **QUICK)
    assert not _threads()


def test_an_error_of_the_second_thread_is_raised_as_itself(monkeypatch):
    ran = []
    real = procedure._fe_cross_check

    def fe(*args, **kwargs):
        ran.append(True)
        return real(*args, **kwargs)

    def refuse(*args, **kwargs):
        raise CaseError("checks.lm71_alpha = 9: refused (test)")
    monkeypatch.setattr(procedure, "_fe_cross_check", fe)
    monkeypatch.setattr(procedure, "lm71_checks", refuse)
    with pytest.raises(CaseError, match="lm71_alpha = 9"):
        ttbi.assess(ttbi.Case(), 160.0, **QUICK)
    # (refused while the screening ran: raised after it, before the FE passage; had the thread
    # not reached it by then, after the FE passage, as itself all the same)
    assert not _threads()


def test_a_stop_during_the_screening_is_raised_and_leaves_no_thread(monkeypatch):
    import time
    real = procedure._row_free_part

    def slow(*args, **kwargs):  # (the second thread still busy when the stop comes)
        time.sleep(0.5)
        return real(*args, **kwargs)

    def stop(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(procedure, "_row_free_part", slow)
    monkeypatch.setattr(procedure, "screen_tier", stop)
    with pytest.raises(KeyboardInterrupt):
        ttbi.assess(ttbi.Case(), 160.0, **QUICK)
    assert not _threads()


def test_what_reads_the_deck_alone_starts_before_the_screening_ends(monkeypatch):
    """LM71, Annex E and the static moment envelopes are computed in the second thread, started
    before the screening's last passage ends (they overlap it), once."""
    import time
    seen = []
    real_part, real_tier = procedure._row_free_part, procedure.screen_tier

    def part(*args, **kwargs):
        seen.append(("row_free", time.perf_counter(), threading.current_thread().name))
        return real_part(*args, **kwargs)

    def tier(*args, **kwargs):
        try:
            return real_tier(*args, **kwargs)
        finally:
            seen.append(("screen_end", time.perf_counter(), threading.current_thread().name))
    monkeypatch.setattr(procedure, "_row_free_part", part)
    monkeypatch.setattr(procedure, "screen_tier", tier)
    ttbi.assess(ttbi.Case(), 160.0, **QUICK)
    (start,) = [t for t in seen if t[0] == "row_free"]
    assert start[2].startswith("ttbi-statics")
    assert start[1] < max(t[1] for t in seen if t[0] == "screen_end")
    assert not _threads()
