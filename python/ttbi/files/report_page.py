"""The machine-readable parts of an assessment's ``report.html``: the embedded case and the
digest that ties it to the printed results, written by ``ttbi.assessment.report`` and read by
``ttbi.load_case`` (and through it by the web front end's upload).

The digest (``report.json["digest"]`` and the page's ``<script type="application/json"
id="ttbi-digest">``) is defined here, once:

* ``case_sha256``: sha256 of the embedded case, the TOML text as UTF-8 bytes, exactly as the page
  holds it (after the base64 decoding, where the page stores it base64). That text is
  ``ttbi.case_to_toml`` of the assessed case: every field resolved, so it is the case that was
  assessed, not a file it came from (a samples file named by ``irregularity.file`` is named, its
  content not hashed).
* ``results_sha256``: sha256 of the canonical JSON of ``report.json`` without its ``identity``
  (name, date, version, file names: who and when, not what) and ``digest`` entries, and without
  the per-run wall times and store names (``VOLATILE``): ``json.dumps(obj, sort_keys=True,
  separators=(",", ":"), ensure_ascii=False, allow_nan=False)`` as UTF-8. Floats are written by
  ``repr`` (shortest round-trip), so the hash follows every bit of every number.

The page is read in one linear pass (``str.find``/``str.count``): a page with any number of
unclosed tags costs its length. A page with two embedded cases, a damaged one (bad base64,
not UTF-8) or one whose sha256 is not its digest's is refused with a ``CaseError`` naming the file.
A digest is integrity, not a signature: whoever edits the case can recompute it.
"""
from __future__ import annotations

import base64
import binascii
import hashlib
import json
import math
from typing import Optional, Tuple

from ttbi.errors import CaseError

CASE_SCRIPT_ID = "ttbi-case"
DIGEST_SCRIPT_ID = "ttbi-digest"
CASE_OPEN = f'<script type="application/toml" id="{CASE_SCRIPT_ID}"'
DIGEST_OPEN = f'<script type="application/json" id="{DIGEST_SCRIPT_ID}">'
CLOSE = "</script>"
# Entries of report.json that say who and when (not what was computed), left out of results_sha256.
NOT_RESULTS = ("identity", "digest")
# Per-run fields that change from one run of the same assessment to the next.
VOLATILE = ("wall_time_s", "store", "started_utc", "finished_utc")


def case_sha256(toml_text: str) -> str:
    """The digest of an embedded case: sha256 of its TOML text as UTF-8."""
    return hashlib.sha256(toml_text.encode("utf-8")).hexdigest()


_SCALARS = (str, int, float, bool, type(None))


def _strip(v):
    if isinstance(v, dict):
        return {k: _strip(x) for k, x in v.items() if k not in VOLATILE}
    if isinstance(v, list):
        return [_strip_flat(x) if type(x) is dict else _strip(x) for x in v]
    return v


def _strip_flat(row: dict) -> dict:
    """``_strip`` of a dict, at once where its values are all scalars (a table's row: the runs)."""
    if all(type(x) in _SCALARS for x in row.values()):
        return {k: x for k, x in row.items() if k not in VOLATILE}
    return {k: _strip(x) for k, x in row.items() if k not in VOLATILE}


def _canonical_text(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def canonical_results(report: dict) -> bytes:
    """The bytes ``results_sha256`` hashes (see the module docstring). A top-level value that is
    ``Encoded`` gives its own canonical text (the same bytes)."""
    kept = {k: v for k, v in report.items() if k not in NOT_RESULTS and k not in VOLATILE}
    body = {k: v if isinstance(v, Encoded) and v.canonical is not None else _strip(v) for k, v in kept.items()}
    return _spliced(body, _canonical_text, lambda e: e.canonical, lambda: _canonical_text(_strip(kept))).encode("utf-8")


def report_json(report: dict) -> str:
    """report.json's text, ``json.dumps(report, indent=2)``; a top-level value that is
    ``Encoded`` gives its own text (the same characters)."""
    return _spliced(report, lambda o: json.dumps(o, indent=2), lambda e: e.indented, lambda: json.dumps(report, indent=2))


class Encoded(list):
    """Records (a list) with their JSON made once, beforehand (``encoded``: the assessment makes
    its runs' while the FE passages step): ``indented``, the text ``json.dumps(…, indent=2)``
    gives the list as the value of a top-level key, and ``canonical``, the text the digest hashes
    (``_strip``ped, with ``canonical_results``' options); None where not made. ``report_json``
    and ``canonical_results`` put them in the place of the list: the same bytes as encoding the
    whole (a list subclass: any other writer sees the list)."""
    indented: Optional[str] = None
    canonical: Optional[str] = None


def encoded(records: list) -> Encoded:
    """``records`` as ``Encoded``, both its texts made (its canonical text None where it holds a
    non-finite number: ``canonical_results`` then encodes the whole and raises as it would)."""
    e = Encoded(records)
    e.indented = _indented_records(e)
    try:
        e.canonical = _canonical_text(_strip(list(e)))
    except ValueError:
        e.canonical = None
    return e


def _scalar_text(v) -> Optional[str]:
    """A scalar as ``json.dumps`` writes it (its encoder's tests, in its order), else None."""
    if isinstance(v, str):
        return json.encoder.encode_basestring_ascii(v)
    if v is None:
        return "null"
    if v is True:
        return "true"
    if v is False:
        return "false"
    if isinstance(v, int):
        return int.__repr__(v)
    if isinstance(v, float):
        return float.__repr__(v) if v == v and v not in (math.inf, -math.inf) else \
            ("NaN" if v != v else "Infinity" if v > 0 else "-Infinity")
    return None


def _indented_records(records: list) -> str:
    """``json.dumps(records, indent=2)`` as the value of a top-level key (every line after the
    first 2 spaces further in), written row by row for a list of flat dicts: the same
    characters (tests/test_report_json_encoded.py); a row or value of another shape is given to
    ``json.dumps`` itself."""
    if not records:
        return "[]"
    keys: dict = {}
    items = []
    frepr, enc = float.__repr__, json.encoder.encode_basestring_ascii
    for row in records:
        if type(row) is not dict or not row or not all(type(k) is str for k in row):
            items.append(json.dumps(row, indent=2).replace("\n", "\n    "))  # (no raw newline in a JSON string)
            continue
        parts = []
        for k, v in row.items():
            t = type(v)  # (the common exact types first, finite floats, then _scalar_text's order)
            if t is float and v - v == 0.0:
                text = frepr(v)
            elif v is None:
                text = "null"
            elif t is str:
                text = enc(v)
            else:
                other = _scalar_text(v)
                text = json.dumps(v, indent=2).replace("\n", "\n      ") if other is None else other
            kt = keys.get(k)
            if kt is None:
                kt = keys[k] = json.encoder.encode_basestring_ascii(k) + ": "
            parts.append(kt + text)
        items.append("{\n      " + ",\n      ".join(parts) + "\n    }")
    return "[\n    " + ",\n    ".join(items) + "\n  ]"


def _spliced(obj: dict, dump, text_of, whole) -> str:
    """``dump(obj)`` with each top-level ``Encoded`` value's ``text_of`` in its place: the value
    is dumped as a marker string, which is then replaced by the text; ``whole()`` (the dump
    without any of this) where a marker is not found exactly once or is in a text."""
    marks, shallow = {}, dict(obj)
    for k, v in obj.items():
        text = text_of(v) if isinstance(v, Encoded) else None
        if text is not None:
            shallow[k] = f"\ue000ttbi-encoded:{k}\ue000"
            marks[dump(shallow[k])] = text
    if not marks:
        return dump(obj)
    out = dump(shallow)
    if any(out.count(m) != 1 or any(m in t for t in marks.values()) for m in marks):
        return whole()  # (a marker among the values themselves: never in practice)
    for m, text in marks.items():
        out = out.replace(m, text)
    return out


def results_sha256(report: dict) -> str:
    return hashlib.sha256(canonical_results(report)).hexdigest()


def needs_base64(toml_text: str) -> bool:
    """Whether a case text must be stored base64: it could end the script element, or it holds
    an opening tag that a reader would count as a second case or digest."""
    low = toml_text.lower()
    return "</" in low or "<script" in low


def case_script(toml_text: str) -> str:
    """The element that holds the case in the page: raw TOML (a script's text is not
    entity-decoded), base64 where ``needs_base64``."""
    if needs_base64(toml_text):
        return (f'{CASE_OPEN} data-encoding="base64">'
                f"{base64.b64encode(toml_text.encode('utf-8')).decode('ascii')}{CLOSE}")
    return f"{CASE_OPEN}>\n{toml_text}{CLOSE}"


def digest_script(digest: dict) -> str:
    """The page's copy of ``report.json["digest"]`` (and what ``ttbi assess --verify`` reruns)."""
    text = json.dumps(digest, sort_keys=True, ensure_ascii=True).replace("<", "\\u003c")
    return f"{DIGEST_OPEN}{text}{CLOSE}"


def _one(text: str, opening: str, what: str, where: str) -> Optional[Tuple[str, str]]:
    """(the opening tag's attributes after ``opening``, the element's text) of the single element
    starting with ``opening``; None if there is none. Linear: one count, two finds."""
    n = text.count(opening)
    if n == 0:
        return None
    if n > 1:
        raise CaseError(f"{where}: holds {n} {what} elements ({opening}…>), a report holds one; the page was put "
                        "together from more than one report or edited: refused (which one was assessed cannot be told)")
    start = text.find(opening)
    head_end = text.find(">", start + len(opening))
    if head_end < 0:
        raise CaseError(f"{where}: the {what} element is not closed (no '>' after {opening})")
    end = text.find(CLOSE, head_end + 1)
    if end < 0:
        raise CaseError(f"{where}: the {what} element has no {CLOSE}: the page is cut short or damaged")
    return text[start + len(opening): head_end], text[head_end + 1: end]


def read_report_page(path) -> Tuple[str, Optional[dict]]:
    """(the embedded case's TOML text, the page's digest or None for a page written before
    digests) of an assessment report. Raises ``CaseError`` naming ``path`` for a page that is not
    UTF-8, has no case, two cases or two digests, a damaged case (base64, UTF-8) or digest (JSON),
    or a case whose sha256 differs from its digest's ``case_sha256`` (edited after it was written)."""
    where = f"report {path!r}"
    try:
        with open(path, "rb") as fh:
            text = fh.read().decode("utf-8")
    except FileNotFoundError:
        raise CaseError(f"case file {path!r} not found") from None
    except IsADirectoryError:
        raise CaseError(f"case file {path!r} is a directory") from None
    except UnicodeDecodeError as e:
        raise CaseError(f"case file {path!r} is not UTF-8 text: {e}") from None
    got = _one(text, CASE_OPEN, "embedded case", where)
    if got is None:
        raise CaseError(f"case file {path!r} is an HTML page without an embedded case (<script type=\"application/toml\" "
                        f"id=\"{CASE_SCRIPT_ID}\">, as ttbi assess writes into report.html)")
    attrs, body = got
    if 'data-encoding="base64"' in attrs:
        try:
            toml_text = base64.b64decode(body.strip(), validate=True).decode("utf-8")
        except (binascii.Error, ValueError) as e:
            if isinstance(e, UnicodeDecodeError):
                raise CaseError(f"{where}: the embedded case decodes from base64 to bytes that are not UTF-8 text ({e}): "
                                "the page is damaged") from None
            raise CaseError(f"{where}: the embedded case is not valid base64 ({e}): the page is damaged") from None
    elif attrs.strip():
        raise CaseError(f"{where}: the embedded case element has unknown attributes {attrs.strip()!r}")
    else:
        toml_text = body[1:] if body.startswith("\n") else body
    dg = _one(text, DIGEST_OPEN[:-1], "digest", where)
    digest = None
    if dg is None:
        import warnings
        warnings.warn(f"{where} has no digest (written before ttbi reports carried one, or the digest was removed): "
                      "its embedded case is read unverified", UserWarning, stacklevel=4)
    if dg is not None:
        try:
            digest = json.loads(dg[1])
        except ValueError as e:
            raise CaseError(f"{where}: the digest element is not valid JSON ({e}): the page is damaged") from None
        want = digest.get("case_sha256") if isinstance(digest, dict) else None
        if not isinstance(want, str):
            raise CaseError(f"{where}: the digest element has no case_sha256: the page is damaged")
        have = case_sha256(toml_text)
        if have != want:
            raise CaseError(f"{where}: the embedded case was changed after the report was written: its sha256 is {have}, "
                            f"the report's digest says {want}; the printed results are not those of this case (refused; "
                            "run ttbi assess on the case to get its own report)")
    return toml_text, digest
