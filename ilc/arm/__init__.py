"""The planar rigid-body arm: model, trial map, inertial regressor, trajectories.

* :mod:`~ilc.arm.model`: :class:`PlanarArm`, an n-link arm in CasADi
  (kinematics, eq. 18 inverse dynamics, forward dynamics, friction);
* :mod:`~ilc.arm.trial`: :class:`ArmTrial`, one trial under digital PD feedback
  as one ``mapaccum`` call, with its Jacobian by automatic differentiation;
* :mod:`~ilc.arm.regressor`: the dynamics linear in the inertial parameters,
  and recursive least squares;
* :mod:`~ilc.arm.trajectories`: :func:`quintic`, :class:`PointToPoint` and
  :data:`TABLE1`, the paper's test trajectory.
"""

from ilc.arm.model import PlanarArm, direct_drive_arm, pd_gains, serial_link_arm
from ilc.arm.regressor import InertialRegressor, RecursiveLeastSquares
from ilc.arm.trajectories import TABLE1, PointToPoint, quintic
from ilc.arm.trial import ArmRun, ArmTrial

__all__ = [
    "TABLE1",
    "ArmRun",
    "ArmTrial",
    "InertialRegressor",
    "PlanarArm",
    "PointToPoint",
    "RecursiveLeastSquares",
    "direct_drive_arm",
    "pd_gains",
    "quintic",
    "serial_link_arm",
]
