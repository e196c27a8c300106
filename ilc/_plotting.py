"""Plotting helpers shared by every result's ``.plot()``.

matplotlib is imported only when a figure is drawn.  Every subpackage may use
these (the module sits below ``core``); the report's composite figures live in
:mod:`ilc.reporting.figures`.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "CURVES_PER_AXIS",
    "PALETTE",
    "axes_or_new",
    "clip_log_floor",
    "curve_style",
    "families",
    "legend_outside",
    "panels",
    "plot_eigenvalue_points",
    "plot_error_norms",
    "plot_sequence",
]


#: Colour-blind-safe palette (Okabe & Ito), black last.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442",
           "#000000")

#: Line styles paired with the colours, so that curves differ without colour too.
_LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1)))

#: At most this many curves share an axis; more are split into panels.
CURVES_PER_AXIS = 6

#: A log axis is clipped below at this fraction of its largest value: lower
#: values are rounding noise, not information (``1e-17`` pulled axes down before).
LOG_FLOOR = 1e-13


def curve_style(i: int) -> dict:
    """The colour and line style of the ``i``-th curve of an axis."""
    return {"color": PALETTE[i % len(PALETTE)], "ls": _LINESTYLES[i % len(_LINESTYLES)]}


def legend_outside(ax, **kwargs):
    """A legend beside the axes, outside the data."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                     fontsize="small", **kwargs)


def clip_log_floor(ax, floor: float = LOG_FLOOR) -> None:
    """Clip a log axis from below at ``floor`` times its largest plotted value."""
    values = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
    values = [v[np.isfinite(v) & (v > 0)] for v in values]
    values = [v for v in values if v.size]
    if not values:
        return
    top = max(float(v.max()) for v in values)
    low = max(min(float(v.min()) for v in values), floor * top)
    ax.set_ylim(low / 2, top * 2)


def families(names, rules) -> dict:
    """Group curve names by the first rule (``(family, predicate)``) they satisfy."""
    groups: dict = {}
    for name in names:
        family = next((f for f, test in rules if test(name)), "other")
        groups.setdefault(family, []).append(name)
    return groups


def panels(groups: dict, *, width: float = 8.0, height: float = 2.8):
    """One axes per group (groups of more than :data:`CURVES_PER_AXIS` are split).

    Returns
    -------
    figure, list of (title, names, axes)
    """
    import matplotlib.pyplot as plt

    chunks = []
    for title, names in groups.items():
        for i in range(0, len(names), CURVES_PER_AXIS):
            part = names[i:i + CURVES_PER_AXIS]
            chunks.append((title if len(names) <= CURVES_PER_AXIS
                           else f"{title} ({i // CURVES_PER_AXIS + 1})", part))
    fig, axes = plt.subplots(len(chunks), 1, figsize=(width, height * len(chunks)),
                             squeeze=False, sharex=True)
    return fig, [(title, names, ax) for (title, names), ax in zip(chunks, axes[:, 0],
                                                                    strict=True)]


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
