"""The result of ``ttbi.assess``: ``Assessment``, every number of the report, and its verdict
(``ttbi.assessment.verdicts``: the required checks decide it)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

from ttbi.assessment import verdicts
from ttbi.files.report_page import Encoded, encoded


@dataclass
class Assessment:
    """The result of ``ttbi.assess``: every number of the report. ``runs``/``interaction``:
    one DataFrame row per moving-force / interaction passage; ``checks``: per check its
    governing value, limit, passed (the value against the limit; None: not evaluated or no
    limit), required (by the code for this bridge, with ``required_why``), clause and governing
    case. The verdict (``passed``, ``exit_code``) follows the required checks only;
    ``exceeding`` lists the checks run for information that exceed their limit."""
    flowchart: dict
    inputs: dict
    frequencies: dict
    damping: dict
    bounds: dict
    checks: Dict[str, dict]
    comparison: List[dict]
    annex_e: dict
    runs: Any = None
    interaction: Any = None
    not_covered: Dict[str, str] = field(default_factory=dict)
    files: List[str] = field(default_factory=list)
    failed_runs: List[dict] = field(default_factory=list)
    # LM71 × α × Φ on the deck (ttbi.lm71): per span and deck end, with the worst placement.
    lm71: dict = field(default_factory=dict)
    # The governing passages' discretization error (``assess(discretization=True)``): one row per
    # passage and output, from ``ttbi.convergence`` (dt halved twice).
    discretization: List[dict] = field(default_factory=list)
    # What identifies the report: ttbi version, date, case file and its sha256, the case as TOML.
    identity: dict = field(default_factory=dict)
    # Shear and moment envelopes per span and load model (``assessment.envelopes``; N, N m).
    envelopes: dict = field(default_factory=dict)
    # EN 15528 line categories against the design load, for information (``assessment.line_categories``).
    line_categories: dict = field(default_factory=dict)

    @property
    def incomplete(self) -> List[str]:
        """Why the assessment cannot say "pass": a failed passage that could govern a required
        check, a required check not evaluated."""
        return verdicts.incomplete(self.checks, self.flowchart, self.failed_runs)

    @property
    def failing(self) -> List[str]:
        """The required checks that fail."""
        return verdicts.failing(self.checks, self.flowchart)

    @property
    def exceeding(self) -> List[str]:
        """The checks run for information (not required for this bridge) beyond their limit."""
        return verdicts.exceeding(self.checks, self.flowchart)

    @property
    def passed(self) -> Optional[bool]:
        """False if a required check fails; None ("INCOMPLETE") if a passage that could govern a
        required check failed or a required check was not evaluated; True only if every required
        check with a limit passes. Checks run for information never decide it."""
        return verdicts.passed(self.checks, self.flowchart, self.failed_runs)

    @property
    def exit_code(self) -> int:
        """3: a required check fails; 1: incomplete; 0: pass."""
        return {False: 3, None: 1, True: 0}[self.passed]

    def _verdict(self) -> str:
        """The report's headline words (``report_sections.headline_text``: never "every
        required check passes" while a required quantity has no limit)."""
        from ttbi.assessment.report_sections import headline_text
        return headline_text(self)[1]

    def __repr__(self) -> str:
        # One line: the verdict, the flowchart's answer and the runs (a dataclass repr would
        # print every DataFrame row).
        fc = self.flowchart
        n = 0 if self.runs is None else len(self.runs)
        m = 0 if self.interaction is None else len(self.interaction)
        failing, over = self.failing, self.exceeding
        return (f"<ttbi.Assessment {self._verdict()}{': ' + ', '.join(failing) if failing else ''}"
                f"{'; for information, beyond the limit: ' + ', '.join(over) if over else ''}; "
                f"dynamic analysis {'required' if fc.get('dynamic_analysis_required') else 'not required'}, "
                f"n0 {fc.get('n0_Hz', float('nan')):.3f} Hz; {n} moving-force and {m} interaction passages>")

    def _repr_html_(self) -> str:
        import html
        fc = self.flowchart
        lo, hi = fc.get("n0_limits_Hz") or (None, None)
        head = (f"<b>ttbi.Assessment</b>: {html.escape(self._verdict())}"
                + (f" ({html.escape('; '.join(self.incomplete))})" if self.incomplete else "")
                + f"<br>dynamic analysis {'required' if fc.get('dynamic_analysis_required') else 'not required'}; "
                f"n0 = {fc.get('n0_Hz', float('nan')):.3f} Hz"
                + (f" (Fig. 6.10 limits {lo:.3f} … {hi:.3f} Hz)" if lo is not None and hi is not None else ""))
        from ttbi.assessment.display import check_unit, value_in_unit
        # each value in its check's unit at 4 significant digits (as the report and the CLI print it)
        fmt = lambda v, k: html.escape(value_in_unit(v, check_unit(k)) if v is None or isinstance(v, (int, float)) else str(v))
        req = lambda k: "required" if verdicts.is_required(k, self.checks, fc) else "for information"
        rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{fmt(c.get('value'), k)}</td><td>{fmt(c.get('limit'), k)}</td>"
                       f"<td>{html.escape(verdicts.verdict_word(k, {**c, 'required': verdicts.is_required(k, self.checks, fc)}))}</td><td>{req(k)}</td></tr>" for k, c in self.checks.items())
        return (f"<p>{head}</p><table><thead><tr><th>check</th><th>governing value</th><th>limit</th><th>verdict</th>"
                f"<th>by the code</th></tr></thead><tbody>{rows}</tbody></table>")

    def to_dict(self) -> dict:
        """Every number (report.json), with ``digest`` = {"case_sha256", "results_sha256"} of the
        embedded case and of the rest (``ttbi.files.report_page``: what is hashed)."""
        return self._dict()

    def _dict(self, runs: Optional[list] = None) -> dict:
        """``to_dict``; ``runs``: the records of ``self.runs`` when made beforehand (``prepared_runs``)."""
        d = self._numbers(runs)
        d["digest"] = digest(d)
        return d

    def _numbers(self, runs: Optional[list] = None) -> dict:
        return _plain(dict(flowchart=self.flowchart, inputs=self.inputs, frequencies=self.frequencies,
                           damping=self.damping, bounds=self.bounds, checks=verdicts.with_verdicts(self.checks), comparison=self.comparison,
                           annex_e=self.annex_e, not_covered=self.not_covered, passed=self.passed,
                           failing=self.failing, exceeding=self.exceeding,
                           incomplete=self.incomplete, failed_runs=self.failed_runs, identity=self.identity,
                           discretization=self.discretization, lm71=self.lm71, envelopes=self.envelopes,
                           line_categories=self.line_categories, runs=_records(self.runs) if runs is None else runs,
                           interaction_runs=_records(self.interaction)))


def digest(d: dict) -> dict:
    """{"case_sha256", "results_sha256"} of report.json's content ``d`` (None for a case not held)."""
    from ttbi.files.report_page import case_sha256, results_sha256
    toml_text = (d.get("identity") or {}).get("case_toml")
    return dict(case_sha256=None if not toml_text else case_sha256(toml_text), results_sha256=results_sha256(d))


class _Plain(list):
    """Records already plain (``_records``): ``_plain`` passes them through."""


def prepared_runs(rows: List[dict]) -> tuple:
    """The moving-force table of ``rows`` made once, ahead of the report (the assessment makes it
    while the FE passages step): (``Assessment.runs``, the DataFrame; its records as
    ``report_page.Encoded``, their report.json and digest texts made; runs.csv's bytes)."""
    import pandas as pd
    df = pd.DataFrame(rows)
    return df, encoded(_records(df)), df.to_csv(index=False).encode("utf-8")


def _records(df) -> list:
    """The rows as plain dicts, column by column (float columns at once: a non-finite value is
    None), the same as ``_plain(df.to_dict(orient="records"))`` in a fraction of the time (the
    seed's 4 370 screening rows were 0.4 s per call)."""
    if df is None or len(df) == 0:
        return []
    cols = []
    for c in df.columns:
        s = df[c]
        if s.dtype.kind == "f":
            v = s.to_numpy()
            cols.append([x if f else None for x, f in zip(v.tolist(), np.isfinite(v).tolist())])
        elif s.dtype.kind in "iub":
            cols.append(s.tolist())
        else:
            v = s.tolist()  # (text, None, whole numbers and truth values are plain already)
            cols.append(v if all(type(x) in _PLAIN_SCALARS for x in v) else [_plain(x) for x in v])
    names = [str(c) for c in df.columns]
    return _Plain(dict(zip(names, row)) for row in zip(*cols))


_PLAIN_SCALARS = (str, int, bool, type(None))


def _plain(v):
    if isinstance(v, (_Plain, Encoded)):
        return v
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    if type(v).__name__ in ("NAType", "NaTType"):  # pandas' missing value (a table's empty cell): null
        return None
    return v
