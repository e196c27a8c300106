"""Tables as markdown, printed alike on every machine.

:func:`to_markdown` renders a table (a :class:`pandas.DataFrame`, or a
:class:`~ilc.reporting.comparison.Comparison`) with the column titles of
:data:`TITLES` and the glossary line of :data:`GLOSSARY` under it.  Numbers have
three significant digits; a spectral radius has no digit below its certificate's
tolerance (:func:`format_known`): the digits beyond it differ from one CPU or BLAS
to the next, and a stored table must not depend on them.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "GLOSSARY",
    "TITLES",
    "format_known",
    "format_value",
    "glossary",
    "to_markdown",
]


def format_known(value: float, tolerance: float | None = None, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits, none of them below ``tolerance``.

    A quantity known only to ``± tolerance`` (an ill-conditioned spectral radius)
    is printed with the digits that are known, after ``≈``; a value within its
    tolerance of zero as ``≈0`` (a tolerance below 1e-6) or ``unknown
    (ill-conditioned)``: the digits beyond the tolerance differ from one CPU or
    BLAS to the next, and a stored table must not depend on them.

    Examples
    --------
    >>> format_known(0.76175, 1e-12), format_known(0.76175, 0.004), format_known(0.76, 1e4)
    ('0.762', '≈0.76', 'unknown (ill-conditioned)')
    >>> format_known(2.5e-16, 4.4e-15), format_known(0.0, 4.4e-15)
    ('≈0', '≈0')

    An exact zero is no exception: where one machine's round-off gives 0, another's
    gives 1e-17.
    """
    v = float(value)
    if tolerance is None or not math.isfinite(v) or not tolerance > 0:
        return f"{v:.{digits}g}"
    if not tolerance < abs(v):  # the value is within its tolerance of 0
        return "≈0" if tolerance < 1e-6 else "unknown (ill-conditioned)"
    # the last digit printed is the one whose half-unit still exceeds the tolerance
    known = math.floor(math.log10(abs(v)) - math.log10(2 * tolerance)) + 1
    if known >= digits:
        return f"{v:.{digits}g}"
    return f"≈{v:.{max(known, 1)}g}"


def format_value(v) -> str:
    """One table cell: 3 significant digits, ``–`` for a missing value, ``∞``, yes/no.

    Examples
    --------
    >>> [format_value(v) for v in (0.123456, None, float("inf"), True, 3, "monotone")]
    ['0.123', '–', '∞', 'yes', '3', 'monotone']
    """
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "no"
    if isinstance(v, str):
        return v
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        if math.isinf(v):
            return "∞"
        return f"{v:.3g}"
    return str(v)


#: Column titles of :func:`to_markdown`.
TITLES = {
    "verdict": "verdict",
    "spectral_radius": "ρ(T)",
    "monotone_bound": "‖T‖₂",
    "error_monotone_bound": "‖E‖₂",
    "frequency_bound": "sup σ(T(e^jω))",
    "transient_growth": "max‖E^k‖",
    "trials_to_tolerance": "trials to tol.",
    "final_error": "final ‖e‖/‖e₀‖",
    "worst_error": "worst ‖e‖/‖e₀‖",
    "noise_gain": "noise gain",
    "growing": "growing",
    "diverged": "diverged",
    "gain_rule": "gain rule",
}


#: What each column of a comparison table means: the glossary line under a table.
GLOSSARY = {
    "verdict": "verdict of `ilc.convergence` (monotone: the error norm never rises, or, where "
               "E = G T G⁻¹ cannot be formed, the input error never rises and the error "
               "converges; asymptotic "
               "with transient growth: it converges after growing; marginal: ρ = 1 within the "
               "stated tolerance; divergent; not certified: a bound could not be computed)",
    "spectral_radius": "ρ(T): spectral radius of the input iteration T = A_u − B_e G "
                       "(< 1: converges; printed to the digits its certificate knows: ≈ "
                       "fewer, unknown when ill-conditioned)",
    "monotone_bound": "‖T‖₂: the input error shrinks every trial when below 1",
    "error_monotone_bound": "‖E‖₂: 2-norm of the error iteration E (the tracking error "
                            "shrinks every trial when below 1)",
    "frequency_bound": "sup σ(T(e^jω)): the frequency-domain bound, monotone for every trial "
                       "length when below 1",
    "transient_growth": "max‖E^k‖: the most the error can grow before it converges",
    "trials_to_tolerance": "trials to tol.: simulated trials until ‖e_k‖/‖e₀‖ ≤ 1e-3 "
                           "(– if not within the run)",
    "final_error": "final and worst ‖e‖/‖e₀‖: relative error norm after the last trial and "
                   "its largest value",
    "noise_gain": "noise gain: RMS of the noise-driven part of the converged error over the "
                  "measurement noise's standard deviation",
    "gain_rule": "gain rule: how the Arimoto gain was chosen",
}


def glossary(columns) -> str:
    """The glossary line of a table with these columns (those :data:`GLOSSARY` knows)."""
    parts = [GLOSSARY[c] for c in columns if c in GLOSSARY]
    return "" if not parts else "*Columns*: " + "; ".join(parts) + "."


def to_markdown(table, columns=None, *, accuracy: dict | None = None) -> str:
    """Render a table as markdown (no extra dependency).

    Parameters
    ----------
    table : pandas.DataFrame or Comparison
        Any frame, or the result of :func:`ilc.compare` (rendered with its own
        certificates' accuracy).
    columns : sequence of str, optional
        The columns to show, in order; all by default.
    accuracy : dict of str to float, optional
        Row label -> how well its spectral radius is known (its certificate's
        tolerance): no digit of ``spectral_radius`` below it is printed.

    Returns
    -------
    str
        The table, then its glossary line. Numbers have 3 significant digits; a
        spectral radius has no digit below its certificate's tolerance
        (:func:`format_known`), so that the table is the same on every machine.

    Examples
    --------
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"spectral_radius": [0.76175]}, index=pd.Index(["P"], name="law"))
    >>> print(to_markdown(frame, accuracy={"P": 0.004}).splitlines()[2])
    | P | ≈0.76 |
    """
    if not hasattr(table, "iterrows"):  # a Comparison
        accuracy = {**table.spectral_radius_tolerances, **(accuracy or {})}
        table = table.to_frame()
    accuracy = accuracy or {}
    cols = list(table.columns if columns is None else columns)
    head = [table.index.name or ""] + [TITLES.get(c, c) for c in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]

    def cell(name, column, v):
        if column == "spectral_radius" and isinstance(v, float | np.floating) \
                and math.isfinite(v) and accuracy.get(name) is not None:
            return format_known(v, accuracy[name])  # no digit the certificate does not know
        return format_value(v)

    for name, row in table.iterrows():
        lines.append("| " + " | ".join([str(name)] + [cell(name, c, row[c]) for c in cols])
                     + " |")
    note = glossary(cols)
    return "\n".join(lines) + ("\n\n" + note if note else "")
