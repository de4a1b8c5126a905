"""report.json and its digest from records encoded beforehand (``report_page.Encoded``, the
assessment's runs, encoded while the FE passages step): the same bytes as encoding the whole,
checked against the standard library's own ``json.dumps`` of the plain document (the reference
shares no code with the splicing), for any records (hypothesis: quotes, backslashes, newlines,
non-ASCII, non-finite numbers, nested lists, the marker itself)."""
from __future__ import annotations

import json
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from ttbi.files.report_page import VOLATILE, Encoded, canonical_results, encoded, report_json

_scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
                     st.text(max_size=12), st.just("\ue000ttbi-encoded:runs\ue000"))
_values = st.one_of(_scalars, st.lists(_scalars, max_size=3))
_keys = st.one_of(st.sampled_from(["speed_kmh", "store", "wall_time_s", "note", "a\"b", "é"]), st.text(max_size=6))
_records = st.lists(st.dictionaries(_keys, _values, max_size=6), max_size=6)


def _strip(v):
    if isinstance(v, dict):
        return {k: _strip(x) for k, x in v.items() if k not in VOLATILE}
    if isinstance(v, list):
        return [_strip(x) for x in v]
    return v


def _reference_canonical(doc):
    """The digest's bytes as the module docstring defines them, written out here."""
    body = _strip({k: v for k, v in doc.items() if k not in ("identity", "digest")})
    return json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode("utf-8")


def _finite(v):
    if isinstance(v, float):
        return math.isfinite(v)
    if isinstance(v, list):
        return all(_finite(x) for x in v)
    if isinstance(v, dict):
        return all(_finite(x) for x in v.values())
    return True


@settings(max_examples=300, deadline=None)
@given(runs=_records, other=_records, note=_scalars)
def test_encoded_records_give_the_bytes_of_the_whole(runs, other, note):
    plain = dict(checks={"x": {"value": 1.5, "note": note}}, runs=[dict(r) for r in runs], interaction_runs=other,
                 identity={"date_utc": "now"})
    doc = dict(plain, runs=encoded([dict(r) for r in runs]))
    assert isinstance(doc["runs"], Encoded) and doc["runs"] == plain["runs"]
    assert report_json(doc) == json.dumps(plain, indent=2)
    if _finite(_strip(plain)):  # (what the digest hashes: the volatile fields left out)
        assert canonical_results(doc) == _reference_canonical(plain)
    else:  # a non-finite number is refused by the digest, encoded beforehand or not
        for d in (doc, plain):
            try:
                canonical_results(d)
            except ValueError:
                continue
            raise AssertionError("a non-finite number was hashed")


def test_an_encoded_list_without_its_texts_is_encoded_as_any_list():
    doc = dict(runs=Encoded([{"v": 1.0}]), other=[1, 2])
    plain = dict(runs=[{"v": 1.0}], other=[1, 2])
    assert report_json(doc) == json.dumps(plain, indent=2)
    assert canonical_results(doc) == _reference_canonical(plain)


def test_the_seed_report_json_is_the_whole_documents_encoding(tmp_path):
    """The seed's assessment at 250 km/h: report.json as written is json.dumps(indent=2) of its
    own content, and its digest the canonical bytes of that content."""
    import hashlib

    import ttbi
    ttbi.assess(ttbi.Case(), 250.0, figures=False, interaction=False, out=str(tmp_path))
    text = (tmp_path / "report.json").read_text(encoding="utf-8")
    d = json.loads(text)
    assert text == json.dumps(d, indent=2) + "\n"
    assert d["digest"]["results_sha256"] == hashlib.sha256(_reference_canonical(d)).hexdigest()
