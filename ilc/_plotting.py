"""Plotting helpers shared by every result's ``.plot()``.

matplotlib is imported only when a figure is drawn.  Every subpackage may use
these (the module sits below ``core``); the report's composite figures live in
:mod:`ilc.reporting.figures`.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "axes_or_new",
    "plot_eigenvalue_points",
    "plot_error_norms",
    "plot_sequence",
]


def axes_or_new(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6, 3.5))
    return ax


def plot_sequence(values, ax=None, *, x=None, xlabel="trial", ylabel="error norm", label=None,
                  log=True, **kwargs):
    """One sequence against its index (or ``x``), on a log scale by default.

    Zeros are drawn at the smallest positive float so that a log axis shows them.

    Returns
    -------
    matplotlib.axes.Axes
    """
    values = np.asarray(values, dtype=float).ravel()
    x = np.arange(len(values)) if x is None else np.asarray(x, dtype=float).ravel()
    ax = axes_or_new(ax)
    style = {"marker": "o", "ms": 3, **kwargs}
    if log:
        ax.semilogy(x, np.maximum(values, np.finfo(float).tiny), label=label, **style)
    else:
        ax.plot(x, values, label=label, **style)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3)
    if label is not None:
        ax.legend()
    return ax


def plot_eigenvalue_points(eigenvalues, ax=None, *, label=None, **kwargs):
    """Eigenvalues in the complex plane with the unit circle (the stability boundary).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ev = np.asarray(eigenvalues, dtype=complex).ravel()
    ax = axes_or_new(ax)
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(np.cos(t), np.sin(t), color="0.6", lw=0.8)
    ax.plot(ev.real, ev.imag, "o", label=label, **kwargs)
    ax.set_aspect("equal")
    ax.set_xlabel("real")
    ax.set_ylabel("imaginary")
    ax.grid(True, alpha=0.3)
    if label is not None:
        ax.legend()
    return ax


def plot_error_norms(result, ax=None, *, label=None, relative=False, **kwargs):
    """Error norm per trial on a log scale.

    Parameters
    ----------
    result : ILCResult or array_like
        A run, or a sequence of error norms.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; new ones by default.
    label : str, optional
        Legend label.
    relative : bool, default False
        Divide by the first trial's error norm.
    **kwargs
        Passed to :meth:`~matplotlib.axes.Axes.semilogy`.

    Returns
    -------
    matplotlib.axes.Axes
    """
    norms = np.asarray(getattr(result, "error_norms", result), dtype=float)
    if relative and norms.size and norms[0] > 0:
        norms = norms / norms[0]
    return plot_sequence(norms, ax, label=label,
                         ylabel="relative error norm" if relative else "error norm", **kwargs)
