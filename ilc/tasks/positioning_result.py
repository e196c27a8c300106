"""The results of the positioning task (:mod:`ilc.tasks.positioning`): rates and runs.

:class:`PositioningRate` is the linearised learning iteration at the fixed point
(eq. 15), :class:`PositioningResult` a learning run, :func:`observed_rate` the rate a
run shows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..signals import as_array

__all__ = ["RATE_FLOOR", "PositioningRate", "PositioningResult", "observed_rate"]

#: Errors (m) below which successive-error ratios are not used for the observed rate.
RATE_FLOOR = 1e-9


@dataclass(frozen=True)
class PositioningRate:
    """The linearised learning iteration at the fixed point (eq. 15).

    Attributes
    ----------
    form : str
        ``"input"`` or ``"output"``.
    matrix, command_matrix : numpy.ndarray, shape (2, 2)
        Jacobian of one learning step in the learning state (the command ``θ``
        or the offset ``Δ``), and the same map in command-error coordinates,
        ``I - Ĵ⁻¹ J`` (eq. 15): similar matrices.
    eigenvalues : numpy.ndarray, shape (2,), complex
        Their eigenvalues; ``spectral_radius`` (float) is the largest magnitude,
        the predicted error ratio per attempt.
    fixed_point, fixed_state : numpy.ndarray, shape (2,)
        ``θ*`` with ``F(θ*) = x_d``, and the learning state there (``θ*`` or
        ``Δ* = F̂(θ*) - x_d``).
    true_jacobian, model_jacobian : numpy.ndarray, shape (2, 2)
        ``J(θ*)`` and ``Ĵ`` at its evaluation point (``θ̂_d`` or ``θ*``).
    """

    form: str
    matrix: np.ndarray
    command_matrix: np.ndarray
    eigenvalues: np.ndarray
    spectral_radius: float
    fixed_point: np.ndarray
    fixed_state: np.ndarray
    true_jacobian: np.ndarray
    model_jacobian: np.ndarray


@dataclass(frozen=True)
class PositioningResult:
    """A positioning run: attempt 0 (before learning) first.

    Attributes
    ----------
    form : str
        ``"input"`` or ``"output"``.
    target, target_camera : numpy.ndarray, shape (2,)
        Tip target, world coordinates (m), and its camera image ``x_d``.
    commands, tips, measurements : numpy.ndarray, shape (attempts+1, 2)
        Joint commands ``θ_i`` (rad), true tip positions (world, m) and camera
        measurements ``x_i`` (with noise, if any).
    error_norms : numpy.ndarray, shape (attempts+1,)
        Tip distance from the target (m).
    camera_errors : numpy.ndarray, shape (attempts+1,)
        ``|x_i - x_d|`` in camera units, what the learner sees.
    fixed_point : numpy.ndarray, shape (2,)
        ``θ*`` with ``F(θ*) = x_d``.
    iteration_matrix : numpy.ndarray, shape (2, 2)
        The linearised step in command-error coordinates, ``I - Ĵ⁻¹J``;
        ``eigenvalues`` (complex, (2,)) are its eigenvalues and
        ``predicted_rate`` (float) their largest magnitude.
    observed_rate : float
        :func:`observed_rate` of ``error_norms``: geometric mean of the last
        (up to) three successive ratios above :data:`RATE_FLOOR`, or NaN.
    refine_model : bool
        Whether the learner refined its model (module docstring).  The fields below are
        set for every run (a fixed model keeps ``H = I``).
    corrections : numpy.ndarray, shape (attempts+1, 2, 2)
        ``H_i``, the secant correction after attempt ``i`` (used for command ``i+1``).
    jacobians : numpy.ndarray, shape (attempts+1, 2, 2)
        The refined model's Jacobian ``∂F̃_i/∂θ`` at attempt ``i`` (camera coordinates;
        NaN where the model cannot invert ``x_i``).
    refinements_adopted : numpy.ndarray of bool, shape (attempts+1,)
        Whether the secant from attempt ``i-1`` to ``i`` updated ``H``.
    refinement_status : tuple of str
        Per attempt: ``"adopted"``, ``"rejected"``, ``"short"`` (below the secant floor),
        ``"first"`` (attempt 0), ``"uninvertible"`` (the model cannot invert ``x_i``)
        or ``"fixed"`` (no refinement).
    certificates : numpy.ndarray, shape (attempts+1,)
        The safeguard's ``ρ(I - H_c⁻¹ S)`` of each candidate, NaN if not formed.
    predicted_rates : numpy.ndarray, shape (attempts+1,)
        ``ρ(I - H_i⁻¹ g'(s*))``: the eq.-15 rate of the step after attempt ``i``
        (``predicted_rate`` for a fixed model).
    """

    form: str
    target: np.ndarray
    target_camera: np.ndarray
    commands: np.ndarray
    tips: np.ndarray
    measurements: np.ndarray
    error_norms: np.ndarray
    camera_errors: np.ndarray
    fixed_point: np.ndarray
    iteration_matrix: np.ndarray
    eigenvalues: np.ndarray
    predicted_rate: float
    observed_rate: float
    refine_model: bool = False
    corrections: np.ndarray | None = None
    jacobians: np.ndarray | None = None
    refinements_adopted: np.ndarray | None = None
    refinement_status: tuple = ()
    certificates: np.ndarray | None = None
    predicted_rates: np.ndarray | None = None

    def attempts_to(self, tolerance) -> int | None:
        """First attempt ``i`` (after ``i`` learning updates) with tip error ≤ ``tolerance`` (m).

        Returns ``None`` if no attempt gets there.

        Raises
        ------
        ValueError
            If ``tolerance`` is not positive.
        """
        tol = float(as_array(tolerance, "tolerance", shape=()))
        if not tol > 0:
            raise ValueError(f"tolerance must be positive, got {tol}")
        hit = np.flatnonzero(self.error_norms <= tol)
        return int(hit[0]) if hit.size else None


def observed_rate(error_norms, last: int = 3, floor: float = RATE_FLOOR) -> float:
    """Observed rate: geometric mean of the last ``last`` ratios ``e_{i+1}/e_i``.

    Only ratios with both errors above ``floor`` are used; NaN if there is none.

    Examples
    --------
    >>> observed_rate([1.0, 0.5, 0.25, 0.125, 1e-12])
    0.5
    """
    e = np.asarray(error_norms, dtype=float)
    usable = np.flatnonzero((e[:-1] > floor) & (e[1:] > floor))
    if usable.size == 0:
        return float("nan")
    ratios = e[usable + 1] / e[usable]
    return float(np.exp(np.mean(np.log(ratios[-last:]))))
