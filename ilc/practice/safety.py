"""Safety limits of learning on a machine: what the learner refuses to command.

:class:`SafetyLimits` holds the bounds; :meth:`SafetyLimits.input_violation` and
:meth:`SafetyLimits.error_violation` say which one a proposed input or a
measured error breaks (``None`` when it is within them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ilc._validate import as_array

__all__ = [
    "SafetyLimits",
]


def _bound(value, name):
    if value is None:
        return None
    arr = as_array(value, name, ndim=(0, 1))
    if np.any(arr <= 0):
        raise ValueError(f"{name} must be positive, got {value!r}")
    return float(arr) if arr.ndim == 0 else arr


@dataclass(frozen=True, eq=False)
class SafetyLimits:
    """Limits that a trial-by-trial learner checks before it hands out an input.

    Parameters
    ----------
    amplitude : float or array_like, optional
        Largest ``|u(t)|``, for all inputs or per input ``(nu,)``.
    rate : float or array_like, optional
        Largest ``|u(t) − u(t−1)| / dt`` (input units per second), for all inputs
        or per input.
    change : float or array_like, optional
        Largest change of the input between two trials, ``|u_{k+1}(t) − u_k(t)|``.
    error_growth : float, optional
        Refuse to learn from a trial whose error norm exceeds this factor times
        the smallest error norm of the earlier trials that passed this check
        (``> 1``; e.g. 2 refuses a trial whose error has doubled).

    Examples
    --------
    >>> import numpy as np
    >>> lim = SafetyLimits(amplitude=1.0, change=0.1)
    >>> lim.input_violation(np.array([[0.5, 1.5]]), np.zeros((1, 2)), dt=0.01)
    'amplitude: |u| reaches 1.5 on input 0 at sample 1, the limit is 1'
    >>> lim.input_violation(np.array([[0.05, 0.05]]), np.zeros((1, 2)), dt=0.01) is None
    True
    """

    amplitude: Any = None
    rate: Any = None
    change: Any = None
    error_growth: Any = None

    def __post_init__(self):
        for name in ("amplitude", "rate", "change"):
            object.__setattr__(self, name, _bound(getattr(self, name), name))
        g = self.error_growth
        if g is not None:
            g = float(as_array(g, "error_growth", shape=()))
            if not g > 1:
                raise ValueError(f"error_growth must be a factor > 1, got {g!r}")
            object.__setattr__(self, "error_growth", g)

    def __repr__(self) -> str:
        set_ = [f"{n}={getattr(self, n)!r}" for n in ("amplitude", "rate", "change",
                                                       "error_growth")
                if getattr(self, n) is not None]
        return f"SafetyLimits({', '.join(set_)})"

    def input_violation(self, u, previous, dt: float) -> str | None:
        """Which limit the input ``u`` ``(nu, N)`` breaks after ``previous``, or ``None``.

        ``previous`` is the input of the trial it would follow (``None`` for the
        first trial, which has no change to check).
        """
        checks = [("amplitude", "|u|", self.amplitude, np.abs(u))]
        if self.rate is not None:
            checks.append(("rate", "|Δu/dt|", self.rate, np.abs(np.diff(u, axis=1)) / dt))
        if self.change is not None and previous is not None:
            checks.append(("change", "|u_next − u|", self.change, np.abs(u - previous)))
        for name, what, limit, value in checks:
            if limit is None or value.size == 0:
                continue
            lim = np.broadcast_to(np.reshape(limit, (-1, 1)), (u.shape[0], 1))
            excess = value / lim
            i, t = np.unravel_index(int(np.argmax(excess)), value.shape)
            if excess[i, t] > 1.0:
                at = t + 1 if name == "rate" else t
                return (f"{name}: {what} reaches {value[i, t]:.4g} on input {i} at sample {at}, "
                        f"the limit is {float(lim[i, 0]):.4g}")
        return None

    def error_violation(self, norm: float, smallest: float | None) -> str | None:
        """Whether an error norm grew beyond ``error_growth`` times the ``smallest`` so far."""
        if self.error_growth is None or smallest is None:
            return None
        if not np.isfinite(norm) or norm > self.error_growth * smallest:
            return (f"error growth: the error norm {norm:.4g} exceeds {self.error_growth:g} "
                    f"times the smallest so far, {smallest:.4g}")
        return None
