"""How a case shows itself (``Case.__repr__``, ``_repr_html_``, ``differences_from_seed``): its
fields flattened to dotted keys, and each value in a few characters."""
from __future__ import annotations

from typing import Any, Dict


def flat(d, prefix: str = "") -> Dict[str, Any]:
    """Nested tables as {dotted key: value}; lists of tables (vehicles, shapes) as key[i].field."""
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flat(v, key + "."))
        elif isinstance(v, list) and not v:
            continue  # an empty list is the default wherever lists appear
        elif isinstance(v, list) and all(isinstance(x, dict) for x in v):
            for i, x in enumerate(v):
                out.update(flat(x, f"{key}[{i}]."))
        else:
            out[key] = v
    return out


def short(v) -> str:
    if v is None:
        return "(not set)"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list):
        s = "[" + ", ".join(short(x) for x in v[:6]) + (", ..." if len(v) > 6 else "") + "]"
        return s if len(v) <= 6 else s[:-1] + f" ({len(v)} values)]"
    return repr(v)
