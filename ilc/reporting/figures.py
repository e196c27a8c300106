"""Matplotlib figures of learning runs and certificates (compute and plot stay apart).

Every function takes results computed elsewhere, draws on the given axes (or
new ones) and returns the axes; nothing here computes a bound or runs a trial.
"""

from __future__ import annotations

import numpy as np

from ilc._plotting import (
    axes_or_new,
    clip_log_floor,
    curve_style,
    families,
    legend_outside,
    panels,
    plot_error_norms,
)

__all__ = [
    "LAW_FAMILIES",
    "plot_eigenvalues",
    "plot_error_norm_panels",
    "plot_error_norms",
    "plot_feedforward",
    "plot_frequency_curves",
    "plot_frequency_panels",
    "plot_throws",
    "plot_velocity_errors",
]


#: How the comparison's rows are grouped into panels: Arimoto-type, model-based, the rest.
LAW_FAMILIES = (
    ("P-, D- and PD-type (Arimoto)", lambda n: n.split()[0] in ("P-type", "D-type", "PD-type")),
    ("model inverse", lambda n: n.startswith("model inverse")),
    ("gradient and norm-optimal", lambda n: n.startswith(("gradient", "norm-optimal"))),
)


def plot_error_norm_panels(error_norms: dict, *, tolerance: float | None = None):
    """Relative error norm per trial of every law, one panel per family of laws.

    At most six curves per panel, each with its own colour and line style, the
    legend beside the panel, the line 1 (the first trial's error) and the
    tolerance labelled, integer trial ticks, and the log axis clipped at the
    rounding floor.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.ticker import MaxNLocator

    fig, cells = panels(families(list(error_norms), LAW_FAMILIES))
    for title, names, ax in cells:
        for i, name in enumerate(names):
            seq = np.asarray(error_norms[name], dtype=float)
            rel = seq / seq[0] if seq.size and seq[0] > 0 else seq
            k = np.arange(len(rel))
            ax.semilogy(k, np.where(np.isfinite(rel), rel, np.nan), marker="o", ms=3,
                        label=name, **curve_style(i))
        ax.axhline(1.0, color="0.3", lw=0.8, ls="--", label="first trial's error")
        if tolerance is not None:
            ax.axhline(tolerance, color="0.5", lw=0.8, ls=":", label=f"tolerance {tolerance:g}")
        clip_log_floor(ax)
        ax.set_title(title, fontsize="medium")
        ax.set_ylabel("‖e_k‖ / ‖e_0‖")
        ax.grid(True, which="both", alpha=0.3)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        legend_outside(ax)
    cells[-1][2].set_xlabel("trial")
    fig.tight_layout()
    return fig


def plot_frequency_panels(omega, curves: dict):
    """``σ_max(T(e^{jω}))`` of every law, one panel per family, the line 1 labelled.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, cells = panels(families([k for k, v in curves.items() if v is not None],
                                 LAW_FAMILIES))
    f = np.asarray(omega, dtype=float) / (2 * np.pi)
    for title, names, ax in cells:
        for i, name in enumerate(names):
            ax.loglog(f, np.asarray(curves[name], dtype=float), label=name, lw=1.2,
                      **curve_style(i))
        ax.axhline(1.0, color="0.3", lw=0.8, ls="--", label="1: monotone below")
        clip_log_floor(ax)
        ax.set_title(title, fontsize="medium")
        ax.set_ylabel(r"$\sigma_{max}(T(e^{j\omega}))$")
        ax.grid(True, which="both", alpha=0.3)
        legend_outside(ax)
    cells[-1][2].set_xlabel("frequency (Hz)")
    fig.tight_layout()
    return fig


def plot_frequency_curves(omega, curves: dict, ax=None):
    """Several ``σ_max(T(e^{jω}))`` curves (dict label -> values or ``None``), log-log."""
    import matplotlib.pyplot as plt

    ax = axes_or_new(ax)
    ax.set_prop_cycle(color=plt.cm.tab20(np.linspace(0, 1, max(len(curves), 2))))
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


def plot_throws(results: dict, ax=None, *, hit_radius=None):
    """Height above the target per throw (cm), one marker series per run (Figure 4).

    ``results`` maps a label to a :class:`~ilc.tasks.ThrowingResult`; throws are
    numbered from 1.  The band shows ``±hit_radius`` (the ball's radius).
    """
    ax = axes_or_new(ax)
    markers = iter(("^", "v", "o", "s"))
    for label, res in results.items():
        k = np.arange(1, len(res.errors) + 1)
        ax.plot(k, 100 * np.asarray(res.errors), marker=next(markers), ls="-", label=label,
                mfc="none" if "refin" in label else None)
        hit_radius = res.hit_radius if hit_radius is None else hit_radius
    if hit_radius:
        ax.axhspan(-100 * hit_radius, 100 * hit_radius, color="0.85", zorder=0)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("throw")
    ax.set_ylabel("height above target (cm)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax


def plot_feedforward(result, axes=None):
    """Model feedforward torques against the learned ones, per joint (Figure 6)."""
    import matplotlib.pyplot as plt

    n = result.model_feedforward.shape[0]
    if axes is None:
        _, axes = plt.subplots(n, 1, figsize=(6, 2.2 * n), sharex=True)
    for j, ax in enumerate(np.atleast_1d(axes)):
        ax.plot(result.t_input, result.model_feedforward[j], label="model (eq. 19)")
        ax.plot(result.t_input, result.feedforward[-1][j], label=f"learned (movement "
                f"{len(result.feedforward)})", ls="--")
        ax.set_ylabel(f"joint {j + 1} torque (N m)")
        ax.grid(True, alpha=0.3)
    ax.set_xlabel("time (s)")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    return axes


def plot_velocity_errors(result, movements=(0, 3), axes=None):
    """Joint velocity errors of two movements, per joint (Figure 7)."""
    import matplotlib.pyplot as plt

    n = result.velocity_errors.shape[1]
    if axes is None:
        _, axes = plt.subplots(n, 1, figsize=(6, 2.2 * n), sharex=True)
    for j, ax in enumerate(np.atleast_1d(axes)):
        for m in movements:
            if m < len(result.velocity_errors):
                ax.plot(result.t, result.velocity_errors[m][j], label=f"movement {m + 1}")
        ax.set_ylabel(f"joint {j + 1} (rad/s)")
        ax.grid(True, alpha=0.3)
    ax.set_xlabel("time (s)")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    return axes


def plot_eigenvalues(eigenvalues: dict, ax=None):
    """Eigenvalues (dict label -> array) in the complex plane with the unit circle."""
    ax = axes_or_new(ax)
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="k", lw=0.8)
    for label, ev in eigenvalues.items():
        ev = np.asarray(ev)
        ax.plot(ev.real, ev.imag, "o", label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return ax
