"""The files of an EN 1991-2 assessment (``ttbi.assess(..., out=DIR)``):

* ``DIR/report.html``: self-contained and printable (A4): a title block that identifies it (name,
  date, ttbi version, case file and sha256), the verdict naming every failing check and every
  check for information beyond its limit, the inputs with units, the flowchart, the checks with
  their units and what the code requires, the figures (embedded PNG), and the case itself as
  TOML in ``<script type="application/toml" id="ttbi-case">`` (``ttbi.load_case("report.html")``
  reads it back);
* ``DIR/report.json``: every number of the assessment (``Assessment.to_dict``);
* ``DIR/runs.csv``, ``DIR/interaction.csv``, ``DIR/checks.csv``: the tables;
* ``DIR/report.xlsx`` with ``AssessOptions.xlsx`` (``ttbi assess --xlsx``; ``ttbi.assessment.xlsx``).
Every file is written to a temporary file and renamed (``ttbi.files.atomic``).
"""
from __future__ import annotations

import html
import os
from typing import List, Optional

from ttbi.assessment import report_sections as sec
from ttbi.assessment.display import num
from ttbi.assessment.report_envelopes import envelopes_html, line_categories_html
from ttbi.assessment.report_figures import envelope_figures, history_figure, modes_figure  # noqa: F401
from ttbi.files.atomic import atomic_write_bytes, write_result_dir
from ttbi.files.report_page import CASE_SCRIPT_ID, case_script, digest_script, report_json  # noqa: F401

# Print: A4, every text at 7 pt or more, tables within the page (their right border kept), a line
# breaks between words only (never inside a check's name), page "n of N" at the foot.
STYLE = """
body{font-family:sans-serif;max-width:1100px;margin:auto;font-size:13px;line-height:1.35}
table{border-collapse:collapse;margin:6px 0;max-width:100%}
td,th{border:1px solid #bbb;padding:2px 5px;vertical-align:top;text-align:left;overflow-wrap:normal;word-break:normal;hyphens:none}
td.n{text-align:right;white-space:nowrap}
th{background:#eee}
table.wide{width:calc(100% - 2px);table-layout:auto}
table.notes td{overflow-wrap:anywhere}
table.notes td code{overflow-wrap:normal;word-break:normal}
td.u{white-space:nowrap}
.nw{white-space:nowrap}
table.notes td:first-child{overflow-wrap:normal}
table.title th{width:22%}
code{font-size:95%}
.verdict{border:2px solid #444;padding:6px 10px;margin:8px 0}
.fail{border-color:#b00;background:#fee}
.pass{border-color:#070;background:#efe}
.incomplete{border-color:#a60;background:#ffe}
.info{border:2px solid #c80;background:#fff5e0;padding:6px 10px;margin:8px 0}
img{max-width:100%}
figure{margin:8px 0;page-break-inside:avoid;break-inside:avoid}
figure img{width:186mm;max-width:100%}
figcaption{font-size:11px;color:#333}
h2{border-bottom:1px solid #999;margin-top:18px}
@media print{
 body{max-width:none;font-size:8.5pt}
 h1{font-size:14pt} h2{font-size:11pt;page-break-after:avoid;break-after:avoid}
 figcaption{font-size:7.5pt}
 table{page-break-inside:auto}
 tr{page-break-inside:avoid;break-inside:avoid}
 .verdict,.info{page-break-inside:avoid}
 td,th{padding:1px 3px}
 .appendix{page-break-before:always;break-before:page}
}
"""


def _page_rule(foot: str) -> str:
    """A4 margins and the foot of every printed page: the document's identity and "page n of N"."""
    # A CSS string inside <style>: a backslash, a quote, "<" (so no "</style>" can close the
    # element) and every control character as CSS escapes ("\\3C "), the text otherwise as given.
    text = "".join(f"\\{ord(c):X} " if c in '\\"<>' or ord(c) < 32 or 0x7F <= ord(c) < 0xA0 or c in "\u2028\u2029" else c
                   for c in foot)
    return ("@page{size:A4;margin:14mm 12mm 16mm 12mm;"
            f"@bottom-left{{content:\"{text}\";font-size:7.5pt;color:#333;font-family:sans-serif}}"
            "@bottom-right{content:\"page \" counter(page) \" of \" counter(pages);font-size:7.5pt;color:#333;font-family:sans-serif}}")


def _title_rows(a, d: dict) -> list:
    i, inp = a.identity, a.inputs
    r = i.get("report") or {}
    dg = d["digest"]
    rows = [(k, r[k]) for k in ("project", "client") if r.get(k)]
    rows += [("bridge", i.get("name"))]
    rows += [(k, r[k]) for k in ("document", "revision", "author", "checker") if r.get(k)]
    rows += [("date", i.get("date_utc")), ("ttbi version", i.get("ttbi_version")),
             ("line speed V", f"{num(inp.get('line_speed_kmh'))} km/h"), ("EN 1991-2 edition", inp.get("edition")),
             ("case file", i.get("case_file_abs") or i.get("case_file") or "none (the case is embedded in this file)")]
    if i.get("case_sha256"):
        rows.append(("sha256 of that file (as read)", i["case_sha256"]))
    rows += [("sha256 of the embedded case (as assessed)", dg.get("case_sha256") or "—"),
             ("sha256 of the results", dg.get("results_sha256"))]
    return rows


def _title(a, d: dict) -> str:
    body = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>" for k, v in _title_rows(a, d))
    return (f"<h1>EN 1991-2 dynamic assessment: {html.escape(str(a.identity.get('name', '')))}</h1>"
            f"<table class=\"wide title\"><tbody>{body}</tbody></table>"
            "<p>The digests tie this document to its numbers: <code>ttbi.load_case</code> of this file refuses an "
            "embedded case that is not the one assessed, <code>ttbi assess --verify</code> of this file reruns it and "
            "compares the results.</p>")


def _foot(a) -> str:
    r = a.identity.get("report") or {}
    bits = [r.get("project"), str(a.identity.get("name", "")), r.get("document"),
            f"rev. {r['revision']}" if r.get("revision") else None, a.identity.get("date_utc")]
    return " — ".join(b for b in bits if b)


def _figures_html(figures) -> str:
    return "".join(f"<figure><img alt=\"{html.escape(t)}\" src=\"data:image/png;base64,{b}\"><figcaption>{html.escape(t)}"
                   f"</figcaption></figure>" for t, b in figures)


def _case_script(toml_text: str) -> str:
    """The case as TOML inside the page (``ttbi.files.report_page.case_script``)."""
    return case_script(toml_text)


def _rerun(d: dict) -> dict:
    """What the page's digest element holds: the digest and the options ``--verify`` reruns
    (``d``: report.json's content, ``Assessment.to_dict``)."""
    return dict(d["digest"], options=d["inputs"].get("options"))


def html_report(a, figures: List[tuple], engines: str = "", axles=None, numbers: Optional[dict] = None) -> str:
    """The page of ``a``; ``numbers``: ``a.to_dict()`` when the caller has it already (it is
    computed once per report: every number, then their digest, is most of the page's cost)."""
    d = a.to_dict() if numbers is None else numbers
    fc = d["flowchart"]
    de = a.checks.get("design_enhancement", {})
    lm = [dict(span=s["span_index"] + 1, L=s["span_m"], x=s["section_m"], d=s["deflection_m"] * 1e3,
               d0=s["deflection_static_m"] * 1e3, r=s["span_over_deflection"], phi=s["phi"], model=s["load_model"])
          for s in (a.lm71 or {}).get("spans", [])]
    lim = fc["n0_limits_Hz"]
    settings: set = set()  # the case settings the text names: their keys in appendix E
    parts = [_title(a, d), sec.headline_html(a, d),
             "<h2>1. Inputs</h2>", sec.inputs_html(a),
             "<h2>2. Is a dynamic analysis required? (Fig. 6.9)</h2>",
             f"<p>n0 = {num(fc['n0_Hz'])} Hz (deck with its permanent load); limits of Fig. 6.10: "
             f"{'—' if not lim else num(lim[0]) + ' … ' + num(lim[1])} Hz. {html.escape(sec.display.tidy(fc['torsion']))}.</p>",
             sec.table(sec.flowchart_rows(fc), ["question", "answer", "values", "note", "clause"], cls="wide"),
             "<h2>3. Load models and speeds</h2>",
             sec.table(sec.load_model_rows(d), ["name", "kind", "cross", "vmax", "spacings", "speeds", "res"],
                       ["train", "kind", "data checked", "own top speed (km/h)", "regular spacings (m)", "speeds run",
                        "resonance speeds: number, range (km/h)"], cls="wide", numeric=("vmax", "speeds")),
             "<p>The source of every load model is in the appendix.</p>",
             "<h2>4. Checks (governing over every train, speed and mass bound)</h2>",
             "<p>“required”: the code requires the check for this bridge (why: appendix); the verdict follows the "
             "required checks only. “information”: run beyond the requirement; beyond its limit it is stated at the top.</p>",
             sec.table(sec.check_rows(a), ["check", "value", "limit", "unit", "required", "verdict", "case", "clause"],
                       ["check", "value", "limit", "unit", "by the code", "verdict", "governing case", "clause"], cls="wide",
                       numeric=("value", "limit")),
             engines,
             "<h2>5. Design moment and LM71 × Φ</h2>",
             f"<p>{html.escape(sec.display.tidy(de.get('statement') or '—'))}. LM71 at its worst position for the moment at "
             f"x = {num(de.get('lm71_section_m'))} m: {num((de.get('lm71_moment_Nm') or float('nan')) / 1e6)} MN m (α = 1, "
             f"without Φ).</p>",
             sec.table(lm, ["span", "L", "x", "d", "d0", "r", "phi", "model"],
                       ["span", "L (m)", "section (m)", "δ with Φ (mm)", "δ without Φ (mm)", "L/δ", "Φ", "load model"],
                       numeric=("L", "x", "d", "d0", "r", "phi")) if lm else "",
             "<h2>6. Interaction model against moving forces (governing cases)</h2>",
             sec.table(sec.comparison_rows(d), ["train", "check", "speed", "bound", "mf", "it", "unit", "ratio"],
                       ["train", "check", "speed (km/h)", "mass", "moving forces", "interaction", "unit",
                        "ratio interaction / moving forces"], cls="wide", numeric=("speed", "mf", "it", "ratio"))
             if d["comparison"] else "<p>No interaction runs (no real train with cars, or the tier was not run).</p>",
             "<h2>7. Annex E estimate (beside the runs)</h2>",
             f"<p>critical train (estimate): {sec.cell(d['annex_e'].get('critical_train'))}. "
             f"{html.escape(sec.display.tidy(d['annex_e'].get('method', d['annex_e'].get('note', ''))))}</p>",
             "<h2>8. Not covered</h2>",
             sec.table([dict(item=sec.client_text(k, settings), why=sec.client_text(v, settings)) for k, v in d["not_covered"].items()],
                       ["item", "why"], cls="wide")]
    if d["discretization"]:
        parts += ["<h2>Discretization of the governing passages</h2>",
                  sec.table(d["discretization"], ["train", "speed_kmh", "bound", "tier", "output", "value", "extrapolated",
                                                  "gci_percent", "note"],
                            ["train", "speed (km/h)", "mass", "tier", "output", "value", "extrapolated", "GCI (%)", "note"],
                            cls="wide")]
    parts += [envelopes_html(d.get("envelopes") or {}), line_categories_html(d.get("line_categories") or {}),
              sec.further_html(d), "<h2>9. Figures</h2>", _figures_html(figures),
              "<div class=\"appendix\"><h2>Appendix A. Checks: configuration keys, why required, clauses, notes</h2>",
              sec.table(sec.check_notes(a), ["check", "key", "why", "clause", "note"],
                        ["check", "key", "required because", "clause", "note"], cls="wide notes"),
              "<h2>Appendix B. Load models: sources</h2>",
              sec.table(sec.load_model_sources(d), ["name", "source", "speed"], ["train", "source", "top speed from"],
                        cls="wide notes"),
              "<h2>Appendix C. Ballast mass bounds</h2>",
              sec.table([dict(bound=k, note=v.get("note")) for k, v in a.bounds.items()], ["bound", "note"],
                        ["mass bound", "what it assumes"], cls="wide notes"),
              "<h2>Appendix D. Axles of the load models</h2><p>Offsets behind the first axle (m), grouped by static axle "
              "load; the mass is the sum of the axle loads over g = 9.81 m/s².</p>" + (
                  sec.table(sec.axle_rows(axles), ["name", "n", "length", "mass", "axles"],
                            ["train", "axles", "first to last axle (m)", "mass (t)", "axle loads and offsets (m)"],
                            cls="wide", numeric=("n", "length", "mass")) if axles else "<p>—</p>"),
              "<h2>Appendix E. Case settings named in the text</h2>" + (
                  sec.table(sec.settings_rows(settings), ["key", "words"], ["key in the case file", "named in the text as"],
                            cls="wide") if settings else "<p>—</p>"), "</div>",
              _case_script(a.identity.get("case_toml", "")), digest_script(_rerun(d))]
    title = f"EN 1991-2 assessment: {a.identity.get('name', '')}"
    return (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>"
            f"<style>{STYLE}{_page_rule(_foot(a))}</style></head><body>{''.join(parts)}</body></html>")


# Whether write_report also writes report.xlsx into the same set (``ttbi assess --xlsx`` sets it
# before the assessment runs; openpyxl needed).


def write_report(a, case, out, figures: bool = True, spreadsheet: bool = False, runs=None) -> List[str]:
    """Write report.json, the CSV tables and report.html into ``out`` as one set
    (``ttbi.files.atomic.write_result_dir``: made in a temporary folder, then moved into place, with
    ``manifest.json`` last; if anything fails, ``out`` keeps the previous report whole). report.json
    is moved last of the report files: its presence means the set is complete; ``spreadsheet``:
    report.xlsx too (``ttbi.assessment.xlsx``). ``runs``: ``result.prepared_runs`` of the rows
    ``a.runs`` was made of, when the caller made it (the same bytes, made beforehand). Returns the
    paths."""
    import pandas as pd

    from ttbi.assessment.display import check_unit
    from ttbi.assessment.engines import engines_html
    if not a.identity.get("case_toml"):
        from ttbi.files.case_toml import case_to_toml
        a.identity["case_toml"] = case_to_toml(case)
    a.identity["report"] = dict(case.report.rows())  # the title block ([report] table, or ttbi assess options)
    if a.identity.get("case_file"):
        a.identity["case_file_abs"] = os.path.abspath(a.identity["case_file"])
    engines = engines_html(a, case)  # (adds its numbers to the check: before report.json and its digest)
    ready = runs is not None and runs[0] is a.runs  # (the prepared records and CSV are a.runs')
    d = a._dict(runs[1] if ready else None)
    figs = []
    if figures:
        figs.append(modes_figure(case, a))
        figs += envelope_figures(a)
        h = history_figure(a, out)
        if h is not None:
            figs.append(h)
    page = html_report(a, figs, engines, sec.axle_lists(case, d), numbers=d).encode("utf-8")

    def write(tmp):
        names = []
        for name, df in (("runs.csv", a.runs), ("interaction.csv", a.interaction)):
            if df is not None:
                text = runs[2] if ready and name == "runs.csv" else df.to_csv(index=False).encode("utf-8")
                atomic_write_bytes(os.path.join(tmp, name), text)
                names.append(name)
        checks = pd.DataFrame([dict(check=k, unit=check_unit(k), **{x: y for x, y in v.items() if x != "unit"})
                               for k, v in d["checks"].items()])
        atomic_write_bytes(os.path.join(tmp, "checks.csv"), checks.to_csv(index=False).encode("utf-8"))
        atomic_write_bytes(os.path.join(tmp, "report.html"), page)
        if spreadsheet:
            from ttbi.assessment.xlsx import workbook_bytes
            atomic_write_bytes(os.path.join(tmp, "report.xlsx"), workbook_bytes(a, case))
            names.append("report.xlsx")
        atomic_write_bytes(os.path.join(tmp, "report.json"), (report_json(d) + "\n").encode("utf-8"))  # (atomic_write_json's bytes)
        return [*names, "checks.csv", "report.html", "report.json"]

    return write_result_dir(out, write)
