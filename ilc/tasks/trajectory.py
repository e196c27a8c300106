"""Trajectory learning on a direct-drive arm: the third experiment of Atkeson et al. (1988).

The arm follows the quintic of Table 1 (:data:`ilc.TABLE1`: 1.5 s, joint 1 from 0.5
to 4.5 rad, joint 2 from 5.0 to 1.0 rad, peak velocities ±5.0 rad/s, peak
accelerations ±10.3 rad/s²) under a digital PD loop (:class:`ilc.ArmTrial`).  The
*true* arm is not the *model*: its masses, centres of mass and inertias are 10–30 %
off and it has viscous and Coulomb friction that the model lacks
(:data:`TRUE_ARM_ERRORS`).  The model is the rigid-body inverse dynamics of eq. 18,
``F̂(q, qd, qdd) = M(q) qdd + C(q, qd) qd + g(q)``.  Movement ``i`` applies
``tau^i = tau_ff^i + tau_fb^i`` (eq. 20; learning never modifies the PD feedback
``tau_fb``) and measures ``q_i``, ``qd_i`` with seeded sensor noise
(:data:`DEFAULT_NOISE`).

* eq. 19: the first movement's feedforward is ``tau_ff^0 = F̂(q_d, qd_d, qdd_d)`` for
  every operator, and every operator gets the same noise draws: they differ only in
  how they learn;
* ``"model"``, eqs. 21–22: ``tau_ff^{i+1} = tau^i + F̂(q_d, qd_d, qdd_d) − F̂(q_i,
  qd_i, qdd_i)``: the model explains which command produced the movement actually
  made and corrects by its difference to the desired one.  ``q_i`` and ``qd_i`` go
  through the 8 Hz zero-phase low-pass (a second-order Butterworth run forward and
  backward, :class:`ilc.ZeroPhaseLowPass`); ``qdd_i`` comes from a differentiating
  filter, the filtered velocity differentiated by central differences
  (:func:`numpy.gradient`, one-sided at the ends) and filtered again.  The desired
  trajectory goes through the same filters, so their distortion cancels;
* ``"p"``, ``"d"``, ``"pd"``: Arimoto-style ``tau_ff^{i+1} = tau_ff^i + Q L e_i`` with
  :class:`ilc.PType`, :class:`ilc.DType`, :class:`ilc.PDType` on the measured error
  ``e = [q_d − q; qd_d − qd]`` (``2n`` rows, samples ``1..N``) through
  ``ilc.UpdateLaw(L, Q=ilc.ZeroPhaseLowPass(cutoff_hz))``: the 8 Hz filter acts on
  the learning data ``L e``.  The gains are chosen by :func:`arimoto_gains`.

Where the filter acts (``filter_on``): by default on the learning *increment*,
``tau_ff^i + Q(tau_fb^i + F̂_d − F̂_i)`` and ``tau_ff^i + Q(L e_i)``.  With
``filter_on="command"`` it filters the whole next command, ``Q(tau^i + F̂_d − F̂_i)``
and ``Q(tau_ff^i + L e_i)`` (``law.update(trial, u, e)``): repeated every movement,
that erodes the command at the ends of the motion, a bias that grows over the
movements even with an exact model.

The performance measure is the RMS joint velocity error of a movement (both joints,
all samples) from the measured velocities (with their noise), as in Figure 7.

``refine_model=True`` (``"model"`` only) improves the model during practice: after
each movement, recursive least squares of the arm's base inertial parameters and
joint friction (the dynamics are linear in them, :class:`ilc.regressor.InertialRegressor`)
on the filtered measured motion and the applied torque; a refined model that is
physical and whose correction is predicted not to increase the error becomes ``F̂``
of eqs. 21–22 for the next correction (:mod:`ilc.tasks.refinement`).  With the
defaults the estimates are within 2 % of the true arm's after the first movement, the
error after one correction is less than half the fixed model's, and 0.005 rad/s is
reached after two practice movements instead of three; a model with twice the true
masses, with which the fixed-model learning diverges, converges once refined.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..arm import DEFAULT_KD, DEFAULT_KP
from ..arm_trial import ArmTrial
from ..signals import DivergenceWarning
from .arimoto import (
    DEFAULT_FRACTIONS,
    ArimotoGains,
    _given_gains,
    arimoto_condition,
    arimoto_gains,
)
from .refinement import InertialRefinement
from .trajectory_setting import (
    DEFAULT_NOISE,
    DIVERGENCE_FACTOR,
    TRUE_ARM_ERRORS,
    _choice,
    _count,
    _frozen,
    _positive,
    _rms,
    _Task,
)

__all__ = [
    "DEFAULT_FRACTIONS",
    "DEFAULT_NOISE",
    "DIVERGENCE_FACTOR",
    "OPERATORS",
    "TRUE_ARM_ERRORS",
    "ArimotoGains",
    "TrajectoryResult",
    "arimoto_condition",
    "arimoto_gains",
    "linearised_trials",
    "movements_to_reach",
    "trajectory_learning",
]

#: The learning operators of :func:`trajectory_learning`.
OPERATORS = ("model", "p", "d", "pd")


# -- the experiment ---------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TrajectoryResult:
    """The movements of one trajectory-learning run (:func:`trajectory_learning`).

    Movement 0 is the first, with the model's feedforward (eq. 19); ``M`` movements.
    Figure 6 of the paper sets ``feedforward[-1]`` (learned) beside ``model_feedforward``,
    Figure 7 ``velocity_errors[0]`` beside ``velocity_errors[3]``.

    Attributes
    ----------
    operator : str
        ``"model"``, ``"p"``, ``"d"`` or ``"pd"``.
    t, t_input : numpy.ndarray, shape (N,)
        Times (s) of the measured samples ``1..N`` and of the torques, held from
        samples ``0..N-1``.
    desired_positions, desired_velocities : numpy.ndarray, shape (n, N)
        ``q_d``, ``qd_d`` at ``t``.
    positions, velocities : numpy.ndarray, shape (M, n, N)
        Measured (noisy) joint angles and velocities at ``t``.
    velocity_errors : numpy.ndarray, shape (M, n, N)
        ``qd_d − qd`` measured.
    error_norms, true_error_norms : numpy.ndarray, shape (M,)
        RMS velocity error per movement (rad/s), measured and noise-free.
    feedforward, feedback : numpy.ndarray, shape (M, n, N)
        Torques (N m) of each movement; the applied command is their sum (eq. 20).
    model_feedforward : numpy.ndarray, shape (n, N)
        ``tau_ff^0 = F̂(q_d, qd_d, qdd_d)``.
    gains : ArimotoGains or None
        The gains of a P-, D- or PD-type run; ``None`` for ``"model"``.
    dt, cutoff_hz, noise, seed, filter_on
        The setting (``noise``: the standard deviations ``(2n,)`` or ``None``).
    diverged : bool
        True if the run stopped early (``M`` smaller than asked) as its error diverged.
    refine_model : bool
        Whether the model was refined during practice (the fields below are then set,
        else ``None`` or empty).
    parameter_names : tuple of str
        Names of the base parameters ``pi`` (:class:`ilc.regressor.InertialRegressor`).
    parameters : numpy.ndarray, shape (M, p)
        The recursive least-squares estimate after each movement.
    model_parameters : numpy.ndarray, shape (M, p)
        The parameters of the model that made the correction after each movement (the
        estimate if adopted, else the previous model's).
    prior_parameters, true_parameters : numpy.ndarray, shape (p,)
        The model arm's and the true arm's base parameters (``true_parameters`` None if
        the true arm's kinematics differ from the model's).
    refinements_adopted : numpy.ndarray of bool, shape (M,)
        Whether each movement's estimate passed the safeguard and was adopted.
    refinement_status : tuple of str
        ``"adopted"`` or ``"rejected: <reason>"`` per movement.
    predicted_errors : numpy.ndarray, shape (M,)
        The safeguard's predicted RMS velocity error of the next movement (rad/s),
        NaN where the estimate was not physical.
    """

    operator: str
    t: np.ndarray
    t_input: np.ndarray
    desired_positions: np.ndarray
    desired_velocities: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    velocity_errors: np.ndarray
    error_norms: np.ndarray
    true_error_norms: np.ndarray
    feedforward: np.ndarray
    feedback: np.ndarray
    model_feedforward: np.ndarray
    gains: ArimotoGains | None
    dt: float
    cutoff_hz: float
    noise: np.ndarray | None
    seed: int | None
    filter_on: str
    diverged: bool
    refine_model: bool = False
    parameter_names: tuple = ()
    parameters: np.ndarray | None = None
    model_parameters: np.ndarray | None = None
    prior_parameters: np.ndarray | None = None
    true_parameters: np.ndarray | None = None
    refinements_adopted: np.ndarray | None = None
    refinement_status: tuple = ()
    predicted_errors: np.ndarray | None = None

    @property
    def movements(self) -> int:
        """Number of movements recorded."""
        return len(self.error_norms)

    def reduction(self, movement: int = -1) -> float:
        """``error_norms[0] / error_norms[movement]``: how much practice reduced the error."""
        return float(self.error_norms[0] / self.error_norms[movement])

    def movements_to(self, target_rms) -> int | None:
        """First movement ``k`` (after ``k`` practice movements) with RMS error ≤ target.

        Returns ``None`` if no recorded movement gets there.
        """
        hit = np.flatnonzero(self.error_norms <= _positive(target_rms, "target_rms"))
        return int(hit[0]) if hit.size else None


def trajectory_learning(operator="model", movements=4, *, true_arm=None, model_arm=None,
                        dt=1e-3, noise=DEFAULT_NOISE, seed=0, cutoff_hz=8.0, gains=None,
                        kp=DEFAULT_KP, kd=DEFAULT_KD, filter_order=2,
                        filter_on="increment", refine_model=False) -> TrajectoryResult:
    """Learn the Table 1 quintic on a direct-drive arm whose model is wrong.

    Parameters
    ----------
    operator : {"model", "p", "d", "pd"}, default "model"
        ``"model"``: eqs. 19–22 (module docstring); ``"p"``, ``"d"``, ``"pd"``:
        Arimoto-style learning with :class:`ilc.PType`, :class:`ilc.DType`,
        :class:`ilc.PDType` on ``[e_q; e_qd]``.
    movements : int, default 4
        Movements to run (``movements − 1`` practice updates), at least 1.
    true_arm : PlanarArm, optional
        The arm that moves; default ``model_arm`` with :data:`TRUE_ARM_ERRORS`: masses ×1.2 / ×0.8,
        centres of mass ×1.1 / ×0.85, inertias ×1.25 / ×0.75 (links 1 / 2), viscous
        friction 0.8 / 0.3 N m s/rad, Coulomb friction 1.5 / 0.5 N m.
    model_arm : PlanarArm, optional
        The model ``F̂``; default :func:`ilc.direct_drive_arm` (no friction).
    dt : float, default 1e-3
        Sample time (s).
    noise : float, array_like of shape (2n,) or None, default :data:`DEFAULT_NOISE`
        Sensor noise standard deviations of ``q`` (rad) and ``qd`` (rad/s).
    seed : int or None, default 0
        Seed of the noise; every operator draws the same sequence.
    cutoff_hz : float, default 8.0
        Cutoff of the zero-phase low-pass of the learning data.
    gains : optional
        ``"p"`` or ``"d"``: an ``(n, 2n)`` matrix (of ``PType`` or ``DType``); ``"pd"``: a
        pair ``(kp, kd)`` of them; or an :class:`ArimotoGains`.  Default:
        :func:`arimoto_gains` for this setting.  Must be ``None`` for ``"model"``.
    kp, kd : array_like, shape (n,)
        PD feedback gains (default :data:`ilc.arm.DEFAULT_KP`, :data:`ilc.arm.DEFAULT_KD`).
    filter_order : int, default 2
        Butterworth order of each pass of the low-pass.
    filter_on : {"increment", "command"}, default "increment"
        Filter the learning increment or the whole next command (module docstring).
    refine_model : bool, default False
        ``"model"`` only: refine the model's inertial and friction parameters by
        recursive least squares after each movement, adopting an estimate only if it
        passes the safeguard (:mod:`ilc.tasks.refinement`).

    Returns
    -------
    TrajectoryResult

    Raises
    ------
    ValueError
        On an unknown operator or ``filter_on``, ``movements < 1``, ``dt <= 0``,
        ``cutoff_hz <= 0`` or at/above Nyquist, negative noise, gains for ``"model"``,
        ``refine_model=True`` for another operator; a DimensionError (a ValueError) on
        a wrong shape of ``gains``, ``noise``, ``kp``, ``kd`` or an arm without two links.
    TypeError
        If an arm is not a PlanarArm, ``seed`` not an integer or ``refine_model`` not a bool.

    Warns
    -----
    DivergenceWarning
        If the RMS error passes :data:`DIVERGENCE_FACTOR` times the first; the result
        then holds the movements before.

    Examples
    --------
    >>> res = trajectory_learning("model", movements=4)
    >>> bool(res.reduction(3) > 10)
    True
    >>> refined = trajectory_learning("model", movements=4, refine_model=True)
    >>> res.movements_to(0.005), refined.movements_to(0.005)
    (3, 2)
    """
    operator = _choice(operator, "operator", OPERATORS)
    movements = _count(movements, "movements", 1)
    if not isinstance(refine_model, bool):
        raise TypeError(f"refine_model must be a bool, got {type(refine_model).__name__}")
    if refine_model and operator != "model":
        raise ValueError(f"refine_model applies to the 'model' operator only, not {operator!r}: "
                         "the P-, D- and PD-type operators have no model to refine")
    setting = {"true_arm": true_arm, "model_arm": model_arm, "dt": dt, "noise": noise,
               "seed": seed, "cutoff_hz": cutoff_hz, "kp": kp, "kd": kd,
               "filter_order": filter_order, "filter_on": filter_on}
    task = _Task(**setting)
    if operator == "model":
        if gains is not None:
            raise ValueError("gains apply to the 'p', 'd' and 'pd' operators only; the "
                             "model-based operator has none (give gains=None)")
        chosen, step = None, task.model_step
        refiner = InertialRefinement(task) if refine_model else None
        if refiner is not None:
            step = refiner.step
    else:
        refiner = None
        chosen = _given_gains(operator, arimoto_gains(operator, **setting) if gains is None
                              else gains, task)
        step = task.arimoto_step(chosen.operator())
    rec = task.learn(step, movements, None if refiner is None else refiner.observe)
    if rec["diverged"]:
        warnings.warn(f"the {operator!r} learning diverged: stopped after {len(rec['qd'])} "
                      "movement(s)", DivergenceWarning, stacklevel=2)
    qd_d = task.qd_d[:, 1:]
    errors = qd_d[None] - rec["qd"]
    return TrajectoryResult(
        operator=operator, t=task.dt * np.arange(1, task.N + 1),
        t_input=task.dt * np.arange(task.N), desired_positions=task.q_d[:, 1:],
        desired_velocities=qd_d, positions=rec["q"], velocities=rec["qd"],
        velocity_errors=errors, error_norms=_rms(errors),
        true_error_norms=_rms(qd_d[None] - rec["qd_true"]), feedforward=rec["ff"],
        feedback=rec["fb"], model_feedforward=task.u0, gains=chosen, dt=task.dt,
        cutoff_hz=task.cutoff_hz, noise=task.noise, seed=task.seed,
        filter_on=task.filter_on, diverged=rec["diverged"],
        **({} if refiner is None else _refinement_fields(refiner)),
    )


def _refinement_fields(refiner) -> dict:
    """The :class:`TrajectoryResult` fields of a refined run."""
    r, reg = refiner.records, refiner.regressor
    true = refiner.true_parameters
    return {
        "refine_model": True, "parameter_names": reg.names,
        "parameters": _frozen(np.reshape(r["estimate"], (-1, reg.n_parameters))),
        "model_parameters": _frozen(np.reshape(r["model"], (-1, reg.n_parameters))),
        "prior_parameters": _frozen(refiner.estimator.prior),
        "true_parameters": None if true is None else _frozen(true),
        "refinements_adopted": np.array(r["adopted"], dtype=bool),
        "refinement_status": tuple(r["status"]),
        "predicted_errors": _frozen(r["predicted"]),
    }


def movements_to_reach(target_rms, operator, budget=30, **setting) -> int | None:
    """Practice movements an operator needs to reach an RMS velocity error, within a budget.

    Parameters
    ----------
    target_rms : float
        The RMS velocity error to reach (rad/s), e.g. the model-based operator's
        fourth-movement error ``trajectory_learning("model").error_norms[3]``.
    operator : {"model", "p", "d", "pd"}
    budget : int, default 30
        Most practice movements tried (``budget + 1`` movements are run).
    **setting
        Further keyword arguments of :func:`trajectory_learning` (not ``movements``).

    Returns
    -------
    int or None
        The first movement ``k`` (after ``k`` practice movements) with
        ``error_norms[k] <= target_rms``; ``None`` if none within the budget (or the
        run diverged first).

    Raises
    ------
    ValueError
        If ``target_rms`` is not positive or ``budget`` negative (and as
        :func:`trajectory_learning`); a TypeError if ``movements`` is given.
    """
    target = _positive(target_rms, "target_rms")
    budget = _count(budget, "budget", 0)
    if "movements" in setting:
        raise TypeError("movements_to_reach runs budget + 1 movements; do not pass movements")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DivergenceWarning)
        res = trajectory_learning(operator, budget + 1, **setting)
    return res.movements_to(target)


def linearised_trials(horizon: int | None = None, **setting):
    """The closed-loop trial maps of the true and the model arm, linearised along Table 1.

    Both are linearised at the initial feedforward ``tau_ff^0`` of eq. 19 (CasADi
    automatic differentiation, :meth:`~ilc.ArmTrial.jacobian`) over the first
    ``horizon`` samples of the trajectory (all of it by default): lifted,
    time-varying systems from the feedforward torques ``(n, N)`` to the measured
    joint positions and velocities ``(2n, N)``, on which :func:`ilc.convergence`
    certifies a learning law.

    Parameters
    ----------
    horizon : int, optional
        Samples of the linearisation (``2 <= horizon <= N``).
    **setting
        The experiment, as in :func:`trajectory_learning`.

    Returns
    -------
    true, model : LiftedMatrix
        The true arm's and the model arm's linearised trial maps.
    """
    from ..lifted import LiftedMatrix

    task = _Task(**setting)
    N = task.N if horizon is None else _count(horizon, "horizon", 2)
    if N > task.N:
        raise ValueError(f"horizon must be at most the trajectory's {task.N} samples, got {N}")
    lifted = []
    for arm in (task.true_arm, task.model_arm):
        trial = ArmTrial(arm, task.q_d[:, :N], task.qd_d[:, :N], kp=task.kp, kd=task.kd,
                         dt=task.dt)
        lifted.append(LiftedMatrix(trial.jacobian(task.u0[:, :N]), n_inputs=task.n,
                                   n_outputs=2 * task.n, dt=task.dt, delay=1))
    return tuple(lifted)
