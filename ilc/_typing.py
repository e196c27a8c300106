"""Type aliases of the package's public signatures.

python-control, CasADi and matplotlib ship no type information the checker
uses, so their objects appear as the aliases below (documented, not checked).
"""

from __future__ import annotations

from typing import Any, Protocol, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "LTI",
    "ArrayLike",
    "Axes",
    "FloatArray",
    "Seed",
    "Trial",
]

#: A float array.
FloatArray: TypeAlias = NDArray[np.float64]

#: A python-control LTI system (``control.StateSpace`` or ``control.TransferFunction``).
LTI: TypeAlias = Any

#: A matplotlib Axes.
Axes: TypeAlias = Any

#: A random seed: ``None``, an integer or a :class:`numpy.random.Generator`.
Seed: TypeAlias = "int | np.random.Generator | np.random.SeedSequence | None"


class Trial(Protocol):
    """What an operator or a law needs of a trial: its shape and sample time.

    :class:`~ilc.LiftedSystem`, :class:`~ilc.LiftedMatrix` and :class:`~ilc.ArmTrial`
    are trials.
    """

    @property
    def N(self) -> int: ...

    @property
    def dt(self) -> float: ...

    @property
    def delay(self) -> int: ...

    @property
    def n_inputs(self) -> int: ...

    @property
    def n_outputs(self) -> int: ...
