"""Learning on any nonlinear CasADi dynamics.

* :mod:`~ilc.nonlinear.trial`: :class:`NonlinearTrial`, the trial map of any
  CasADi dynamics with its Jacobian products and time-varying linearization;
* :mod:`~ilc.nonlinear.correction`: making the model reproduce the last trial
  (input or output correction), and the tracking NLP (IPOPT);
* :mod:`~ilc.nonlinear.newton`: :class:`NewtonILC`, globalised Gauss–Newton
  learning on the corrected model linearized along the last trial;
* :mod:`~ilc.nonlinear.projection`: the feedback projection its line search runs along;
* :mod:`~ilc.nonlinear.sparse_step`: the (bounded) step as a sparse problem in the states;
* :mod:`~ilc.nonlinear.optimal`: :class:`OptimalNonlinearILC`, a correction
  estimate and a constrained tracking NLP per trial (IPOPT);
* :mod:`~ilc.nonlinear.examples`: the pendulum swing-up, with and without feedback.
"""

from ilc.nonlinear.examples import PendulumSwingUp, open_loop_swing_up, pendulum_swing_up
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
    "open_loop_swing_up",
    "pendulum_swing_up",
]
