"""Learning operators ``L`` and Q filters, in lifted form and matrix-free.

Every operator is a small frozen dataclass with one job.  Applied to a trial
it needs the trial's lifted system ``G`` (for ``N``, the sample time, the
window's delay and the signal sizes); ``op.bind(G)`` precomputes what the
operator needs for that ``G`` once and caches it.  For a given ``G`` each
operator offers ``apply``, ``apply_adjoint``, ``linear_operator``, ``matrix``
(the dense reference) and ``frequency_response`` (``None`` unless LTI).

* :mod:`~ilc.core.operators.base`: the :class:`Operator` base class and the
  checks shared by operators and laws;
* :mod:`~ilc.core.operators.arimoto`: :class:`PType`, :class:`DType`, :class:`PDType`;
* :mod:`~ilc.core.operators.model`: :class:`ModelInverse` (the model-based
  operator ``L = gain * Ĝ⁻¹``) and :class:`Gradient` (``L = step * Ĝᵀ``);
* :mod:`~ilc.core.operators.inversion`: stable and least-squares inversion of
  non-minimum-phase and long models;
* :mod:`~ilc.core.operators.filters`: :class:`ZeroPhaseLowPass` and :class:`LTIFilter`;
* :mod:`~ilc.core.operators.user`: :class:`UserOperator`, from a user's matrix,
  LinearOperator or pair of callables.
"""

from ilc.core.operators.arimoto import DType, PDType, PType
from ilc.core.operators.base import Operator
from ilc.core.operators.filters import LTIFilter, ZeroPhaseLowPass
from ilc.core.operators.model import Gradient, ModelInverse
from ilc.core.operators.user import UserOperator

__all__ = [
    "DType",
    "Gradient",
    "LTIFilter",
    "ModelInverse",
    "Operator",
    "PDType",
    "PType",
    "UserOperator",
    "ZeroPhaseLowPass",
]
