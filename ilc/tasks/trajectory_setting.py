"""The setting of the trajectory-learning experiment (:mod:`ilc.tasks.trajectory`).

:class:`_Task` validates an experiment's arms, sample time, filter, noise and seed,
samples the Table 1 quintic and runs the movements of a learning run; the learning
operators (:mod:`ilc.tasks.trajectory`, :mod:`ilc.tasks.arimoto`,
:mod:`ilc.tasks.refinement`) plug into :meth:`_Task.learn` as a step function.
"""

from __future__ import annotations

import numbers
from types import MappingProxyType

import numpy as np

from ..arm import DEFAULT_KD, DEFAULT_KP, PlanarArm, _per_joint, direct_drive_arm
from ..arm_trial import ArmTrial
from ..laws import UpdateLaw
from ..operators import ZeroPhaseLowPass
from ..signals import DimensionError, as_array
from ..trajectories import TABLE1

__all__ = ["DEFAULT_NOISE", "DIVERGENCE_FACTOR", "TRUE_ARM_ERRORS"]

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
    """The default true arm: ``model`` with :data:`TRUE_ARM_ERRORS` applied."""
    e = TRUE_ARM_ERRORS
    return PlanarArm(model.lengths, model.masses * e["masses"], model.com * e["com"],
                     model.inertias * e["inertias"], gravity=model.gravity,
                     viscous=e["viscous"], coulomb=e["coulomb"])


# -- the task -------------------------------------------------------------------------


def _positive(value, name: str) -> float:
    v = float(as_array(value, name, shape=()))
    if not v > 0:
        raise ValueError(f"{name} must be positive, got {v!r}")
    return v


def _count(value, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _choice(value, name: str, allowed) -> str:
    if not isinstance(value, str) or value.lower() not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}, got {value!r}")
    return value.lower()


def _arm(arm, name: str, n: int) -> PlanarArm:
    if not isinstance(arm, PlanarArm):
        raise TypeError(f"{name} must be a PlanarArm, got {type(arm).__name__}")
    if arm.n != n:
        raise DimensionError(f"{name} must have {n} links for the Table 1 trajectory, "
                             f"got {arm.n}")
    return arm


class _Task:
    """The validated setting of an experiment: arms, trajectory, filter, noise, seed."""

    def __init__(self, true_arm=None, model_arm=None, dt=1e-3, noise=DEFAULT_NOISE, seed=0,
                 cutoff_hz=8.0, kp=DEFAULT_KP, kd=DEFAULT_KD, filter_order=2,
                 filter_on="increment"):
        n = self.n = TABLE1.n
        self.model_arm = _arm(direct_drive_arm() if model_arm is None else model_arm,
                              "model_arm", n)
        self.true_arm = _arm(_perturbed(self.model_arm) if true_arm is None else true_arm,
                             "true_arm", n)
        self.dt = _positive(dt, "dt")
        if self.dt > TABLE1.duration / 10:
            raise ValueError(f"dt = {self.dt:g} s is too coarse for the {TABLE1.duration} s "
                             "trajectory (at most a tenth of it)")
        self.cutoff_hz = _positive(cutoff_hz, "cutoff_hz")
        if self.cutoff_hz >= 0.5 / self.dt:
            raise ValueError(f"cutoff_hz = {self.cutoff_hz:g} Hz must be below the Nyquist "
                             f"frequency {0.5 / self.dt:g} Hz of dt = {self.dt:g} s")
        self.filter_order = _count(filter_order, "filter_order", 1)
        self.lowpass = ZeroPhaseLowPass(self.cutoff_hz, self.filter_order)
        self.filter_on = _choice(filter_on, "filter_on", _FILTER_ON)
        self.noise = None if noise is None else _per_joint(noise, "noise", 2 * n)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral)):
            raise TypeError(f"seed must be an integer or None, got {type(seed).__name__}")
        self.seed = seed
        self.kp, self.kd = _per_joint(kp, "kp", n), _per_joint(kd, "kd", n)
        _, q, qd, qdd = TABLE1.sample(self.dt)
        self.q_d, self.qd_d, self.qdd_d = q, qd, qdd  # samples 0..N
        self.N = q.shape[1] - 1
        self.u0 = self.model_arm.inverse_dynamics(q[:, :-1], qd[:, :-1], qdd[:, :-1])  # eq. 19
        self.F_desired = self._model_torque(q, qd)

    def key(self) -> tuple:
        """A hashable description of the setting (for the gain cache)."""
        noise = None if self.noise is None else tuple(self.noise.tolist())
        return (repr(self.true_arm), repr(self.model_arm), self.dt, noise, self.seed,
                self.cutoff_hz, self.filter_order, self.filter_on, tuple(self.kp.tolist()),
                tuple(self.kd.tolist()))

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

    def trial(self) -> ArmTrial:
        """A fresh trial of the true arm (the same seed draws the same noise)."""
        return ArmTrial(self.true_arm, self.q_d[:, :-1], self.qd_d[:, :-1], kp=self.kp,
                        kd=self.kd, dt=self.dt, noise=self.noise, seed=self.seed)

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
        trial, u = self.trial(), self.u0
        rec = {k: [] for k in ("ff", "fb", "q", "qd", "qd_true")}
        diverged, first = False, None
        with np.errstate(over="ignore", invalid="ignore"):
            for k in range(movements):
                run = trial.run(u)
                rms = float(np.sqrt(np.mean((self.qd_d[:, 1:] - run.qd_meas[:, 1:]) ** 2)))
                first = rms if first is None else first
                if not np.isfinite(rms) or rms > DIVERGENCE_FACTOR * first:
                    diverged = True
                    break
                for key, val in (("ff", u), ("fb", run.tau_fb), ("q", run.q_meas[:, 1:]),
                                 ("qd", run.qd_meas[:, 1:]), ("qd_true", run.qd[:, 1:])):
                    rec[key].append(val)
                if observe is not None:
                    observe(k, run, rms)
                if k < movements - 1:
                    u = step(trial, u, run)
                    if not np.all(np.isfinite(u)):
                        diverged = True
                        break
        return {"diverged": diverged, **{key: np.array(val) for key, val in rec.items()}}


def _rms(errors: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(errors.reshape(len(errors), -1) ** 2, axis=1))


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a
