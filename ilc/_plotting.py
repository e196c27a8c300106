"""Plotting helpers shared by every result's ``.plot()``.

matplotlib is imported only when a figure is drawn.  Every subpackage may use
these (the module sits below ``core``); the report's composite figures live in
:mod:`ilc.reporting.figures`.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "axes_or_new",
    "plot_error_norms",
]


def axes_or_new(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6, 3.5))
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
    ax = axes_or_new(ax)
    ax.semilogy(np.arange(len(norms)), np.maximum(norms, np.finfo(float).tiny), marker="o",
                ms=3, label=label, **kwargs)
    ax.set_xlabel("trial")
    ax.set_ylabel("relative error norm" if relative else "error norm")
    ax.grid(True, which="both", alpha=0.3)
    if label is not None:
        ax.legend()
    return ax
