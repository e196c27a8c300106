"""Learning on any nonlinear CasADi dynamics.

* :mod:`~ilc.nonlinear.trial`: :class:`NonlinearTrial`, the trial map of any
  CasADi dynamics with its Jacobian products and time-varying linearisation;
* :mod:`~ilc.nonlinear.newton`: :class:`NewtonILC`, damped Gauss–Newton learning
  on the model linearised along the last trial (matrix-free);
* :mod:`~ilc.nonlinear.optimal`: :class:`OptimalNonlinearILC`, a correction
  estimate and a constrained tracking NLP per trial (IPOPT);
* :mod:`~ilc.nonlinear.examples`: the pendulum swing-up.
"""

from ilc.nonlinear.examples import PendulumSwingUp, pendulum_swing_up
from ilc.nonlinear.linearized import AffineLaw
from ilc.nonlinear.newton import NewtonILC, UpdateRecord
from ilc.nonlinear.optimal import OptimalNonlinearILC
from ilc.nonlinear.trial import NonlinearTrial

__all__ = [
    "AffineLaw",
    "NewtonILC",
    "NonlinearTrial",
    "OptimalNonlinearILC",
    "PendulumSwingUp",
    "UpdateRecord",
    "pendulum_swing_up",
]
