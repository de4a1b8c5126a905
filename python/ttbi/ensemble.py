"""Many passages at once: ``simulate_many(cases)`` returns one ``Result`` per case, in order.

Placeholder implementation: the cases run one by one through ``simulate``. The lockstep
ensemble stepper (cases sharing one factored effective matrix advance together) replaces it."""
from __future__ import annotations

from typing import Callable, List, Optional, Sequence

from .model import Case
from .result import Result
from .simulate import simulate


def simulate_many(cases: Sequence[Case], *, progress: Optional[Callable[[int, int], None]] = None) -> List[Result]:
    """Run every case; the i-th ``Result`` equals ``simulate(cases[i])``."""
    return [simulate(c, progress=progress) for c in cases]
