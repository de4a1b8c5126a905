"""What the web application reads from ttbi beyond its top-level names (``ttbi.Case``,
``ttbi.assess``, ...): kept in this one module, so a move of ttbi's modules is fixed here only."""
from __future__ import annotations

import dataclasses
import json
from typing import Dict, Optional

import ttbi

# Files written all or nothing, folders checked before use, a killed process's leftovers removed:
# ``ttbi.files.atomic`` owns them (the same rules as ``ttbi run --out``); the web modules use them from here.
from ttbi.errors import OutputError  # noqa: F401
from ttbi.files.atomic import (  # noqa: F401
    atomic_write_bytes,
    atomic_write_json,
    check_output_dir,
    output_error,
    remove_stale_temp_dirs,
)


def grid_max_points() -> int:
    """The command line's bound on the runs of one grid (``ttbi sweep --max-points``): the same
    bound on a screening job's trains x speeds."""
    from ttbi.schema.work import MAX_POINTS
    return int(MAX_POINTS)


def flowchart(case, line_speed_kmh: float, edition: str = "2003") -> dict:
    """Fig. 6.9 for the case's bridge, as ``ttbi.assess`` decides it (its own function)."""
    from ttbi.assessment.procedure import flowchart_of
    return flowchart_of(case, line_speed_kmh, edition)


def check_units(checks: Dict[str, dict]) -> Dict[str, str]:
    """{check name: unit} of an assessment's checks, from the check catalogue
    (``ttbi.checks.catalogue()``, the one source of units)."""
    df = ttbi.checks.catalogue()
    units = dict(zip(df["name"].astype(str), df["unit"].astype(str)))
    return {k: units.get(k, "") for k in checks}


def executor_for(scheduler):
    """(executor, close) for a job's runs: a Dask cluster's executor when the server was started
    with ``--scheduler`` (as ``ttbi sweep --scheduler``), else (None, no-op): ``ttbi.assess``
    then makes the local process pool of ``ttbi.studies.executors`` with the job's ``workers``."""
    if scheduler is None:
        return None, lambda: None
    from dask.distributed import Client

    from ttbi.studies.executors import _connect
    client = _connect(Client, scheduler)
    return client.get_executor(), client.close


def die_with_parent(parent_pid: int) -> None:
    """A job process must not outlive the server (``kill -9`` of the server): the executors' rule."""
    from ttbi.studies.executors import die_with_parent as core_die_with_parent
    core_die_with_parent(parent_pid)


def table_fields():
    """{table: dataclass} of the case schema, in the order of a case file."""
    return {f.name: f.default_factory for f in dataclasses.fields(ttbi.Case)}


def governing_history(a, out):
    """The governing deck-acceleration passage's history (as the report's figure draws it:
    ``ttbi.assessment.report_figures.governing_history``), as data for the page's plot; None
    without one."""
    from ttbi.assessment.report_figures import governing_history as history
    got = history(a, out)
    if got is None:
        return None
    g, t, acc, filt = got
    return dict(title=f"governing passage: {g['train']} at {g['speed_kmh']:g} km/h ({g['bound']} mass), x = {g['section_m']:g} m",
                t_s=t.tolist(), series={"deck acceleration as computed (m/s²)": acc.tolist(),
                                        f"content up to {g.get('pass_band_Hz') or g['cutoff_Hz']:.3g} Hz (m/s²)": filt.tolist()})


def parse_speeds(text: str, path: str):
    """A speed list from the grid grammar of ``ttbi sweep`` (``100:200:5``, ``160,200``)."""
    from ttbi.studies.grid import parse_values
    return parse_values(text, path, max_values=grid_max_points())


def check_plots() -> dict:
    """{check: [axis title, runs column, scale]} of the report's envelope figures
    (``ttbi.assessment.report_figures.CHECK_TITLES``: the quantity's words, the column, the
    scale) with the unit of the check catalogue at that scale (``axis_title``): the page draws
    the same checks from report.json's runs."""
    from ttbi.assessment.report_figures import CHECK_TITLES
    return {k: [axis_title(k, v[0], v[2]), v[1], v[2]] for k, v in CHECK_TITLES.items()}


_PREFIX = {1.0: "", 1e3: "m", 1e6: "µ", 1e-3: "k", 1e-6: "M"}
_SUPERSCRIPT = str.maketrans("234", "²³⁴")


def unit_label(unit: str, scale: float = 1.0) -> str:
    """A catalogue unit ("m/s2", "rad", "N m", "1") as an axis shows it after multiplying the
    values by ``scale`` ("m/s²", "mrad", "MN m", ""); None for a scale with no SI prefix."""
    unit = "" if unit in ("1", "", "nan") else unit
    if not unit:
        return ""
    prefix = _PREFIX.get(float(scale))
    if prefix is None:
        return None  # type: ignore[return-value]
    return (prefix + unit).translate(_SUPERSCRIPT)


def axis_title(check: str, words: str, scale: float = 1.0) -> str:
    """The axis title of a check: the report's words for the quantity (without a unit of their
    own) and the check catalogue's unit at ``scale`` (``ttbi.checks.catalogue()``, the one
    source of units)."""
    import re
    df = ttbi.checks.catalogue()
    units = dict(zip(df["name"].astype(str), df["unit"].astype(str)))
    name = re.sub(r"\s*\([^)]*\)\s*$", "", words)
    unit = unit_label(units.get(check, ""), scale) if check in units else None
    if unit is None:
        return words
    return f"{name} ({unit})" if unit else name


class OptionError(ttbi.CaseError):
    """A job option refused by the function's own guard: ``option`` names the keyword at fault."""

    def __init__(self, option: str, message: str):
        super().__init__(message)
        self.option = option


def verdict_words(a) -> str:
    """The assessment's verdict in the report's words (``report_sections.headline_text``: never
    "every required check passes" while a required quantity has no limit)."""
    from ttbi.assessment.report_sections import headline_text
    return headline_text(a)[1]


def with_verdicts(checks: dict) -> dict:
    """The checks of a passage's summary, each with ``verdict`` and ``verdict_words`` in the
    assessment's words (``assessment.verdicts.VERDICT_WORDS``, their one owner)."""
    from ttbi.assessment.verdicts import with_verdicts as words
    return words(checks)


# The result files whose checks the page shows with their verdicts' words.
CHECKED_FILES = ("report.json", "summary.json")


def page_view(name: str, path: str) -> Optional[dict]:
    """A job's result file as the page reads it, or None to serve the file as it is. A file
    written before the verdicts' words existed (a job kept across an upgrade) has checks without
    ``verdict_words``; the page gets them filled from the check's own value, limit and
    requirement by their one owner (``with_verdicts``), so its table shows the words instead of
    "—". The file on disk (what was filed, with its digest) is never changed."""
    if name not in CHECKED_FILES:
        return None
    try:
        with open(path, encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError):
        return None  # served as it is: the page says what it cannot read
    checks = data.get("checks") if isinstance(data, dict) else None
    if not isinstance(checks, dict) or all(isinstance(c, dict) and "verdict_words" in c for c in checks.values()):
        return None
    old = {k: c for k, c in checks.items() if isinstance(c, dict) and "verdict_words" not in c}
    return {**data, "checks": {**checks, **with_verdicts(old)}}


def renamed_options() -> dict:
    """{old keyword: what to say instead} of ``ttbi.assess`` (``assessment.options.RENAMED``)."""
    from ttbi.assessment.options import RENAMED
    return dict(RENAMED)


def check_assess_options(case, options: dict) -> None:
    """A job's assessment options checked before the job is queued, as ``ttbi.assess`` checks
    them: ``ttbi.AssessOptions`` built from them (its own guards: the numbers and the work they
    ask for, the names, the edition and engine; an unknown or renamed option named), then what
    needs the case (``procedure.preflight``: the speed range and the mass bounds, the trains, the
    damping, the work and the time step of the runs, all before the first run). Raises
    ``OptionError`` naming the keyword: where a message names two (a speed grid too fine names
    the line speed and the step), the one the request gave whose default the guard accepts."""
    import dataclasses
    import re

    from ttbi.assessment import procedure
    fields = [f.name for f in dataclasses.fields(ttbi.AssessOptions)]

    def named(e: Exception) -> list:
        return [k for k in [*options, *fields] if re.search(rf"(?<![\w.]){k}(?!\w)", str(e))]

    try:
        o = ttbi.AssessOptions.from_keywords(**options)
    except ttbi.CaseError as e:
        keys = named(e)
        given = [k for k in keys if k in options]
        for k in reversed(given if len(given) > 1 else []):
            try:
                ttbi.AssessOptions.from_keywords(**{j: v for j, v in options.items() if j != k})
            except ttbi.CaseError:
                continue
            raise OptionError(k, str(e)) from None
        unknown = [k for k in options if k not in fields]
        raise OptionError((unknown or given or keys or ["line_speed_kmh"])[0], str(e)) from None

    def guard(fn, keys):
        try:
            return fn()
        except ttbi.CaseError as e:
            given = [k for k in named(e) if k in options]
            raise OptionError((given or list(keys))[0], str(e)) from None

    # What assess checks of the case against them before its first run (procedure.preflight: the
    # speed range, bounds, trains, damping, the runs' work and time step), refused naming an option.
    guard(lambda: procedure.preflight(case, o), ("speed_min_kmh", "bounds", "real_trains", "universal", "damping_percent",
                                                 "damping_above_code", "dt_s", "speed_step_kmh", "line_speed_kmh"))


# The stages of ``ttbi.assess`` the page names in its progress: (module, function, label).
ASSESS_STAGES = (("procedure", "screen_tier", "moving-force passages (modal screening), train by train"),
                 ("procedure", "moving_force_tier", "moving-force passages (FE model)"),
                 ("procedure", "_fe_cross_check", "the governing passage again on the FE model"),
                 ("procedure", "_interaction_tier", "interaction passages (real trains with their cars)"),
                 ("report", "write_report", "the report, its tables and figures"))


def name_the_stages(set_stage) -> None:
    """In a job's own process only: each stage of ``ttbi.assess`` calls ``set_stage(label)``
    when it starts (the assessment's progress counter restarts per stage without naming it).
    A stage started inside another (the FE cross-check runs the FE tier) keeps the outer name."""
    import functools

    from ttbi.assessment import procedure, report
    modules = {"procedure": procedure, "report": report}
    depth = [0]
    for mod_name, fn_name, label in ASSESS_STAGES:
        mod = modules[mod_name]
        fn = getattr(mod, fn_name, None)
        if fn is None:
            continue

        def wrapped(*a, _fn=fn, _label=label, **k):
            if depth[0] == 0:
                set_stage(_label)
            depth[0] += 1
            try:
                return _fn(*a, **k)
            finally:
                depth[0] -= 1
        setattr(mod, fn_name, functools.wraps(fn)(wrapped))


# Screening columns the page plots: the check each one is (its axis title and scale from the
# report's figures, ``report_figures.CHECK_TITLES``), and the rest with their units.
_SCREEN_CHECKS = {"deck_acceleration": "max_acceleration_mps2", "phi_dyn": "phi_dyn", "deck_end_rotation": "end_rotation_rad"}
_SCREEN_OTHER = {"midspan_max_deflection_m": ("midspan deflection, largest downward (mm)", 1000.0),
                 "max_deflection_m": ("deflection, largest downward anywhere (mm)", 1000.0),
                 "max_moment_Nm": ("bending moment, largest sagging (MN m)", 1e-6)}


def screen_plots(case) -> dict:
    """{key: [axis title, screen column, scale, limit or None]} of a screening job's plots: keyed
    by the check name where the column is one (so a screening and an assessment compare on
    one axis), the limit the case's checks give it (``evaluation.checks``: the deck
    acceleration's for the case's track; the end rotation's when the case sets one)."""
    from ttbi.assessment.report_figures import CHECK_TITLES
    from ttbi.evaluation.checks import deck_acceleration_limit
    limits = {"deck_acceleration": deck_acceleration_limit(case)[0],
              "deck_end_rotation": getattr(case.checks, "deck_end_rotation_limit_rad", None)}
    out = {}
    for check, col in _SCREEN_CHECKS.items():
        words, _, scale = CHECK_TITLES.get(check, (check.replace("_", " "), col, 1.0))
        lim = limits.get(check)
        out[check] = [axis_title(check, words, scale), col, scale, None if lim is None else float(lim)]
    for col, (title, scale) in _SCREEN_OTHER.items():
        out[col] = [title, col, scale, None]
    return out


def report_line_speed_kmh(path: str):
    """The line speed V (km/h) a ``report.html`` was assessed at, as its digest records it
    (``options.line_speed_kmh``, every digit; ``files.report_page.read_report_page``), or None for
    a page without one (written before digests)."""
    from ttbi.errors import CaseError
    from ttbi.files.report_page import read_report_page
    try:
        _, digest = read_report_page(path)
    except (CaseError, OSError):
        return None
    v = ((digest or {}).get("options") or {}).get("line_speed_kmh")
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def report_has_digest(path: str) -> bool:
    """Whether a ``report.html`` holds a digest element (``files.report_page.read_report_page``);
    False for a page without one (written before digests, or the digest removed)."""
    from ttbi.errors import CaseError
    from ttbi.files.report_page import read_report_page
    try:
        _, digest = read_report_page(path)
    except (CaseError, OSError):
        return False
    return digest is not None


def check_passage(case) -> None:
    """A single-passage job's case through the core's own guards (size, steps, memory:
    ``ttbi.fe.simulate.resolve``, the model built, nothing run) before the job is queued."""
    from ttbi.fe.simulate import resolve
    resolve(case)
