"""Trajectory learning on a direct-drive arm: the third experiment of Atkeson et al. (1988).

The arm follows the quintic of Table 1 (:data:`ilc.TABLE1`: 1.5 s, joint 1 from 0.5
to 4.5 rad, joint 2 from 5.0 to 1.0 rad) under a digital PD loop
(:class:`ilc.ArmTrial`).  The *true* arm is not the *model*: its masses, centres of
mass and inertias are 10–25 % off and it has viscous and Coulomb friction that the
model lacks (:data:`TRUE_ARM_ERRORS`).  The model is the rigid-body inverse dynamics
of eq. 18, ``F̂(q, qd, qdd)``.  Movement ``i`` applies ``tau^i = tau_ff^i + tau_fb^i``
(eq. 20; learning never modifies the PD feedback ``tau_fb``) and measures ``q_i``,
``qd_i`` with seeded sensor noise (:data:`DEFAULT_NOISE`).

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
  ``e = [q_d − q; qd_d − qd]`` (``2n`` rows, samples ``1..N``), ``Q`` the same 8 Hz
  low-pass.  The gains are chosen by :func:`arimoto_gains`.

Where the filter acts (``filter_on``): by default on the learning *increment*,
``tau_ff^i + Q(tau_fb^i + F̂_d − F̂_i)`` and ``tau_ff^i + Q(L e_i)``.  With
``filter_on="command"`` it filters the whole next command, ``Q(tau^i + F̂_d − F̂_i)``
and ``Q(tau_ff^i + L e_i)``: repeated every movement, that erodes the command at the
ends of the motion, a bias that grows over the movements even with an exact model.

The filter's edges (``filter_edges``).  By default the low-pass mirrors the motion
at both ends (``edges="reflect"`` of :class:`ilc.ZeroPhaseLowPass`, the package's
default): a symmetric filter with ``‖Q‖₂ ≤ 1``.  ``filter_edges="odd"`` is the
:func:`scipy.signal.sosfiltfilt` odd padding of earlier releases.  At 8 Hz and 1 kHz
its lifted norm is 3.49, from its first sample: an impulse there comes out at full
height and decays over the first 20 samples (norm 3.33; the reflected filter passes
0.16 of it).  That is where a model with Coulomb friction is most sensitive: the
motion starts at rest, the desired velocity stays below the friction's smoothing
(``COULOMB_SMOOTHING`` = 0.01 rad/s) for the first 17 samples, and there ``coulomb *
tanh(qd / 0.01)`` is a velocity gain ``coulomb / 0.01``, 150 and 50 N m s/rad on the
default true arm against the PD loop's damping of 40 and 5.  With the exact arm,
friction included, as the model (``model_arm=true_arm``) and odd padding, eqs.
21–22 linearized at their fixed point on the first 150 samples have an eigenvalue
1.09, 90 % of its mode within the first 20 samples, and the noise-free learning
grows at that rate; with noise the error stays at the floor for about 20 movements,
then grows at the start of the motion, by an order of magnitude by movement 40.
With the reflected filter that linearization has no eigenvalue above 1 + 1e-6 and
the same run stays at the noise floor for 40 movements; so does the default refined
model (``refine_model=True``) once it has reached the floor.  Odd padding follows a
linear trend towards the edge more closely than the reflected filter, which flattens
it: with the default model, which lacks the friction, odd padding corrects the start
of the motion faster in the first movements (RMS error 0.0039 rad/s in the fourth
movement against 0.0052; both are more than ten times smaller than the first).
``analysis/trajectory_edges.py`` tabulates every operator with both edge treatments
over 40 movements, at the default and at 30 times the default noise
(``docs/paper.md``).

The performance measure is the RMS joint velocity error of a movement (both joints,
all samples) from the measured velocities (with their noise), as in Figure 7.

``refine_model=True`` (``"model"`` only) improves the model during practice: after
each movement, recursive least squares of the arm's base inertial parameters and
joint friction on the filtered measured motion and the applied torque; a refined
model that is physical and whose correction is predicted not to increase the error
becomes ``F̂`` of eqs. 21–22 for the next correction (:mod:`ilc.tasks.refinement`).

:class:`_Task` holds the validated setting of an experiment (arms, sample time, filter,
noise, seed), samples the trajectory and runs the movements of a learning run; the
learning operators plug into :meth:`_Task.learn` as a step function.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from ilc._results import Result
from ilc._typing import Axes
from ilc._validate import (
    as_array,
    as_signal,
    boolean,
    choice,
    count,
    freeze_fields,
    frozen,
    instance,
    per_joint,
    positive,
)
from ilc._validate import seed as check_seed
from ilc.arm.model import DEFAULT_KD, DEFAULT_KP, PlanarArm, direct_drive_arm, pd_gains
from ilc.arm.trajectories import TABLE1, PointToPoint
from ilc.arm.trial import ArmTrial
from ilc.core.laws.update import UpdateLaw
from ilc.core.operators.arimoto import DType, PDType, PType
from ilc.core.operators.filters import ZERO_PHASE_EDGES, ZeroPhaseLowPass
from ilc.errors import DimensionError, DivergenceError, DivergenceWarning
from ilc.tasks.refinement import InertialRefinement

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
    "linearized_trials",
    "movements_to_reach",
    "trajectory_learning",
]

#: Sensor noise standard deviations of ``q_1, q_2`` (rad) and ``qd_1, qd_2`` (rad/s):
#: 1e-4 rad is about the step of a 16-bit resolver (2π/65536 = 9.6e-5 rad), 2e-3
#: rad/s the noise of a filtered tachometer or of an encoder differentiated at 1 kHz
#: and smoothed.  The noise also enters the PD feedback.
DEFAULT_NOISE = (1e-4, 1e-4, 2e-3, 2e-3)


#: The default true arm: factors on the model's masses, centre-of-mass distances and
#: inertias (links 1, 2), and unmodelled friction, viscous (N m s/rad) and Coulomb (N m).
TRUE_ARM_ERRORS = MappingProxyType({
    "masses": (1.20, 0.80),
    "com": (1.10, 0.85),
    "inertias": (1.25, 0.75),
    "viscous": (0.8, 0.3),
    "coulomb": (1.5, 0.5),
})


#: A run stops (DivergenceWarning) when the RMS error exceeds this factor times the first.
DIVERGENCE_FACTOR = 1e3


_FILTER_ON = ("increment", "command")


def _perturbed(model: PlanarArm) -> PlanarArm:
    """The default true arm: ``model`` with :data:`TRUE_ARM_ERRORS` applied.

    For an arm of other than two links the per-link values repeat link by link
    (link 3 as link 1, ...).
    """
    e = {k: np.resize(np.asarray(v, dtype=float), model.n) for k, v in TRUE_ARM_ERRORS.items()}
    return PlanarArm(model.lengths, model.masses * e["masses"], model.com * e["com"],
                     model.inertias * e["inertias"], gravity=model.gravity,
                     viscous=e["viscous"], coulomb=e["coulomb"])


def _reference(reference, dt: float):
    """Samples ``q, qd, qdd`` (n, N+1) at ``t_k = k dt`` of a trajectory, and its key."""
    if reference is None:
        reference = TABLE1
    if isinstance(reference, PointToPoint):
        if dt > reference.duration / 10:
            raise ValueError(f"dt = {dt:g} s is too coarse for the {reference.duration} s "
                             "trajectory (at most a tenth of it)")
        _, q, qd, qdd = reference.sample(dt)
        return q, qd, qdd, repr(reference)
    if not isinstance(reference, tuple | list) or len(reference) != 3:
        raise TypeError("reference must be a PointToPoint or a tuple (q, qd, qdd) of sampled "
                        f"joint trajectories, got {type(reference).__name__}")
    q = as_array(reference[0], "reference q", ndim=2)
    samples = q.shape[1]
    if samples < 11:
        raise DimensionError(f"reference q must have at least 11 samples (n, N+1), got {samples}")
    qd = as_array(reference[1], "reference qd", shape=q.shape)
    qdd = as_array(reference[2], "reference qdd", shape=q.shape)
    key = (q.shape, hash(q.tobytes()), hash(qd.tobytes()), hash(qdd.tobytes()))
    return q, qd, qdd, key


def _arm(arm, name: str, n: int) -> PlanarArm:
    instance(arm, name, PlanarArm)
    if arm.n != n:
        raise DimensionError(f"{name} must have {n} links for the {n}-joint reference "
                             f"trajectory, got {arm.n}")
    return arm


def _default_noise(n: int):
    """:data:`DEFAULT_NOISE` for ``n`` joints: the same per-kind deviations on each joint."""
    return (DEFAULT_NOISE[0],) * n + (DEFAULT_NOISE[-1],) * n


class _Task:
    """The validated setting of an experiment: arms, trajectory, filter, noise, seed."""

    def __init__(self, true_arm=None, model_arm=None, dt=1e-3, noise=DEFAULT_NOISE, seed=0,
                 cutoff_hz=8.0, kp=None, kd=None, filter_order=2,
                 filter_on="increment", reference=None, velocity_scale=None,
                 adjust_reference=False, filter_edges="reflect"):
        self.dt = positive(dt, "dt")
        q, qd, qdd, self._reference_key = _reference(reference, self.dt)
        n = self.n = q.shape[0]
        self.model_arm = _arm(direct_drive_arm() if model_arm is None else model_arm,
                              "model_arm", n)
        self.true_arm = _arm(_perturbed(self.model_arm) if true_arm is None else true_arm,
                             "true_arm", n)
        self.cutoff_hz = positive(cutoff_hz, "cutoff_hz")
        if self.cutoff_hz >= 0.5 / self.dt:
            raise ValueError(f"cutoff_hz = {self.cutoff_hz:g} Hz must be below the Nyquist "
                             f"frequency {0.5 / self.dt:g} Hz of dt = {self.dt:g} s")
        self.filter_order = count(filter_order, "filter_order", minimum=1)
        self.filter_edges = choice(filter_edges, "filter_edges", ZERO_PHASE_EDGES,
                                   fold_case=True)
        self.lowpass = ZeroPhaseLowPass(self.cutoff_hz, self.filter_order,
                                        edges=self.filter_edges)
        self.filter_on = choice(filter_on, "filter_on", _FILTER_ON, fold_case=True)
        if noise is DEFAULT_NOISE and n != 2:
            noise = _default_noise(n)
        self.noise = None if noise is None else per_joint(noise, "noise", 2 * n)
        self.seed = check_seed(seed)
        if kp is None or kd is None:
            # the 2-link defaults belong to direct_drive_arm; other arms get gains of the
            # same character (about 2 Hz, damping 0.65) from their own inertia
            auto_kp, auto_kd = ((DEFAULT_KP, DEFAULT_KD) if n == 2
                                else pd_gains(self.model_arm, q[:, 0]))
            kp = auto_kp if kp is None else kp
            kd = auto_kd if kd is None else kd
        self.kp, self.kd = per_joint(kp, "kp", n), per_joint(kd, "kd", n)
        scale = np.ones(n) if velocity_scale is None else per_joint(velocity_scale,
                                                                    "velocity_scale", n)
        if np.any(scale <= 0):
            raise ValueError(f"velocity_scale must be positive, got {scale}")
        self.velocity_scale = scale
        self.adjust_reference = boolean(adjust_reference, "adjust_reference")
        self.scale_estimate = np.ones(n)  # the velocity sensor's scale as the learner knows it
        self.q_d, self.qd_d, self.qdd_d = q, qd, qdd  # samples 0..N
        self.N = q.shape[1] - 1
        self.u0 = self.model_arm.inverse_dynamics(q[:, :-1], qd[:, :-1], qdd[:, :-1])  # eq. 19
        self.F_desired = self._model_torque(q, qd)

    def key(self) -> tuple:
        """A hashable description of the setting (for the gain cache)."""
        noise = None if self.noise is None else tuple(self.noise.tolist())
        return (repr(self.true_arm), repr(self.model_arm), self.dt, noise, self.seed,
                self.cutoff_hz, self.filter_order, self.filter_edges, self.filter_on,
                tuple(self.kp.tolist()), tuple(self.kd.tolist()), self._reference_key,
                tuple(self.velocity_scale.tolist()), self.adjust_reference)

    def filt(self, x):
        return self.lowpass.filter(x, self.dt)

    def filtered_states(self, q, qd):
        """Low-passed ``q``, ``qd`` and the differentiating filter's ``qdd`` (samples 0..N)."""
        qf, qdf = self.filt(q), self.filt(qd)
        return qf, qdf, self.filt(np.gradient(qdf, self.dt, axis=1))

    def _model_torque(self, q, qd, dynamics=None):
        """``F̂`` of filtered positions and velocities (samples 0..N), at samples 0..N-1.

        ``dynamics`` (q, qd, qdd -> tau) replaces the model arm's inverse dynamics.
        """
        dynamics = self.model_arm.inverse_dynamics if dynamics is None else dynamics
        return dynamics(*self.filtered_states(q, qd))[:, :-1]

    def trial(self, seed_offset: int = 0) -> ArmTrial:
        """A fresh trial of the true arm (the same seed draws the same noise).

        ``seed_offset`` > 0 draws another noise sequence of the same seed (the trial
        rebuilt after the reference adjustment).

        A velocity sensor reading ``s qd`` (:attr:`velocity_scale`) makes the PD loop's
        ``kd (r − s qd − w)`` equal to ``(s kd) (r / s − qd − w / s)``: the trial of the
        true state with those gains, reference and noise.  The velocity reference ``r``
        is ``ŝ qd_d`` in the sensor's units (:attr:`scale_estimate`, 1 until adjusted).
        """
        s, n = self.velocity_scale, self.n
        noise = self.noise
        if noise is not None:
            noise = np.concatenate([noise[:n], noise[n:] / s])
        reference = self.qd_d[:, :-1] * (self.scale_estimate / s)[:, None]
        seed = self.seed
        if seed_offset and seed is not None:
            seed = np.random.SeedSequence([seed, seed_offset])
        return ArmTrial(self.true_arm, self.q_d[:, :-1], reference, kp=self.kp,
                        kd=self.kd * s, dt=self.dt, noise=noise, seed=seed)

    def measured(self, run):
        """``run`` with the velocity sensor's reading, corrected by the learner's ``1 / ŝ``."""
        if np.all(self.velocity_scale == 1) and np.all(self.scale_estimate == 1):
            return run
        factor = (self.velocity_scale / self.scale_estimate)[:, None]
        return dataclasses.replace(run, qd_meas=factor * run.qd_meas)

    def estimate_scale(self, run) -> np.ndarray:
        """The velocity sensor's scale from one movement: its reading against the derivative
        of the position sensor, both low-passed, by least squares per joint."""
        reading = self.filt(self.velocity_scale[:, None] * run.qd_meas)
        rate = self.filt(np.gradient(self.filt(run.q_meas), self.dt, axis=1))
        return np.sum(reading * rate, axis=1) / np.sum(rate * rate, axis=1)

    def model_step(self, trial, u, run, dynamics=None, desired=None):
        """Eqs. 21–22, the model-based correction (``dynamics``: another ``F̂``, whose
        ``desired = F̂(q_d, qd_d, qdd_d)`` is then given too)."""
        desired = self.F_desired if desired is None else desired
        correction = desired - self._model_torque(run.q_meas, run.qd_meas, dynamics)
        if self.filter_on == "increment":
            return u + self.filt(run.tau_fb + correction)
        return self.filt(run.tau + correction)

    def arimoto_step(self, operator):
        law = UpdateLaw(operator, Q=self.lowpass)

        def step(trial, u, run):
            e = np.vstack([self.q_d - run.q_meas, self.qd_d - run.qd_meas])[:, 1:]
            if self.filter_on == "increment":  # Q(0 + L e): the filtered correction
                return u + law.update(trial, np.zeros_like(u), e)
            return law.update(trial, u, e)

        return step

    def learn(self, step, movements: int, observe=None) -> dict:
        """Run ``movements`` movements, learning with ``step`` between them.

        ``observe(k, run, rms)``, if given, sees each recorded movement before ``step``.
        """
        self.scale_estimate = np.ones(self.n)
        trial, u = self.trial(), self.u0
        rec: dict[str, list] = {k: [] for k in ("ff", "fb", "q", "qd", "qd_true")}
        diverged, first = False, None
        with np.errstate(over="ignore", invalid="ignore"):
            for k in range(movements):
                try:
                    raw = trial.run(u)
                except DivergenceError:  # the integration itself blew up
                    diverged = True
                    break
                run = self.measured(raw)
                rms = float(np.sqrt(np.mean((self.qd_d[:, 1:] - run.qd_meas[:, 1:]) ** 2)))
                first = rms if first is None else first
                if not np.isfinite(rms) or rms > DIVERGENCE_FACTOR * first:
                    diverged = True
                    break
                for key, val in (("ff", u), ("fb", run.tau_fb), ("q", run.q_meas[:, 1:]),
                                 ("qd", run.qd_meas[:, 1:]), ("qd_true", run.qd[:, 1:])):
                    rec[key].append(val)
                if k == 0 and self.adjust_reference and movements > 1:
                    # the reference adjustment: the velocity reference in the sensor's
                    # units, and the readings corrected, from the first movement on
                    self.scale_estimate = self.estimate_scale(raw)
                    trial = self.trial(seed_offset=1)
                    run = self.measured(raw)
                if observe is not None:
                    observe(k, run, rms)
                if k < movements - 1:
                    u = step(trial, u, run)
                    if not np.all(np.isfinite(u)):
                        diverged = True
                        break
        n, N = self.n, self.N
        return {"diverged": diverged,
                **{key: np.array(val, dtype=float).reshape(len(val), n, N)
                   for key, val in rec.items()}}


def _rms(errors: np.ndarray) -> np.ndarray:
    if not len(errors):
        return np.zeros(0)
    return np.sqrt(np.mean(errors.reshape(len(errors), -1) ** 2, axis=1))


#: Fractions of the stability limit ``g_max`` that :func:`arimoto_gains` scans.
DEFAULT_FRACTIONS = tuple(float(f) for f in np.geomspace(0.01, 0.95, 12))


_GAIN_CACHE: dict = {}


def _diagonal_eigenvalues(trial, operator, u) -> np.ndarray:
    """Eigenvalues ``(N, n)`` of ``(Kp + Kd/dt) h_1(t)``, the diagonal blocks of ``L J``."""
    if not isinstance(trial, ArmTrial):
        raise TypeError(f"trial must be an ilc.ArmTrial, got {type(trial).__name__}")
    parts = {PType: ("gain", None), DType: (None, "gain"), PDType: ("kp", "kd")}
    if type(operator) not in parts:
        raise TypeError(f"operator must be an ilc.PType, DType or PDType, got "
                        f"{type(operator).__name__}")
    shape = (trial.n_inputs, trial.n_outputs)
    Kp, Kd = (np.zeros(shape) if a is None else as_array(getattr(operator, a), f"operator {a}",
                                                         shape=shape)
              for a in parts[type(operator)])
    u, _ = as_signal(u, "u", trial.n_inputs, trial.N)
    _, B = trial.step_jacobians(u)  # B[t] = dy(t+1)/du(t) = h_1(t)
    return np.linalg.eigvals(np.einsum("ab,tbc->tac", Kp + Kd / trial.dt, B))


def arimoto_condition(trial, operator, u) -> tuple[float, float]:
    """Arimoto's stability condition of P-, D-, PD-type learning on the linearized trial.

    The lifted Jacobian ``J`` of the closed-loop trial at ``u`` is block lower
    triangular, and so is ``L`` of a P-, D- or PD-type operator; with ``Q = I`` the
    iteration ``I − L J`` has the eigenvalues of its diagonal blocks ``I − (Kp +
    Kd/dt) h_1(t)``, with ``h_1(t) = ∂y(t+1)/∂u(t)`` the first Markov block of the
    time-varying linearization at sample ``t`` (all equal for an LTI plant).  They
    come from :meth:`ilc.ArmTrial.step_jacobians` in O(N), without the dense ``J``.
    With ``μ`` their eigenvalues, ``|1 − g μ| < 1`` iff ``0 < g < 2 Re μ / |μ|²``.

    Parameters
    ----------
    trial : ArmTrial
        The trial map (its noise is not used).
    operator : PType, DType or PDType
        With ``(n, 2n)`` matrix gains.
    u : array_like, shape (n, N)
        The linearization point (feedforward torques).

    Returns
    -------
    spectral_radius : float
        ``max_t ρ(I − (Kp + Kd/dt) h_1(t))``: learning converges asymptotically iff ``< 1``.
    gain_limit : float
        ``g_max``: ``g * operator`` is stable for every ``0 < g < g_max`` (0 if some
        ``Re μ ≤ 0``).

    Raises
    ------
    TypeError, DimensionError
        If ``trial`` is not an ArmTrial, ``operator`` not P-, D- or PD-type, a gain
        not ``(n, 2n)`` or ``u`` not ``(n, N)``.

    Examples
    --------
    >>> import numpy as np, ilc
    >>> arm = ilc.PlanarArm([1.0], [1.0], [0.5], [0.0], gravity=0.0)
    >>> trial = ilc.ArmTrial(arm, np.zeros((1, 3)), np.zeros((1, 3)), kp=0.0, kd=0.0, dt=0.1)
    >>> rho, limit = arimoto_condition(trial, ilc.PType([[0.0, 1.25]]), np.zeros((1, 3)))
    >>> round(rho, 12), round(limit, 12)
    (0.5, 4.0)
    """
    mu = _diagonal_eigenvalues(trial, operator, u).ravel()
    limit = 0.0 if np.any(mu.real <= 0) else float(np.min(2.0 * mu.real / np.abs(mu) ** 2))
    return float(np.max(np.abs(1.0 - mu))), limit


@dataclass(frozen=True, eq=False, repr=False)
class ArimotoGains(Result):
    """Gains of P-, D- or PD-type learning and how they were chosen (:func:`arimoto_gains`).

    A :class:`~ilc._results.Result`: its performance sequence is :attr:`scan_errors`,
    one entry per scanned scale; ``plot()`` draws the scan with the chosen scale and
    the limit ``g_max``; ``to_frame()`` has one row per scanned scale.

    Attributes
    ----------
    family : str
        ``"p"``, ``"d"`` or ``"pd"``.
    kp, kd : numpy.ndarray, shape (n, 2n)
        The gains ``scale * kp_direction``, ``scale * kd_direction`` on ``[e_q; e_qd]``.
    scale : float
        The chosen ``g``.  For gains given as matrices ``scale`` and ``limit`` are
        ``nan``, the directions are the gains and the scan is empty.
    kp_direction, kd_direction : numpy.ndarray, shape (n, 2n)
        ``"p"``: ``[Kp_fb, Kd_fb]`` and 0; ``"d"``: 0 and ``[Kd_fb, M̄]``; ``"pd"``:
        ``[Kp_fb, 0]`` and ``[Kd_fb, M̄]``.
    limit : float
        ``g_max`` (:func:`arimoto_condition`) on the true arm linearized at ``tau_ff^0``.
    spectral_radius : float
        :func:`arimoto_condition` at the chosen gains.
    scales, scan_errors : numpy.ndarray
        The scanned ``g`` and the RMS velocity error (rad/s) each reached at movement
        ``scan_movements`` (``inf`` if it diverged).
    scan_movements : int
        Practice movements of each scan run.
    """

    family: str
    kp: np.ndarray
    kd: np.ndarray
    scale: float
    kp_direction: np.ndarray
    kd_direction: np.ndarray
    limit: float
    spectral_radius: float
    scales: np.ndarray
    scan_errors: np.ndarray
    scan_movements: int

    performance_name = "scan_errors"
    index_name = "scale"
    frame_columns = ("scales", "scan_errors")

    def _headline(self) -> str:
        return f"{self.family.upper()}-type, scale {self.scale:.4g} (limit {self.limit:.4g})"

    def _numbers(self) -> dict:
        return {"family": self.family, "scale": self.scale, "limit": self.limit,
                "spectral_radius": self.spectral_radius, "gain shape": self.kp.shape,
                "scanned scales": int(np.size(self.scales)),
                "scan_movements": self.scan_movements}

    def plot(self, ax: Axes | None = None, **kwargs: Any) -> Axes:
        """The scan: RMS velocity error reached against the scale, the choice and ``g_max``.

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ilc._plotting import legend_if_labelled, plot_sequence, reference_line

        ax = plot_sequence(np.where(np.isfinite(self.scan_errors), self.scan_errors, np.nan),
                           ax, x=self.scales, xlabel="scale g",
                           ylabel=f"RMS velocity error after\n{self.scan_movements} "
                                  "movements (rad/s)",
                           label=kwargs.pop("label", "scan"), **kwargs)
        if np.isfinite(self.scale):
            reference_line(ax, self.scale, f"chosen scale {self.scale:.3g}", vertical=True,
                           ls="-", color="0.2")
        if np.isfinite(self.limit):
            reference_line(ax, self.limit, f"limit g_max {self.limit:.3g}", vertical=True)
        legend_if_labelled(ax)
        return ax

    def __post_init__(self):
        freeze_fields(self)

    def operator(self):
        """The learning operator: ``PType(kp)``, ``DType(kd)`` or ``PDType(kp, kd)``."""
        return _make_operator(self.family, self.kp, self.kd)


def _make_operator(family, kp, kd):
    if family == "p":
        return PType(kp)
    return DType(kd) if family == "d" else PDType(kp, kd)


def _directions(task: _Task, family: str):
    """``(kp, kd)`` directions of a family: parts of ``Z = M̄ s² + Kd_fb s + Kp_fb``."""
    n = task.n
    kp_fb, kd_fb, zero = np.diag(task.kp), np.diag(task.kd), np.zeros((n, n))
    m_bar = task.model_arm.mass_matrix(task.q_d).mean(axis=2)
    d_dir = np.hstack([kd_fb, m_bar])
    if family == "p":
        return np.hstack([kp_fb, kd_fb]), np.zeros((n, 2 * n))
    if family == "d":
        return np.zeros((n, 2 * n)), d_dir
    return np.hstack([kp_fb, zero]), d_dir


def _scan(task: _Task, family: str, fractions, scan_movements: int) -> ArimotoGains:
    kp_dir, kd_dir = _directions(task, family)
    trial = task.trial()
    _, limit = arimoto_condition(trial, _make_operator(family, kp_dir, kd_dir), task.u0)
    if limit <= 0:
        raise ValueError(f"no positive {family!r}-type gain scale is stable on this arm (an "
                         "eigenvalue of (Kp + Kd/dt) h_1 has a non-positive real part)")
    scales = limit * np.asarray(fractions)
    errors = np.full(len(scales), np.inf)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DivergenceWarning)
        for i, g in enumerate(scales):
            step = task.arimoto_step(_make_operator(family, g * kp_dir, g * kd_dir))
            rec = task.learn(step, scan_movements + 1)
            if not rec["diverged"]:
                errors[i] = _rms(task.qd_d[None, :, 1:] - rec["qd"][-1:])[0]
    g = float(scales[int(np.argmin(errors))])
    rho, _ = arimoto_condition(trial, _make_operator(family, g * kp_dir, g * kd_dir), task.u0)
    return ArimotoGains(family, frozen(g * kp_dir), frozen(g * kd_dir), g, frozen(kp_dir),
                        frozen(kd_dir), float(limit), rho, frozen(scales), frozen(errors),
                        scan_movements)


def arimoto_gains(family, *, fractions=DEFAULT_FRACTIONS, scan_movements=3,
                  **setting) -> ArimotoGains:
    """Choose P-, D- or PD-type gains as well as their convergence condition allows.

    1. *Directions.*  With the PD feedback closed, a command error ``δτ`` makes the
       position error ``e`` of ``Z e = M ë + Kd_fb ė + Kp_fb e ≈ δτ``
       (``Kp_fb = diag(kp)``, ``Kd_fb = diag(kd)``).  The directions are parts of ``Z``
       with the model's mass matrix ``M̄`` averaged along the desired trajectory:
       P-type ``g [Kp_fb, Kd_fb]`` on ``[e_q; e_qd]`` (the torque the feedback makes
       of the error); D-type ``g [Kd_fb, M̄]`` on its derivative, ``g (Kd_fb ė + M̄ ë)``
       (Arimoto's ``Γ ≈ M`` on the acceleration error, plus the damping part);
       PD-type ``kp = g [Kp_fb, 0]``, ``kd = g [Kd_fb, M̄]``, so ``Δu = g Z e``: the
       inverse of the linearized closed loop with a constant inertia and without
       gravity, Coriolis or friction terms.
    2. *Condition.*  The true arm's closed-loop trial, linearized at ``tau_ff^0``
       (eq. 19), gives the asymptotically stable scales ``0 < g < g_max``
       (:func:`arimoto_condition`, from the first Markov blocks ``h_1(t)`` of the
       full horizon, Q = I).
    3. *Scan.*  For ``g = f g_max``, ``f`` in ``fractions``, the learning runs on the
       true arm (same seed and noise as the experiment) for ``scan_movements``
       practice movements; the ``g`` with the smallest RMS velocity error then wins.
       This is generous to the Arimoto operators: they are tuned on the true arm
       with practice that the model-based operator does not get.

    Results are cached per setting (unless ``seed`` is None).

    Parameters
    ----------
    family : {"p", "d", "pd"}
    fractions : sequence of float, default :data:`DEFAULT_FRACTIONS`
        Scanned fractions of ``g_max``, in ``(0, 1)``.
    scan_movements : int, default 3
        Practice movements per scanned gain (3: the fourth movement is compared).
    **setting
        The experiment: ``true_arm``, ``model_arm``, ``dt``, ``noise``, ``seed``,
        ``cutoff_hz``, ``kp``, ``kd``, ``filter_order``, ``filter_on``,
        ``filter_edges`` as in :func:`trajectory_learning`.

    Returns
    -------
    ArimotoGains

    Raises
    ------
    ValueError
        On an unknown family, fractions outside ``(0, 1)``, ``scan_movements < 1``,
        no stable gain, or an invalid setting (see :func:`trajectory_learning`).
    """
    family = choice(family, "family", ("p", "d", "pd"), fold_case=True)
    task = _Task(**setting)
    fr = as_array(fractions, "fractions", ndim=1)
    if fr.size == 0 or np.any((fr <= 0) | (fr >= 1)):
        raise ValueError(f"fractions must be a non-empty sequence in (0, 1), got {fr}")
    scan_movements = count(scan_movements, "scan_movements", minimum=1)
    if not isinstance(task.seed, int):  # None or a Generator: a new draw, not cached
        return _scan(task, family, fr, scan_movements)
    key = (family, task.key(), tuple(fr), scan_movements)
    if key not in _GAIN_CACHE:
        if len(_GAIN_CACHE) >= 64:
            _GAIN_CACHE.pop(next(iter(_GAIN_CACHE)))
        _GAIN_CACHE[key] = _scan(task, family, fr, scan_movements)
    return _GAIN_CACHE[key]


def _given_gains(family: str, gains, task: _Task) -> ArimotoGains:
    """User-given gains as an :class:`ArimotoGains`."""
    if isinstance(gains, ArimotoGains):
        if gains.family != family:
            raise ValueError(f"gains are for the {gains.family!r} family, not {family!r}")
        return gains
    n = task.n
    zero = np.zeros((n, 2 * n))
    if family == "pd":
        if not isinstance(gains, tuple | list) or len(gains) != 2:
            raise DimensionError(f"gains for 'pd' must be a pair (kp, kd) of ({n}, {2 * n}) "
                                 f"matrices, got {type(gains).__name__}")
        kp = as_array(gains[0], "gains kp", shape=(n, 2 * n))
        kd = as_array(gains[1], "gains kd", shape=(n, 2 * n))
    else:
        g = as_array(gains, "gains", shape=(n, 2 * n))
        kp, kd = (g, zero) if family == "p" else (zero, g)
    rho, _ = arimoto_condition(task.trial(), _make_operator(family, kp, kd), task.u0)
    empty = frozen(np.zeros(0))
    return ArimotoGains(family, frozen(kp), frozen(kd), np.nan, frozen(kp), frozen(kd),
                        np.nan, rho, empty, empty, 0)


#: The learning operators of :func:`trajectory_learning`.
OPERATORS = ("model", "p", "d", "pd")


@dataclass(frozen=True, eq=False, repr=False)
class TrajectoryResult(Result):
    """The movements of one trajectory-learning run (:func:`trajectory_learning`).

    A :class:`~ilc._results.Result`: its performance sequence is :attr:`error_norms`
    (RMS velocity error, rad/s), one entry per movement;
    ``first_below(0.005, relative=False)`` is the first movement below 0.005 rad/s;
    ``plot()`` draws the error per movement; ``to_frame()`` has one row per movement.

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
    dt, cutoff_hz, noise, seed, filter_on, filter_edges
        The setting (``noise``: the standard deviations ``(2n,)`` or ``None``).
    diverged : bool
        True if the run stopped early (``M`` smaller than asked) as its error diverged.
    refine_model : bool
        Whether the model was refined during practice (the fields below are then set,
        else ``None`` or empty).
    parameter_names : tuple of str
        Names of the base parameters ``pi`` (:class:`ilc.arm.regressor.InertialRegressor`).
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
    filter_edges: str = "reflect"
    refine_model: bool = False
    parameter_names: tuple = ()
    parameters: np.ndarray | None = None
    model_parameters: np.ndarray | None = None
    prior_parameters: np.ndarray | None = None
    true_parameters: np.ndarray | None = None
    refinements_adopted: np.ndarray | None = None
    refinement_status: tuple = ()
    predicted_errors: np.ndarray | None = None

    def __post_init__(self):
        freeze_fields(self)

    @property
    def movements(self) -> int:
        """Number of movements recorded."""
        return len(self.error_norms)

    def reduction(self, movement: int = -1) -> float:
        """``error_norms[0] / error_norms[movement]``: how much practice reduced the error.

        Raises
        ------
        ValueError
            If no movement was recorded (the run diverged in its first movement).
        """
        if not len(self.error_norms):
            raise ValueError("no movement was recorded: the run diverged in its first movement "
                             f"(dt = {self.dt:g} s); there is no error to reduce")
        return float(self.error_norms[0] / self.error_norms[movement])

    index_name = "movement"
    frame_columns = ("error_norms", "true_error_norms", "predicted_errors")

    def _headline(self) -> str:
        state = ("diverged in the first movement" if not len(self.error_norms) else
                 "diverged" if self.diverged else f"reduced {self.reduction():.3g}x")
        return f"{self.operator} operator{', refined model' if self.refine_model else ''}, {state}"

    def _numbers(self) -> dict:
        return {"movements": self.movements, "operator": self.operator,
                "joints x samples": self.desired_velocities.shape,
                "dt": self.dt,  # the errors are None when no movement was recorded
                "first RMS error (rad/s)": float(self.error_norms[0]) if self.movements else None,
                "final RMS error (rad/s)": float(self.error_norms[-1]) if self.movements else None,
                "diverged": self.diverged, "refine_model": self.refine_model}

    def plot(self, ax: Axes | None = None, **kwargs: Any) -> Axes:
        """RMS velocity error per movement, measured and noise-free (log scale).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ilc._plotting import plot_sequence

        labels = {"xlabel": "movement (0: the model's feedforward)",
                  "ylabel": "RMS velocity error (rad/s)"}
        ax = plot_sequence(self.error_norms, ax, label="measured", **labels, **kwargs)
        return plot_sequence(self.true_error_norms, ax, label="noise-free", **labels)


def trajectory_learning(operator="model", movements=4, *, true_arm=None, model_arm=None,
                        dt=1e-3, noise=DEFAULT_NOISE, seed=0, cutoff_hz=8.0, gains=None,
                        kp=None, kd=None, filter_order=2, filter_on="increment",
                        refine_model=False, reference=None, velocity_scale=None,
                        adjust_reference=False, filter_edges="reflect") -> TrajectoryResult:
    """Learn a joint trajectory (default: the Table 1 quintic) on an arm whose model is wrong.

    Any trajectory, any arm: ``reference`` is a :class:`~ilc.arm.trajectories.PointToPoint`
    or a sampled joint trajectory with its derivatives, and the arms may have any
    number of links (e.g. :func:`ilc.serial_link_arm`, three joints).

    The paper corrects an inconsistency between its velocity and position sensors.
    Here it is modelled as a scale error of the velocity sensor (``velocity_scale``:
    the sensor reads ``s qd``) and corrected by a reference adjustment
    (``adjust_reference``): from the first movement the sensor's scale ``ŝ`` is
    estimated against the differentiated position sensor, the velocity reference is
    then given in the sensor's units (``ŝ qd_d``) and the readings the learning uses
    are divided by ``ŝ``.  Without it, learning drives the *measured* velocity to
    ``qd_d`` and the true one to ``qd_d / s``; ``true_error_norms`` shows it.  (The
    paper's own procedure is not reproduced in detail; this is its effect on the
    simulated arm.)  By default the sensors are consistent.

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
    kp, kd : array_like, shape (n,), optional
        PD feedback gains; defaults :data:`~ilc.arm.model.DEFAULT_KP` and
        :data:`~ilc.arm.model.DEFAULT_KD` for two links, else
        :func:`ilc.arm.model.pd_gains` of the model arm at the start (2 Hz, damping 0.65).
    filter_order : int, default 2
        Butterworth order of each pass of the low-pass.
    filter_on : {"increment", "command"}, default "increment"
        Filter the learning increment or the whole next command (module docstring).
    filter_edges : {"reflect", "odd"}, default "reflect"
        The low-pass's treatment of the ends of the motion (``edges`` of
        :class:`ilc.ZeroPhaseLowPass`): ``"reflect"``, the package's default, is
        symmetric with ``‖Q‖₂ ≤ 1``; ``"odd"``, the :func:`scipy.signal.sosfiltfilt`
        padding of earlier releases, amplifies at the edges and makes learning with a
        friction model unstable at the start of the motion (module docstring).
    refine_model : bool, default False
        ``"model"`` only: refine the model's inertial and friction parameters by
        recursive least squares after each movement, adopting an estimate only if it
        passes the safeguard (:mod:`ilc.tasks.refinement`).
    reference : PointToPoint or tuple of array_like, optional
        The trajectory: a :class:`~ilc.arm.trajectories.PointToPoint` (sampled at
        ``dt``), or ``(q, qd, qdd)``, each ``(n, N+1)``, sampled at ``t_k = k dt``
        (``N + 1 >= 11``); default :data:`~ilc.arm.trajectories.TABLE1`.  ``n`` sets
        the number of links the arms must have.
    velocity_scale : float or array_like of shape (n,), optional
        Scale of the true velocity sensor (reads ``s qd``); default 1 (consistent).
    adjust_reference : bool, default False
        Estimate the sensor's scale from the first movement and adjust the velocity
        reference to it (see above).

    Returns
    -------
    TrajectoryResult

    Raises
    ------
    ValueError
        On an unknown operator, ``filter_on`` or ``filter_edges``, ``movements < 1``,
        ``dt <= 0``, ``cutoff_hz <= 0`` or at/above Nyquist, negative noise, gains for
        ``"model"``, ``refine_model=True`` for another operator; a DimensionError (a ValueError) on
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
    >>> bool(refined.error_norms[1] < 0.5 * res.error_norms[1])
    True
    """
    operator = choice(operator, "operator", OPERATORS, fold_case=True)
    movements = count(movements, "movements", minimum=1)
    boolean(refine_model, "refine_model")
    if refine_model and operator != "model":
        raise ValueError(f"refine_model applies to the 'model' operator only, not {operator!r}: "
                         "the P-, D- and PD-type operators have no model to refine")
    setting = {"true_arm": true_arm, "model_arm": model_arm, "dt": dt, "noise": noise,
               "seed": seed, "cutoff_hz": cutoff_hz, "kp": kp, "kd": kd,
               "reference": reference, "velocity_scale": velocity_scale,
               "adjust_reference": adjust_reference, "filter_order": filter_order,
               "filter_on": filter_on, "filter_edges": filter_edges}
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
        filter_on=task.filter_on, filter_edges=task.filter_edges, diverged=rec["diverged"],
        **({} if refiner is None else _refinement_fields(refiner)),
    )


def _refinement_fields(refiner) -> dict:
    """The :class:`TrajectoryResult` fields of a refined run."""
    r, reg = refiner.records, refiner.regressor
    true = refiner.true_parameters
    return {
        "refine_model": True, "parameter_names": reg.names,
        "parameters": frozen(np.reshape(r["estimate"], (-1, reg.n_parameters))),
        "model_parameters": frozen(np.reshape(r["model"], (-1, reg.n_parameters))),
        "prior_parameters": frozen(refiner.estimator.prior),
        "true_parameters": None if true is None else frozen(true),
        "refinements_adopted": np.array(r["adopted"], dtype=bool),
        "refinement_status": tuple(r["status"]),
        "predicted_errors": frozen(r["predicted"]),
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
    target = positive(target_rms, "target_rms")
    budget = count(budget, "budget", minimum=0)
    if "movements" in setting:
        raise TypeError("movements_to_reach runs budget + 1 movements; do not pass movements")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DivergenceWarning)
        res = trajectory_learning(operator, budget + 1, **setting)
    return res.first_below(target, relative=False)


def linearized_trials(horizon: int | None = None, **setting):
    """The closed-loop trial maps of the true and the model arm, linearized along Table 1.

    Both are linearized at the initial feedforward ``tau_ff^0`` of eq. 19 (CasADi
    automatic differentiation, :meth:`~ilc.ArmTrial.jacobian`) over the first
    ``horizon`` samples of the trajectory (all of it by default): lifted,
    time-varying systems from the feedforward torques ``(n, N)`` to the measured
    joint positions and velocities ``(2n, N)``, on which :func:`ilc.convergence`
    certifies a learning law.

    Parameters
    ----------
    horizon : int, optional
        Samples of the linearization (``2 <= horizon <= N``).
    **setting
        The experiment, as in :func:`trajectory_learning`.

    Returns
    -------
    true, model : LTVSystem
        The true arm's and the model arm's linearized trial maps.
    """
    task = _Task(**setting)
    N = task.N if horizon is None else count(horizon, "horizon", minimum=2)
    if N > task.N:
        raise ValueError(f"horizon must be at most the trajectory's {task.N} samples, got {N}")
    lifted = []
    for arm in (task.true_arm, task.model_arm):
        trial = ArmTrial(arm, task.q_d[:, :N], task.qd_d[:, :N], kp=task.kp, kd=task.kd,
                         dt=task.dt)
        lifted.append(trial.linearize(task.u0[:, :N]))
    return tuple(lifted)
