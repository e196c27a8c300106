"""The base class of update laws and the iteration operator they define.

Every law is affine in the last input and error::

    u_{k+1} = A_u u_k + B_e e_k

With the plant ``e_k = r − G u_k`` the input obeys ``u_{k+1} = T u_k + B_e r``
with the *iteration matrix* ``T = A_u − B_e G``, whose spectral radius and norms
:func:`ilc.convergence` certifies.  ``law.update(G, u, e)`` is the only call a
trial loop needs; a law caches its precomputations for each ``G``.

A bound law applies ``A_u``, ``B_e`` and their transposes matrix-free
(``apply_au``, ``apply_be``, ``apply_au_adjoint``, ``apply_be_adjoint`` on 2-D
signals), so :func:`iteration_operator` gives ``T`` and ``Tᵀ`` as a
:class:`scipy.sparse.linalg.LinearOperator` in O(N) per product; a causal law
also gives the diagonal blocks of ``A_u`` and ``B_e`` (``diagonal_blocks()``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from ilc._typing import ArrayLike, Trial
from ilc._validate import as_signal, finite_result
from ilc.core.lifted import Lifted
from ilc.core.operators.base import _Bindable, check_lifted
from ilc.core.signals import restore_shape

__all__ = [
    "Law",
    "check_law",
    "iteration_operator",
]


def check_law(law, name: str = "law"):
    """``law`` must be an update law (:class:`Law`); raise :class:`TypeError` otherwise."""
    if not isinstance(law, Law):
        raise TypeError(f"{name} must be an ilc update law (UpdateLaw, NormOptimal), got "
                        f"{type(law).__name__}; wrap an operator as UpdateLaw(operator)")
    return law


class Law(_Bindable):
    """Base class of update laws.

    Subclasses implement ``_bind(G)`` returning an object with ``update(u, e)``
    (2-D signals), ``affine()`` → dense ``(A_u, B_e)``, ``affine_frequency(omega)``
    → ``(A_u(ω), B_e(ω))`` shaped ``(W, nu, nu)`` and ``(W, nu, ny)`` or ``None``,
    ``input_identity`` (whether ``A_u = I``), ``causal``, the matrix-free
    ``apply_au``, ``apply_be``, ``apply_au_adjoint``, ``apply_be_adjoint`` and
    ``diagonal_blocks()`` (``None`` unless causal).
    """

    def update(self, G: Trial, u: ArrayLike, e: ArrayLike) -> np.ndarray:
        """One learning update: the next trial's input.

        Parameters
        ----------
        G : LiftedSystem, LiftedMatrix or trial map
            What the law is applied to (trial length, sample time, window, signal
            sizes); laws whose operators need no plant matrix also accept a trial
            map such as :class:`~ilc.ArmTrial`.
        u : array_like
            The last input, ``(nu, N)``.
        e : array_like
            The last error ``y_d − y`` on the output window, ``(ny, N)``.

        Returns
        -------
        numpy.ndarray
            The next input ``(nu, N)``; 1-D when ``u`` was 1-D.

        Raises
        ------
        DivergenceError
            If the next input is not finite (the operator's application
            overflowed, e.g. the lifted inverse of a non-minimum-phase model at a
            long trial).
        """
        b = self.bind(G)
        u2, was_1d = as_signal(u, "u", G.n_inputs, G.N)
        e2, _ = as_signal(e, "e", G.n_outputs, G.N)
        with np.errstate(over="ignore", invalid="ignore"):
            nxt = b.update(u2, e2)
        finite_result(nxt, f"{type(self).__name__}.update", "the learning operator's application "
                      "overflowed; reduce the gain, regularise the model inverse or shorten the "
                      "trial")
        return restore_shape(nxt, was_1d)

    def affine(self, G: Lifted) -> tuple[np.ndarray, np.ndarray]:
        """Dense ``(A_u, B_e)`` of ``u_{k+1} = A_u u_k + B_e e_k`` (time-major)."""
        return self.bind(G).affine()

    def iteration_matrix(self, G: Lifted) -> np.ndarray:
        """Dense ``T = A_u − B_e G`` of the input iteration with the plant ``G``."""
        Au, Be = self.affine(G)
        return Au - Be @ G.matrix

    def iteration_operator(self, G: Lifted) -> spla.LinearOperator:
        """``T = A_u − B_e G`` as a :class:`scipy.sparse.linalg.LinearOperator`, matrix-free.

        ``T v = A_u v − B_e (G v)`` and ``Tᵀ w = A_uᵀ w − Gᵀ (B_eᵀ w)`` on time-major
        lifted vectors of length ``N * nu``: O(N) per product for LTI plants and
        operators, no dense matrix.

        Parameters
        ----------
        G : LiftedSystem or LiftedMatrix
            The plant.

        Returns
        -------
        scipy.sparse.linalg.LinearOperator
            Shape ``(N*nu, N*nu)``, with ``matvec`` and ``rmatvec``.
        """
        check_lifted(G)
        return iteration_operator(G, self.bind(G))


def iteration_operator(G, b) -> spla.LinearOperator:
    nu, N = G.n_inputs, G.N

    def sig(v):
        return np.asarray(v, dtype=float).reshape(N, nu).T

    def mv(v):
        x = sig(v)
        return (b.apply_au(x) - b.apply_be(G._apply2d(x))).T.reshape(-1)

    def rmv(w):
        y = sig(w)
        return (b.apply_au_adjoint(y) - G._adjoint2d(b.apply_be_adjoint(y))).T.reshape(-1)

    return spla.LinearOperator((N * nu, N * nu), matvec=mv, rmatvec=rmv, dtype=float)
