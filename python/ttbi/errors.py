"""Exception types of ttbi. The core raises these itself (rust/python.rs imports them), so an
error's type never depends on its message text."""


class CaseError(ValueError):
    """A case field has a value outside what is allowed; the message names the field, the value
    and what is allowed. Raised before any computation."""


class DivergenceError(RuntimeError):
    """A run diverged (non-finite state, contact Newton failure); the message names the time, the
    step, the wheelset and the likely cause."""


class FactorizationError(RuntimeError):
    """A matrix that must be positive definite is not (e.g. a deck that is not supported)."""
