"""Matplotlib figures of learning runs and certificates (compute and plot stay apart).

Every function takes results computed elsewhere, draws on the given axes (or
new ones) and returns the axes; nothing here computes a bound or runs a trial.
"""

from __future__ import annotations

import numpy as np

from ilc._plotting import axes_or_new, plot_error_norms

__all__ = [
    "plot_eigenvalues",
    "plot_error_norms",
    "plot_feedforward",
    "plot_frequency_curves",
    "plot_throws",
    "plot_velocity_errors",
]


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
