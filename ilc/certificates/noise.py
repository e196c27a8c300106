"""Measurement noise and trial-varying disturbances: predicted covariance and Monte Carlo.

With measurement noise ``n_k`` and a trial-varying output disturbance ``w_k``
(white across trials and samples, standard deviations ``σ_n`` and ``σ_w``), a law
``u_{k+1} = A_u u_k + B_e e_k`` learns from ``e_k = y_d − d − G u_k − w_k − n_k``.
The input's deviation from its noise-free limit obeys

    δu_{k+1} = T δu_k − B_e (w_k + n_k),        T = A_u − B_e G,

so, if ``ρ(T) < 1``, its covariance converges to the solution ``P`` of the discrete
Lyapunov equation ``P = T P Tᵀ + (σ_w² + σ_n²) B_e B_eᵀ``, and the true error
``e_k = y_d − d − G u_k − w_k`` to the covariance

    Σ_e = G P Gᵀ + σ_w² I.

:func:`converged_error_covariance` computes ``Σ_e`` from the lifted model;
:func:`monte_carlo` estimates it by simulation, in parallel over processes and
reproducible for a given seed whatever the number of processes.  The ratio
``sqrt(trace Σ_e / (N ny)) / sqrt(σ_w² + σ_n²)`` (:attr:`NoiseCovariance.noise_gain`)
says how much a law amplifies noise: learning from every trial's noise with a
high gain (the P- and D-type operators of Arimoto) costs accuracy.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from ilc._results import Result
from ilc._typing import ArrayLike, Axes
from ilc._validate import as_signal, count, freeze_fields, non_negative, spawn_seeds
from ilc.core.laws.base import Law, check_law
from ilc.core.lifted import Lifted
from ilc.core.operators.base import check_lifted

__all__ = [
    "MonteCarloResult",
    "NoiseCovariance",
    "converged_error_covariance",
    "monte_carlo",
]


class _ErrorStatistics(Result):
    """Shared protocol of the predicted and the sampled converged-error statistics."""

    error_covariance: np.ndarray

    performance_name = "error_std"
    index_name = "sample"
    frame_columns = ("error_std",)

    @property
    def error_std(self) -> np.ndarray:
        """Standard deviation of every entry of the lifted error ``(N*ny,)``, time-major."""
        return np.sqrt(np.clip(np.diag(self.error_covariance), 0.0, None))

    def plot(self, ax: Axes | None = None, **kwargs: Any) -> Axes:
        """The standard deviation of the converged error at each sample.

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ilc._plotting import plot_sequence

        return plot_sequence(self.error_std, ax, xlabel="sample (lifted, time-major)",
                             ylabel="error standard deviation", log=False, marker=None,
                             **kwargs)


@dataclass(frozen=True, repr=False)
class NoiseCovariance(_ErrorStatistics):
    """Stationary covariance of the true error under noise (see the module text).

    A :class:`~ilc._results.Result`: its performance sequence is :attr:`error_std`,
    the error's standard deviation per lifted sample; ``plot()`` draws it.

    Attributes
    ----------
    error_covariance : numpy.ndarray
        ``Σ_e`` ``(N*ny, N*ny)``, time-major.
    input_covariance : numpy.ndarray
        ``P`` ``(N*nu, N*nu)``.
    noise_std, disturbance_std : float
        ``σ_n`` and ``σ_w``.
    """

    error_covariance: np.ndarray
    input_covariance: np.ndarray
    noise_std: float
    disturbance_std: float

    def __post_init__(self):
        freeze_fields(self)

    @property
    def error_rms(self) -> float:
        """``sqrt(trace Σ_e / (N ny))``: the RMS of the true error at convergence."""
        return float(np.sqrt(np.trace(self.error_covariance) / len(self.error_covariance)))

    @property
    def noise_gain(self) -> float:
        """:attr:`error_rms` divided by ``sqrt(σ_w² + σ_n²)``."""
        return self.error_rms / float(np.hypot(self.noise_std, self.disturbance_std))

    def _headline(self) -> str:
        return f"converged error RMS {self.error_rms:.4g}"

    def _numbers(self) -> dict:
        return {"samples": len(self.error_covariance), "noise_std": self.noise_std,
                "disturbance_std": self.disturbance_std, "error_rms": self.error_rms,
                "noise_gain": self.noise_gain}


def converged_error_covariance(G: Lifted, law: Law, *, noise: float = 0.0,
                               trial_disturbance: float = 0.0) -> NoiseCovariance:
    """Predicted stationary covariance of the true error of ``law`` on ``G`` under noise.

    Parameters
    ----------
    G : LiftedSystem or LiftedMatrix
        The true plant.
    law : Law
        The update law.
    noise : float
        ``σ_n``: standard deviation of the white measurement noise.
    trial_disturbance : float
        ``σ_w``: standard deviation of the white trial-varying output disturbance.

    Returns
    -------
    NoiseCovariance

    Raises
    ------
    ValueError
        If the learning iteration is not asymptotically stable (no stationary
        covariance exists), or a standard deviation is negative.

    Examples
    --------
    With the exact model inverse and measurement noise only, the next input
    cancels the whole measured error, noise included: the true error of the next
    trial is the last trial's noise, ``Σ_e = σ_n² I``.

    >>> import control as ct, ilc
    >>> G = ilc.LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 0.1), N=20)
    >>> cov = converged_error_covariance(G, ilc.UpdateLaw(ilc.ModelInverse(G)), noise=0.1)
    >>> round(cov.noise_gain, 10)
    1.0
    """
    check_lifted(G)
    check_law(law)
    sn, sw = non_negative(noise, "noise"), non_negative(trial_disturbance, "trial_disturbance")
    Au, Be = law.affine(G)
    Gm = G.matrix
    T = Au - Be @ Gm
    rho = np.max(np.abs(np.linalg.eigvals(T)))
    if rho >= 1:
        raise ValueError(f"the learning iteration is not asymptotically stable (spectral radius "
                         f"{rho:.4g} >= 1): the error under noise has no stationary covariance")
    P = sla.solve_discrete_lyapunov(T, (sn**2 + sw**2) * Be @ Be.T)
    P = 0.5 * (P + P.T)
    Se = Gm @ P @ Gm.T + sw**2 * np.eye(Gm.shape[0])
    return NoiseCovariance(Se, P, sn, sw)


@dataclass(frozen=True, repr=False)
class MonteCarloResult(_ErrorStatistics):
    """Monte Carlo estimate of the converged error's statistics.

    A :class:`~ilc._results.Result`: like :class:`NoiseCovariance`, its performance
    sequence is :attr:`error_std` and ``plot()`` draws it (the two compare directly).

    Attributes
    ----------
    final_errors : numpy.ndarray
        ``(runs, ny, N)``: the true error of the last trial of every run.
    error_covariance : numpy.ndarray
        Sample covariance of the lifted final errors about their mean, ``(N*ny, N*ny)``.
    mean_error : numpy.ndarray
        ``(ny, N)``.
    """

    final_errors: np.ndarray
    error_covariance: np.ndarray
    mean_error: np.ndarray

    def __post_init__(self):
        freeze_fields(self)

    @property
    def error_rms(self) -> float:
        """RMS of the final errors' deviation from their mean."""
        return float(np.sqrt(np.trace(self.error_covariance) / len(self.error_covariance)))

    def _headline(self) -> str:
        return f"{len(self.final_errors)} runs, final error RMS {self.error_rms:.4g}"

    def _numbers(self) -> dict:
        return {"runs": len(self.final_errors), "samples": len(self.error_covariance),
                "error_rms": self.error_rms,
                "mean error norm": float(np.linalg.norm(self.mean_error))}


#: The experiment of the running :func:`monte_carlo` call, inherited by forked workers
#: (python-control systems cannot be pickled, so workers are forked, not spawned).
_EXPERIMENT: tuple | None = None


def _one_run(seed):
    from ilc.core.simulation import simulate

    G, law, reference, trials, noise, wstd = _EXPERIMENT
    res = simulate(G, law, reference, trials, noise=noise or None,
                   trial_disturbance=wstd or None, seed=seed)
    return res.true_errors[-1]


def monte_carlo(G: Lifted, law: Law, reference: ArrayLike, *, trials: int, runs: int,
                noise: float = 0.0, trial_disturbance: float = 0.0, seed: int | None = 0,
                n_jobs: int = 1) -> MonteCarloResult:
    """Estimate the converged error's covariance by ``runs`` independent noisy simulations.

    Each run simulates ``trials`` learning updates with its own noise stream,
    the streams spawned from ``numpy.random.SeedSequence(seed)``; the result
    depends on ``seed`` only, not on ``n_jobs``.

    Parameters
    ----------
    G, law, reference
        As for :func:`ilc.core.simulation`.
    trials : int
        Learning updates per run (enough to reach the stationary regime).
    runs : int
        Number of runs (at least 2).
    noise, trial_disturbance : float
        Standard deviations ``σ_n`` and ``σ_w``.
    seed : int
        Seed of the whole experiment.
    n_jobs : int, default 1
        Worker processes; 1 runs in this process.  Workers are forked (POSIX),
        inheriting the plant and the law.

    Returns
    -------
    MonteCarloResult
    """
    check_lifted(G)
    check_law(law)
    ref, _ = as_signal(reference, "reference", G.n_outputs, G.N)
    sn, sw = non_negative(noise, "noise"), non_negative(trial_disturbance, "trial_disturbance")
    trials = count(trials, "trials")
    runs = count(runs, "runs", minimum=2)
    n_jobs = count(n_jobs, "n_jobs", minimum=1)
    seeds = spawn_seeds(seed, runs)
    global _EXPERIMENT
    _EXPERIMENT = (G, law, ref, trials, sn, sw)
    try:
        if n_jobs == 1:
            finals = [_one_run(s) for s in seeds]
        else:
            ctx = mp.get_context("fork")
            with cf.ProcessPoolExecutor(max_workers=int(n_jobs), mp_context=ctx) as pool:
                finals = list(pool.map(_one_run, seeds,
                                       chunksize=max(1, runs // (4 * n_jobs))))
    finally:
        _EXPERIMENT = None
    E = np.array(finals)
    V = E.transpose(0, 2, 1).reshape(runs, -1)  # lifted, time-major
    return MonteCarloResult(E, np.cov(V, rowvar=False), E.mean(axis=0))
