"""Arimoto-style P-, D- and PD-type learning on the arm: the stability condition and the gains.

The comparison operators of :func:`ilc.tasks.trajectory.trajectory_learning`:
:func:`arimoto_condition` is the closed-form asymptotic stability condition on the
linearised closed-loop trial and :func:`arimoto_gains` chooses gains within it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..arm_trial import ArmTrial
from ..operators import DType, PDType, PType
from ..signals import DimensionError, DivergenceWarning, as_array, as_signal
from .trajectory_setting import _choice, _count, _frozen, _rms, _Task

__all__ = ["DEFAULT_FRACTIONS", "ArimotoGains", "arimoto_condition", "arimoto_gains"]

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
    """Arimoto's stability condition of P-, D-, PD-type learning on the linearised trial.

    The lifted Jacobian ``J`` of the closed-loop trial at ``u`` is block lower
    triangular, and so is ``L`` of a P-, D- or PD-type operator; with ``Q = I`` the
    iteration ``I − L J`` has the eigenvalues of its diagonal blocks ``I − (Kp +
    Kd/dt) h_1(t)``, with ``h_1(t) = ∂y(t+1)/∂u(t)`` the first Markov block of the
    time-varying linearisation at sample ``t`` (all equal for an LTI plant).  They
    come from :meth:`ilc.ArmTrial.step_jacobians` in O(N), without the dense ``J``.
    With ``μ`` their eigenvalues, ``|1 − g μ| < 1`` iff ``0 < g < 2 Re μ / |μ|²``.

    Parameters
    ----------
    trial : ArmTrial
        The trial map (its noise is not used).
    operator : PType, DType or PDType
        With ``(n, 2n)`` matrix gains.
    u : array_like, shape (n, N)
        The linearisation point (feedforward torques).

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


@dataclass(frozen=True, eq=False)
class ArimotoGains:
    """Gains of P-, D- or PD-type learning and how they were chosen (:func:`arimoto_gains`).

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
        ``g_max`` (:func:`arimoto_condition`) on the true arm linearised at ``tau_ff^0``.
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
    return ArimotoGains(family, _frozen(g * kp_dir), _frozen(g * kd_dir), g, _frozen(kp_dir),
                        _frozen(kd_dir), float(limit), rho, _frozen(scales), _frozen(errors),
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
       inverse of the linearised closed loop with a constant inertia and without
       gravity, Coriolis or friction terms.
    2. *Condition.*  The true arm's closed-loop trial, linearised at ``tau_ff^0``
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
        ``cutoff_hz``, ``kp``, ``kd``, ``filter_order``, ``filter_on`` as in
        :func:`trajectory_learning`.

    Returns
    -------
    ArimotoGains

    Raises
    ------
    ValueError
        On an unknown family, fractions outside ``(0, 1)``, ``scan_movements < 1``,
        no stable gain, or an invalid setting (see :func:`trajectory_learning`).
    """
    family = _choice(family, "family", ("p", "d", "pd"))
    task = _Task(**setting)
    fr = as_array(fractions, "fractions", ndim=1)
    if fr.size == 0 or np.any((fr <= 0) | (fr >= 1)):
        raise ValueError(f"fractions must be a non-empty sequence in (0, 1), got {fr}")
    scan_movements = _count(scan_movements, "scan_movements", 1)
    if task.seed is None:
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
    empty = _frozen(np.zeros(0))
    return ArimotoGains(family, _frozen(kp), _frozen(kd), np.nan, _frozen(kp), _frozen(kd),
                        np.nan, rho, empty, empty, 0)
