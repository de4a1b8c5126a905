"""What the window tests share (tests/test_window.py, tests/test_window_stream.py,
tests/test_window_margins.py): their solver settings, the fixture that silences the resolution
warning, and every peak a passage's summary reports, by its path in the summary."""
from __future__ import annotations

import warnings

import pytest

import ttbi

# A short approach, dt 2 ms (a step a user picks over 30 m spans), one record in 10.
SOLVER = dict(approach_m=0.5, departure_m=0.0, dt_s=2e-3, record_every=10)


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ttbi.ResolutionWarning)
        yield

# The summary's peaks (not their times, places or wheelsets, nor counts and wall time).

SUMMARY_PEAKS = ("midspan_max_deflection_m", "midspan_max_abs_acceleration_mps2", "max_force_N", "min_force_N",
                 "max_abs_body_acceleration_mps2")


def summary_peaks(summary, path=""):
    """(path, value) of every summary peak."""
    if isinstance(summary, dict):
        for k, v in summary.items():
            yield from summary_peaks(v, f"{path}.{k}")
            if k in SUMMARY_PEAKS and isinstance(v, float):
                yield f"{path}.{k}", v
    elif isinstance(summary, list):
        for i, v in enumerate(summary):
            yield from summary_peaks(v, f"{path}[{i}]")
