"""The report's crowded figures: panels of at most six curves, styles, legends, labels, limits."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from ilc._plotting import CURVES_PER_AXIS, LOG_FLOOR
from ilc.reporting.figures import plot_error_norm_panels, plot_frequency_panels

NAMES = ["P-type Γ=1", "P-type Γ=1 + Q", "D-type Γ=2", "D-type Γ=2 + Q", "PD-type kp=1 kd=1",
         "model inverse (exact)", "model inverse (10 % error)", "model inverse (50 % error)",
         "model inverse (50 % error) + Q", "model inverse (20 % error)", "model inverse (30 %)",
         "model inverse (40 %)", "gradient", "norm-optimal"]


def _curves(ax):
    """The data curves of an axes (reference lines have labels saying what they are)."""
    return [ln for ln in ax.get_lines()
            if not ln.get_label().startswith(("first trial", "tolerance", "1: monotone"))]


def _check(fig, xlabel):
    fig.canvas.draw()
    axes = fig.axes
    for ax in axes:
        curves = _curves(ax)
        assert 1 <= len(curves) <= CURVES_PER_AXIS
        styles = {(ln.get_color(), str(ln.get_linestyle())) for ln in curves}
        assert len(styles) == len(curves)  # colour and line style both differ
        legend = ax.get_legend()
        assert legend is not None and len(legend.get_texts()) == len(ax.get_lines())
        # the legend lies to the right of the data, not over it
        assert legend.get_window_extent().x0 >= ax.get_window_extent().x1
        assert ax.get_ylabel() and ax.get_title()
        top = max(np.nanmax(ln.get_ydata()) for ln in curves)
        assert ax.get_ylim()[0] >= LOG_FLOOR * top / 2 * 0.999
    assert axes[-1].get_xlabel() == xlabel
    plt.close(fig)


def test_error_norm_panels_split_families_and_label_the_reference_lines():
    rng = np.random.default_rng(0)
    norms = {n: np.r_[1.0, np.cumprod(rng.uniform(1e-9, 0.9, 8))] for n in NAMES}
    fig = plot_error_norm_panels(norms, tolerance=1e-3)
    _check(fig, "trial")
    # seven model-inverse rows do not fit one panel: split in two
    assert len(fig.axes) == 4
    for ax in fig.axes:
        assert ax.xaxis.get_major_locator()._integer  # trials are whole numbers


def test_frequency_panels():
    omega = np.geomspace(1.0, 3000.0, 50)
    curves = {n: np.abs(np.sin(omega * (i + 1) / 100)) + 1e-20 for i, n in enumerate(NAMES)}
    curves["not LTI"] = None
    fig = plot_frequency_panels(omega, curves)
    _check(fig, "frequency (Hz)")


@pytest.mark.parametrize("value", [0.0, 1e-300])
def test_rounding_noise_does_not_pull_the_axis_down(value):
    norms = {"model inverse (exact)": np.array([1.0, 1e-3, value, value])}
    fig = plot_error_norm_panels(norms)
    assert fig.axes[0].get_ylim()[0] >= LOG_FLOOR / 2 * 0.999
    plt.close(fig)
