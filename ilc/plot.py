"""Matplotlib figures of learning runs and certificates (compute and plot stay apart).

Every function takes results computed elsewhere, draws on the given axes (or
new ones) and returns the axes; nothing here computes a bound or runs a trial.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_error_norms", "plot_frequency_bound", "plot_frequency_curves"]


def _axes(ax):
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
    ax = _axes(ax)
    ax.semilogy(np.arange(len(norms)), np.maximum(norms, np.finfo(float).tiny), marker="o",
                ms=3, label=label, **kwargs)
    ax.set_xlabel("trial")
    ax.set_ylabel("relative error norm" if relative else "error norm")
    ax.grid(True, which="both", alpha=0.3)
    if label is not None:
        ax.legend()
    return ax


def plot_frequency_bound(omega, values, ax=None, *, label=None, **kwargs):
    """``σ_max(Q(I − L z^r G))`` over frequency with the unit line.

    ``omega`` in rad/s and ``values`` as computed by the caller (for example
    from ``law.bind(G).affine_frequency``).
    """
    ax = _axes(ax)
    ax.semilogx(np.asarray(omega) / (2 * np.pi), values, label=label, **kwargs)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(r"$\sigma_{max}(Q(I - L z^r G))$")
    ax.grid(True, which="both", alpha=0.3)
    if label is not None:
        ax.legend()
    return ax


def plot_frequency_curves(omega, curves: dict, ax=None):
    """Several ``σ_max(T(e^{jω}))`` curves (dict label -> values or ``None``), log-log."""
    ax = _axes(ax)
    f = np.asarray(omega) / (2 * np.pi)
    for name, values in curves.items():
        if values is not None:
            ax.loglog(f, np.maximum(values, 1e-16), label=name, lw=1)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(r"$\sigma_{max}(T(e^{j\omega}))$")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    return ax
