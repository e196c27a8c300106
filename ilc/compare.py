"""Operator comparison tables: certificates and simulations side by side."""

from __future__ import annotations

import math

import numpy as np

from .bounds import convergence
from .simulate import simulate

__all__ = ["certificate_table", "to_markdown"]

_COLUMNS = (
    ("law", "law"),
    ("verdict", "verdict"),
    ("spectral_radius", "ρ(T)"),
    ("monotone_bound", "‖T‖₂"),
    ("frequency_bound", "sup σ(T(e^jω))"),
    ("transient_growth", "transient growth"),
    ("final_error", "‖e_K‖/‖e_0‖"),
)


def certificate_table(G, laws: dict, reference, *, trials: int = 20) -> list[dict]:
    """One row per law: its :func:`~ilc.convergence` certificate and a simulated run.

    Parameters
    ----------
    G : LiftedSystem
        The true plant.
    laws : dict of str to Law
        The laws to compare, by row label.
    reference : array_like
        The reference on the output window.
    trials : int, default 20
        Learning updates simulated per law.

    Returns
    -------
    list of dict
        Keys ``law``, the entries of :meth:`ConvergenceReport.as_dict`,
        ``final_error`` (``‖e_K‖ / ‖e_0‖`` of the run) and ``diverged``.
    """
    rows = []
    for name, law in laws.items():
        rep = convergence(G, law, reference)
        import warnings

        from .signals import DivergenceWarning

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DivergenceWarning)
            res = simulate(G, law, reference, trials)
        final = res.error_norms[-1] / res.error_norms[0] if not res.diverged else math.inf
        rows.append({"law": name, **rep.as_dict(), "final_error": float(final),
                     "diverged": res.diverged})
    return rows


def _fmt(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, str):
        return v
    if isinstance(v, float | np.floating):
        if math.isinf(v):
            return "∞"
        return f"{v:.3g}"
    return str(v)


def to_markdown(rows: list[dict], columns=_COLUMNS) -> str:
    """Render rows of :func:`certificate_table` as a markdown table."""
    head = "| " + " | ".join(title for _, title in columns) + " |"
    rule = "|" + "|".join("---" for _ in columns) + "|"
    body = ["| " + " | ".join(_fmt(r.get(key)) for key, _ in columns) + " |" for r in rows]
    return "\n".join([head, rule, *body])
