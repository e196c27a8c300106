"""What can be proven before a trial is run.

* :mod:`~ilc.certificates.bounds`: :func:`convergence` and its
  :class:`ConvergenceReport` (spectral radius, monotone bounds, transient
  growth, converged error, the verdict);
* :mod:`~ilc.certificates.frequency`: the frequency-domain curve and bound;
* :mod:`~ilc.certificates.matrix_free`: Lanczos, Arnoldi and power paths for
  long trials;
* :mod:`~ilc.certificates.gains`: the gains that keep P- and D-type learning
  stable and monotone;
* :mod:`~ilc.certificates.robust`: margins under model uncertainty and
  parametric worst cases;
* :mod:`~ilc.certificates.noise`: the converged error covariance and Monte Carlo.
"""

from ilc.certificates.bounds import (
    ConvergenceReport,
    certificate_tolerances,
    convergence,
    estimated_cost,
)
from ilc.certificates.frequency import (
    frequency_bound,
    iteration_frequency_response,
    singular_frequencies,
)
from ilc.certificates.gains import GainInterval, gain_interval
from ilc.certificates.noise import (
    MonteCarloResult,
    NoiseCovariance,
    converged_error_covariance,
    monte_carlo,
)
from ilc.certificates.robust import (
    RobustMargin,
    WorstCase,
    parametric_worst_case,
    robust_margin,
    robustness_tradeoff,
)

__all__ = [
    "ConvergenceReport",
    "GainInterval",
    "MonteCarloResult",
    "NoiseCovariance",
    "RobustMargin",
    "WorstCase",
    "certificate_tolerances",
    "converged_error_covariance",
    "convergence",
    "estimated_cost",
    "frequency_bound",
    "gain_interval",
    "iteration_frequency_response",
    "monte_carlo",
    "parametric_worst_case",
    "robust_margin",
    "robustness_tradeoff",
    "singular_frequencies",
]
