"""ilc — iterative learning control analysis.

Lifted systems, the model-based learning operator of Atkeson, Aboaf, McIntyre &
Reinkensmeyer (1988) beside Arimoto-style P-, D- and PD-type and modern
operators, update laws, trial simulation and convergence certificates.

The names below are grouped as the README presents them; each lives in one
subpackage (``ilc.core``, ``ilc.certificates``, ``ilc.arm.model``, ``ilc.tasks``,
``ilc.reporting``) and is re-exported here.

>>> import control as ct, ilc
>>> G = ilc.LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 0.1), N=50)
>>> ilc.convergence(G, ilc.UpdateLaw(ilc.ModelInverse(G))).verdict
'monotone'
"""

from ilc import tasks
from ilc._validate import (
    DimensionError,
    DivergenceWarning,
    ILCWarning,
    IllConditionedWarning,
    NotDiscreteError,
)
from ilc._version import __version__

# the planar arm
from ilc.arm import (
    TABLE1,
    ArmRun,
    ArmTrial,
    PlanarArm,
    PointToPoint,
    direct_drive_arm,
    quintic,
    serial_link_arm,
)

# certificates
from ilc.certificates import (
    ConvergenceReport,
    GainInterval,
    MonteCarloResult,
    NoiseCovariance,
    RobustMargin,
    WorstCase,
    converged_error_covariance,
    convergence,
    gain_interval,
    monte_carlo,
    parametric_worst_case,
    robust_margin,
    robustness_tradeoff,
)

# learning operators, Q filters, laws and simulation
from ilc.core import (
    DType,
    Gradient,
    ILCResult,
    Law,
    LiftedMatrix,
    LiftedSystem,
    LTIFilter,
    ModelInverse,
    NormOptimal,
    Operator,
    PDType,
    PType,
    UpdateLaw,
    ZeroPhaseLowPass,
    lift,
    markov_parameters,
    simulate,
    smooth_step,
    unlift,
)

# comparison tables
from ilc.reporting import compare

__all__ = [
    "TABLE1",
    "ArmRun",
    "ArmTrial",
    "ConvergenceReport",
    "DType",
    "DimensionError",
    "DivergenceWarning",
    "GainInterval",
    "Gradient",
    "ILCResult",
    "ILCWarning",
    "IllConditionedWarning",
    "LTIFilter",
    "Law",
    "LiftedMatrix",
    "LiftedSystem",
    "ModelInverse",
    "MonteCarloResult",
    "NoiseCovariance",
    "NormOptimal",
    "NotDiscreteError",
    "Operator",
    "PDType",
    "PType",
    "PlanarArm",
    "PointToPoint",
    "RobustMargin",
    "UpdateLaw",
    "WorstCase",
    "ZeroPhaseLowPass",
    "__version__",
    "compare",
    "converged_error_covariance",
    "convergence",
    "direct_drive_arm",
    "gain_interval",
    "lift",
    "markov_parameters",
    "monte_carlo",
    "parametric_worst_case",
    "quintic",
    "robust_margin",
    "robustness_tradeoff",
    "serial_link_arm",
    "simulate",
    "smooth_step",
    "tasks",
    "unlift",
]
