"""The assessment's second thread (``assessment.procedure``: the static checks, the envelopes and
the runs' table made while the FE cross-check steps): what it computes is what the assessment
reports, in the same order; a stop or an error on either side is raised as itself and leaves no
thread behind."""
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
    enh, (lm71_c, lm71_d), (env, cat), annex_e = procedure._static_part(
        ttbi.Case(), rows, pre["models"], pre["freqs"], o, 160.0, n0, determinant_lengths_m(ttbi.Case().bridge), pre["design"],
        (pre["vmin"], pre["vmax"]))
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
    assert ran and not _threads()
