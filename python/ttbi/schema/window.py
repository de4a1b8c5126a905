"""``solver.window`` given as its margins, for checking: a table ``{ahead_m, behind_m}`` instead of
"auto" or "off" (a case file: ``[solver.window]`` with ``ahead_m = 60.0`` and ``behind_m = 40.0``).

The run then steps the moving window (rust/fe/stepper/window, docs/model.md) with these margins:
a block enters it once it starts less than ``ahead_m`` beyond the far end of the deck the front
axle is on, and leaves it into the reduced tail once it ends ``behind_m`` behind the rear axle. The
window's other rules hold (no ``output.full_field``, a layout whose decks are each one range of
the DOF numbering; otherwise the full model, and ``attrs["window"]["note"]`` says why), but not
"auto"'s tests of whether it pays and of the spans' length: the margins ask for the window. Each
margin is a finite number of metres, at least the core's least margin
(``ttbi._core.WINDOW_MIN_MARGIN_M``: the wheels' unit-load columns reach a few metres).
"""
from __future__ import annotations

from dataclasses import dataclass

from ttbi.errors import CaseError
from ttbi.schema.validation import check_fields, checked, normalise_fields


@dataclass(frozen=True)
class WindowMargins:
    """The moving window's margins (m): ``ahead_m`` beyond the far end of the deck under the front
    axle, ``behind_m`` behind the rear axle."""
    ahead_m: float = checked(rule="number")
    behind_m: float = checked(rule="number")

    def __post_init__(self):
        normalise_fields(self)

    def validate(self, path: str = "solver.window") -> None:
        from ttbi import _core
        check_fields(self, path)
        least = float(_core.WINDOW_MIN_MARGIN_M)
        for name in ("ahead_m", "behind_m"):
            v = getattr(self, name)
            if v < least:
                raise CaseError(f"{path}.{name} = {v}: must be at least {least:g} m (the moving window's least margin; "
                                f"finite, in metres), or give solver.window = \"auto\"")

    def core_margins(self) -> tuple:
        """(ahead_m, behind_m) as the core's ``window_margins``."""
        return float(self.ahead_m), float(self.behind_m)
