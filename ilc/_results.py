"""The protocol every result object of the package follows.

A result (a learning run, a certificate, a task's run) is a frozen dataclass
that derives from :class:`Result` and so has

* a **performance sequence** — the one-dimensional array named by its class
  attribute ``performance_name`` (``error_norms`` for a run, the certified bound
  per trial for a certificate, the task's own measure for a task) and exposed as
  :attr:`Result.performance`;
* :meth:`Result.first_below`, the first index of that sequence at or below a
  tolerance;
* ``.plot(ax=None)``, drawing the result's natural figure and returning the
  matplotlib Axes (matplotlib is imported only then);
* a short ``repr`` (a headline and the key numbers, never the arrays) and the same
  numbers as :meth:`Result.to_dict`, as a markdown or HTML table in a notebook;
* :meth:`Result.to_frame` when it holds per-index sequences (one row per trial,
  attempt, movement, throw, gain or sample).

The module sits below ``core`` so that every subpackage may use it.
"""

from __future__ import annotations

import html
import math
from typing import Any, ClassVar

import numpy as np

from ilc._validate import boolean, non_negative

__all__ = [
    "BOUND_TRIALS",
    "RateResult",
    "Result",
    "first_below",
    "geometric_bounds",
]

#: Trials covered by the certified bound sequences ``rate ** k``, ``k = 0 .. BOUND_TRIALS``.
BOUND_TRIALS = 100


def first_below(sequence, tolerance, relative: bool = True) -> int | None:
    """First index ``k`` with ``sequence[k] <= tolerance`` (times ``sequence[0]`` if relative).

    Parameters
    ----------
    sequence : array_like
        A non-negative performance sequence (error norms, bounds, ...).
    tolerance : float
        Non-negative threshold.
    relative : bool, default True
        Compare ``sequence[k] / sequence[0]`` with ``tolerance``.  When
        ``sequence[0] = 0`` the first entry already has no error, and the answer is
        0 for every tolerance.

    Returns
    -------
    int or None
        The index, or ``None`` if no entry gets there (a NaN entry never does).

    Raises
    ------
    ValueError
        If ``tolerance`` is not a finite non-negative number (0 asks for an exact zero).
    TypeError
        If ``relative`` is not a bool.

    Examples
    --------
    >>> first_below([2.0, 1.0, 0.5, 0.25], 0.3)
    2
    >>> first_below([2.0, 1.0, 0.5, 0.25], 0.3, relative=False)
    3
    >>> first_below([0.0, 1.0], 1e-9)
    0
    """
    tol = non_negative(tolerance, "tolerance")
    relative = boolean(relative, "relative")
    seq = np.asarray(sequence, dtype=float).ravel()
    if seq.size == 0:
        return None
    if relative:
        if seq[0] == 0:
            return 0
        seq = seq / seq[0]
    hit = np.flatnonzero(seq <= tol)
    return int(hit[0]) if hit.size else None


def geometric_bounds(rate, factor: float = 1.0, trials: int = BOUND_TRIALS) -> np.ndarray:
    """``min(factor, rate ** k)`` for ``k = 0 .. trials`` (``inf`` for a NaN or missing rate).

    The certified bound per trial of a contraction by ``rate`` whose powers are
    also bounded by ``factor`` (a transient-growth bound).
    """
    k = np.arange(trials + 1, dtype=float)
    if rate is None or not np.isfinite(rate):
        return np.full(trials + 1, np.inf)
    with np.errstate(over="ignore"):
        powers = float(rate) ** k
    return np.minimum(powers, factor) if np.isfinite(factor) else powers


def _text(value) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, complex | np.complexfloating):
        return f"{value.real:.4g}{value.imag:+.4g}j"
    if isinstance(value, float | np.floating):
        return "inf" if math.isinf(value) else f"{value:.4g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_text(v) for v in value) + ")"
    return str(value)


class Result:
    """Base of every result object (see the module text).

    A subclass sets ``performance_name`` (the attribute holding its performance
    sequence), ``index_name`` (what one entry of it is: ``"trial"``, ``"attempt"``,
    ...), ``frame_columns`` (the per-index sequences of :meth:`to_frame`), and
    defines ``_headline()`` (one line: verdict or what the result is) and
    ``_numbers()`` (the key numbers, a dict of scalars or short tuples).
    """

    performance_name: ClassVar[str] = "error_norms"
    index_name: ClassVar[str] = "trial"
    frame_columns: ClassVar[tuple[str, ...]] = ()
    #: Whether the repr's head counts the performance sequence (False for the
    #: fixed-length certified bounds).
    count_in_repr: ClassVar[bool] = True

    @property
    def performance(self) -> np.ndarray:
        """The performance sequence (the attribute named by ``performance_name``)."""
        return np.asarray(getattr(self, self.performance_name), dtype=float).ravel()

    def first_below(self, tolerance: float, relative: bool = True) -> int | None:
        """First index of the performance sequence at or below ``tolerance``.

        ``relative=True`` compares with ``tolerance`` times the first entry (``e₀``);
        if ``e₀ = 0`` the answer is 0.  See :func:`ilc._results.first_below`.

        Returns
        -------
        int or None
            The first index (a trial, attempt, movement, ... counted from 0), or
            ``None`` if no entry gets there.
        """
        return first_below(self.performance, tolerance, relative)

    # -- the summary ---------------------------------------------------------------

    def _headline(self) -> str:
        return ""

    def _numbers(self) -> dict[str, Any]:
        return {}

    def to_dict(self) -> dict[str, Any]:
        """The key numbers (scalars and short tuples) of the result."""
        return dict(self._numbers())

    def to_frame(self):
        """The per-index sequences as a :class:`pandas.DataFrame` (one row per index).

        Raises
        ------
        TypeError
            If the result has no per-index sequences.
        """
        import pandas as pd

        if not self.frame_columns:
            raise TypeError(f"{type(self).__name__} has no per-{self.index_name} table")
        cols = {}
        for name in self.frame_columns:
            value = getattr(self, name)
            if value is not None:
                cols[name] = np.asarray(value).ravel() if np.ndim(value) <= 1 else list(value)
        frame = pd.DataFrame(cols)
        frame.index.name = self.index_name
        return frame

    def __repr__(self) -> str:
        head = type(self).__name__
        if self.count_in_repr:
            n = self.performance.size
            plural = (self.index_name[:-1] + "ies" if self.index_name.endswith("y")
                      else self.index_name + "s")
            head += f"({n} {self.index_name if n == 1 else plural})"
        line = self._headline()
        lines = [f"{head}: {line}" if line else head]
        numbers = self.to_dict()
        width = max((len(k) for k in numbers), default=0)
        lines += [f"  {k:<{width}}  {_text(v)}" for k, v in numbers.items()]
        return "\n".join(lines)

    def _repr_markdown_(self) -> str:
        rows = [f"**{type(self).__name__}** {self._headline()}".rstrip(), "",
                "| | |", "|---|---|"]
        rows += [f"| {k} | {_text(v)} |" for k, v in self.to_dict().items()]
        return "\n".join(rows)

    def _repr_html_(self) -> str:
        cells = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                        f"<td>{html.escape(_text(v))}</td></tr>"
                        for k, v in self.to_dict().items())
        title = html.escape(f"{type(self).__name__} {self._headline()}".rstrip())
        return f"<p><b>{title}</b></p><table>{cells}</table>"


class RateResult(Result):
    """A result summed up by one per-trial rate: its sequence is ``rate ** k``.

    A subclass names the attribute holding the rate in ``rate_name``;
    :attr:`error_bounds` is then ``rate ** k`` for ``k = 0 ..`` :data:`BOUND_TRIALS`.
    """

    rate_name: ClassVar[str]
    performance_name = "error_bounds"
    count_in_repr = False

    @property
    def error_bounds(self) -> np.ndarray:
        """``rate ** k`` for ``k = 0 .. 100`` (the rate named by ``rate_name``)."""
        return geometric_bounds(getattr(self, self.rate_name))
