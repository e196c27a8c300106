"""ilc — iterative learning control analysis.

Lifted systems, the model-based learning operator of Atkeson, Aboaf, McIntyre &
Reinkensmeyer (1988) beside Arimoto-style P-, D- and PD-type and modern
operators, update laws, trial simulation and convergence certificates.

>>> import control as ct, ilc
>>> G = ilc.LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 0.1), N=50)
>>> ilc.convergence(G, ilc.UpdateLaw(ilc.ModelInverse(G))).verdict
'monotone'
"""

from . import examples, plot, tasks
from .arm import ArmRun, ArmTrial, PlanarArm, direct_drive_arm
from .bounds import ConvergenceReport, GainInterval, convergence, gain_interval
from .compare import compare
from .laws import Law, NormOptimal, UpdateLaw
from .lifted import LiftedMatrix, LiftedSystem, markov_parameters
from .noise import converged_error_covariance, monte_carlo
from .operators import (
    DType,
    Gradient,
    LTIFilter,
    ModelInverse,
    Operator,
    PDType,
    PType,
    ZeroPhaseLowPass,
)
from .robust import parametric_worst_case, robust_margin, robustness_tradeoff
from .signals import (
    DimensionError,
    DivergenceWarning,
    IllConditionedWarning,
    NotDiscreteError,
    lift,
    unlift,
)
from .simulate import ILCResult, simulate
from .trajectories import TABLE1, PointToPoint, quintic

__version__ = "0.1.0"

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
    "IllConditionedWarning",
    "LTIFilter",
    "Law",
    "LiftedMatrix",
    "LiftedSystem",
    "ModelInverse",
    "NormOptimal",
    "NotDiscreteError",
    "Operator",
    "PDType",
    "PType",
    "PlanarArm",
    "PointToPoint",
    "UpdateLaw",
    "ZeroPhaseLowPass",
    "compare",
    "converged_error_covariance",
    "convergence",
    "direct_drive_arm",
    "examples",
    "gain_interval",
    "lift",
    "markov_parameters",
    "monte_carlo",
    "parametric_worst_case",
    "plot",
    "quintic",
    "robust_margin",
    "robustness_tradeoff",
    "simulate",
    "tasks",
    "unlift",
]
