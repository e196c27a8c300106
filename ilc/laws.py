"""Update laws: how the next trial's input is made from the last input and error.

Every law is affine in the last input and error::

    u_{k+1} = A_u u_k + B_e e_k

:class:`UpdateLaw` is ``u_{k+1} = Q (u_k + L e_k)`` (``A_u = Q``, ``B_e = Q L``);
:class:`NormOptimal` minimises a quadratic cost predicted with a model and
brings its own ``A_u`` and ``B_e``.  With the plant ``e_k = r − G u_k`` the input
obeys ``u_{k+1} = T u_k + B_e r`` with the *iteration matrix* ``T = A_u − B_e G``,
whose spectral radius and norms :func:`ilc.convergence` certifies.

``law.update(G, u, e)`` is the only call a trial loop needs; the lifted system
``G`` gives the trial's shape and sample time, and a law caches its
precomputations (bound operators, factorisations, Riccati gains) for each ``G``.

Besides the dense ``(A_u, B_e)`` (the reference, for short trials) a bound law
applies ``A_u``, ``B_e`` and their transposes matrix-free
(``apply_au``, ``apply_be``, ``apply_au_adjoint``, ``apply_be_adjoint`` on 2-D
signals), so :meth:`Law.iteration_operator` gives ``T`` and ``Tᵀ`` as a
:class:`scipy.sparse.linalg.LinearOperator` in O(N) per product; a causal law
also gives the diagonal blocks of ``A_u`` and ``B_e`` (``diagonal_blocks()``).
"""

from __future__ import annotations

import functools
import numbers
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .lifted import LiftedSystem
from .operators import LTIFilter, Operator, _Bindable, _check_lifted, _check_model, _lift_model
from .riccati import LQSolver, _SingularProblem
from .signals import DimensionError, as_array, as_signal, restore_shape

__all__ = ["NORM_OPTIMAL_METHODS", "Law", "NormOptimal", "UpdateLaw"]

#: The solvers of :class:`NormOptimal`.
NORM_OPTIMAL_METHODS = ("auto", "riccati", "dense")


class Law(_Bindable):
    """Base class of update laws.

    Subclasses implement ``_bind(G)`` returning an object with ``update(u, e)``
    (2-D signals), ``affine()`` → dense ``(A_u, B_e)``, ``affine_frequency(omega)``
    → ``(A_u(ω), B_e(ω))`` shaped ``(W, nu, nu)`` and ``(W, nu, ny)`` or ``None``,
    ``input_identity`` (whether ``A_u = I``), ``causal``, the matrix-free
    ``apply_au``, ``apply_be``, ``apply_au_adjoint``, ``apply_be_adjoint`` and
    ``diagonal_blocks()`` (``None`` unless causal).
    """

    def update(self, G, u, e) -> np.ndarray:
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
        """
        b = self.bind(G)
        u2, was_1d = as_signal(u, "u", G.n_inputs, G.N)
        e2, _ = as_signal(e, "e", G.n_outputs, G.N)
        return restore_shape(b.update(u2, e2), was_1d)

    def affine(self, G) -> tuple[np.ndarray, np.ndarray]:
        """Dense ``(A_u, B_e)`` of ``u_{k+1} = A_u u_k + B_e e_k`` (time-major)."""
        return self.bind(G).affine()

    def iteration_matrix(self, G) -> np.ndarray:
        """Dense ``T = A_u − B_e G`` of the input iteration with the plant ``G``."""
        Au, Be = self.affine(G)
        return Au - Be @ G.matrix

    def iteration_operator(self, G) -> spla.LinearOperator:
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
        _check_lifted(G)
        return _iteration_operator(G, self.bind(G))


def _iteration_operator(G, b) -> spla.LinearOperator:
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


def _as_filter(Q):
    if Q is None or isinstance(Q, Operator):
        return Q
    if isinstance(Q, ct.LTI):
        return LTIFilter(Q)
    raise TypeError(
        f"Q must be None, an ilc operator (e.g. ZeroPhaseLowPass) or a python-control LTI "
        f"filter, got {type(Q).__name__}"
    )


@dataclass(frozen=True, eq=False)
class UpdateLaw(Law):
    """The general update ``u_{k+1} = Q (u_k + L e_k)``.

    Parameters
    ----------
    L : Operator
        The learning operator (:class:`~ilc.PType`, :class:`~ilc.DType`,
        :class:`~ilc.PDType`, :class:`~ilc.ModelInverse`, :class:`~ilc.Gradient`,
        :class:`~ilc.LTIFilter`).
    Q : Operator or control.LTI, optional
        The Q filter (robustness filter); ``None`` is the identity.  A
        python-control system is wrapped in :class:`~ilc.LTIFilter`.

    Examples
    --------
    >>> import control as ct, numpy as np, ilc
    >>> G = ilc.LiftedSystem(ct.ss(0.5, 1.0, 1.0, 0.0, 0.1), N=3)
    >>> law = ilc.UpdateLaw(ilc.PType(0.5))
    >>> law.update(G, np.zeros(3), np.ones(3))
    array([0.5, 0.5, 0.5])
    """

    L: Any
    Q: Any = None

    def __post_init__(self):
        if not isinstance(self.L, Operator):
            raise TypeError(
                f"L must be an ilc learning operator (PType, DType, PDType, ModelInverse, "
                f"Gradient, LTIFilter), got {type(self.L).__name__}"
            )
        object.__setattr__(self, "Q", _as_filter(self.Q))

    def _bind(self, G):
        Lb = self.L.bind(G)
        if (Lb.n_in, Lb.n_out) != (G.n_outputs, G.n_inputs):
            raise DimensionError(
                f"L maps {Lb.n_in} error signals to {Lb.n_out} inputs, but the plant has "
                f"{G.n_outputs} outputs and {G.n_inputs} inputs"
            )
        Qb = None if self.Q is None else self.Q.bind(G)
        if Qb is not None and (Qb.n_in, Qb.n_out) != (G.n_inputs, G.n_inputs):
            raise DimensionError(
                f"Q must map the {G.n_inputs} inputs to themselves, got a filter from "
                f"{Qb.n_in} to {Qb.n_out} signals"
            )
        return _UpdateBound(Lb, Qb, G)


class _UpdateBound:
    def __init__(self, Lb, Qb, G):
        self.Lb, self.Qb, self.G = Lb, Qb, G
        self.input_identity = Qb is None
        self.causal = Lb.causal and (Qb is None or Qb.causal)

    def update(self, u, e):
        v = u + self.Lb.apply(e)
        return v if self.Qb is None else self.Qb.apply(v)

    def apply_au(self, v):
        return v if self.Qb is None else self.Qb.apply(v)

    def apply_be(self, e):
        return self.apply_au(self.Lb.apply(e))

    def apply_au_adjoint(self, w):
        return w if self.Qb is None else self.Qb.apply_adjoint(w)

    def apply_be_adjoint(self, w):
        return self.Lb.apply_adjoint(self.apply_au_adjoint(w))

    def diagonal_blocks(self):
        """Diagonal blocks of ``(A_u, B_e)``, each ``(n, m)`` or ``(N, n, m)``, or ``None``."""
        if not self.causal:
            return None
        Ld = self.Lb.diagonal()
        if self.Qb is None:
            return np.eye(Ld.shape[-2]), Ld
        Qd = self.Qb.diagonal()
        return Qd, Qd @ Ld

    def affine(self):
        Lm = self.Lb.matrix()
        if self.Qb is None:
            return np.eye(Lm.shape[0]), Lm
        Qm = self.Qb.matrix()
        return Qm, Qm @ Lm

    def affine_frequency(self, omega):
        Lf = self.Lb.frequency_response(omega)
        if Lf is None:
            return None
        Lf = Lf.transpose(2, 0, 1)
        nu = Lf.shape[1]
        if self.Qb is None:
            return np.broadcast_to(np.eye(nu), (len(omega), nu, nu)), Lf
        Qf = self.Qb.frequency_response(omega)
        if Qf is None:
            return None
        Qf = Qf.transpose(2, 0, 1)
        return Qf, Qf @ Lf


def _weight(value, name, n):
    """A per-sample weight: a non-negative scalar or a symmetric PSD ``(n, n)`` matrix."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        if not np.isfinite(value) or value < 0:
            raise ValueError(f"{name} must be a finite non-negative number or matrix, got {value}")
        return float(value) * np.eye(n)
    W = as_array(value, name, shape=(n, n))
    if not np.allclose(W, W.T) or np.linalg.eigvalsh(0.5 * (W + W.T)).min() < -1e-12:
        raise ValueError(f"{name} must be symmetric positive semi-definite")
    return W


@dataclass(frozen=True, eq=False)
class NormOptimal(Law):
    """Norm-optimal ILC (Amann & Owens): the next input minimises a predicted cost.

    ``u_{k+1} = argmin ‖e_{k+1}‖²_We + ‖u_{k+1} − u_k‖²_Wd + ‖u_{k+1}‖²_Wu`` with
    ``e_{k+1} = e_k − Ĝ (u_{k+1} − u_k)`` predicted by the model.  The solution is

    ``u_{k+1} = u_k + M⁻¹ (Ĝᵀ We e_k − Wu u_k)``,  ``M = Ĝᵀ We Ĝ + Wd + Wu``.

    Parameters
    ----------
    model : control.LTI, LiftedSystem or LiftedMatrix
        The model ``Ĝ`` (lifted on the trial's window).
    error_weight, input_weight, change_weight : float or array_like
        ``We`` (``ny x ny``), ``Wu`` and ``Wd`` (``nu x nu``) per sample: non-negative
        scalars or symmetric PSD matrices.  ``input_weight > 0`` trades a non-zero
        converged error for a smaller input; ``change_weight`` slows the update
        and adds robustness to model error.
    method : {"auto", "riccati", "dense"}, default "auto"
        ``"riccati"``: the Riccati two-pass solution (Amann–Owens) on the state
        space of the shifted model, :class:`~ilc.riccati.LQSolver`: the gains
        are computed once per ``G`` (O(N n³), only the transient near the end of
        the trial is time-varying), each update is two O(N) sweeps, nothing
        N × N is formed.  ``"dense"``: Cholesky factorisation of the dense ``M``
        (cached), the reference, O(N³), for trials of a few thousand samples.
        ``"auto"``: Riccati for an LTI model, dense for a
        :class:`~ilc.LiftedMatrix` model (which has no state space).

    Notes
    -----
    ``affine(G)`` always returns the dense ``(A_u, B_e)`` (from the dense
    factorisation), so it is an independent reference for the Riccati updates
    at short trials.

    Raises
    ------
    ValueError
        At binding, if ``M`` is singular (no unique minimiser).
    """

    model: Any
    error_weight: Any = 1.0
    input_weight: Any = 0.0
    change_weight: Any = 1.0
    method: str = "auto"

    def __post_init__(self):
        _check_model(self.model)
        for name in ("error_weight", "input_weight", "change_weight"):
            v = getattr(self, name)
            if isinstance(v, numbers.Real) and not isinstance(v, bool):
                _weight(v, name, 1)
            else:
                as_array(v, name, ndim=2)
        if self.method not in NORM_OPTIMAL_METHODS:
            raise ValueError(f"method must be 'auto', 'riccati' or 'dense', got {self.method!r}")

    def _bind(self, G):
        nu, ny = G.n_inputs, G.n_outputs
        We = _weight(self.error_weight, "error_weight", ny)
        Wu = _weight(self.input_weight, "input_weight", nu)
        Wd = _weight(self.change_weight, "change_weight", nu)
        Gh = _lift_model(self.model, G)
        lti = isinstance(Gh, LiftedSystem)
        method = self.method
        if method == "auto":
            method = "riccati" if lti else "dense"
        if method == "riccati" and not lti:
            raise ValueError(
                "NormOptimal(method='riccati') needs an LTI model (a python-control system or "
                "an ilc.LiftedSystem); a LiftedMatrix model has no state space: use "
                "method='dense'"
            )
        if method == "riccati":
            try:
                solver = LQSolver(Gh.shifted, We, Wd + Wu, G.N)
            except _SingularProblem:
                raise ValueError(_SINGULAR) from None
            return _NormOptimalRiccati(Gh, We, Wu, Wd, solver)
        return _NormOptimalDense(Gh, We, Wu, Wd)


_SINGULAR = ("the norm-optimal cost has no unique minimiser: Ĝᵀ We Ĝ + Wd + Wu is singular; "
             "use change_weight > 0 or input_weight > 0")


def _weighted(Gh, We):
    """``(I_N ⊗ We) Ĝ`` without forming the Kronecker product."""
    Gm = Gh.matrix
    return np.einsum("ab,ibk->iak", We, Gm.reshape(Gh.N, Gh.n_outputs, -1)).reshape(Gm.shape)


def _dense_factor(Gh, We, Wu, Wd):
    """Cholesky factor of the dense ``M = Ĝᵀ We Ĝ + Wd + Wu``."""
    M = Gh.matrix.T @ _weighted(Gh, We) + np.kron(np.eye(Gh.N), Wd + Wu)
    try:
        return sla.cho_factor(M)
    except np.linalg.LinAlgError:
        raise ValueError(_SINGULAR) from None


class _NormOptimalBase:
    causal = False

    def __init__(self, Gh, We, Wu, Wd):
        self.Gh, self.We, self.Wu, self.Wd = Gh, We, Wu, Wd
        self.N, self.nu, self.ny = Gh.N, Gh.n_inputs, Gh.n_outputs
        self.input_identity = not np.any(Wu)

    def solve(self, q=None, b=None):  # pragma: no cover - abstract
        """``M⁻¹ (Ĝᵀ q + b)`` on 2-D signals."""
        raise NotImplementedError

    def update(self, u, e):
        return u + self.solve(q=self.We @ e, b=-(self.Wu @ u))

    def apply_au(self, v):
        return v + self.solve(b=-(self.Wu @ v)) if not self.input_identity else v

    def apply_be(self, e):
        return self.solve(q=self.We @ e)

    def apply_au_adjoint(self, w):
        return w - self.Wu @ self.solve(b=w) if not self.input_identity else w

    def apply_be_adjoint(self, w):
        return self.We @ self.Gh._apply2d(self.solve(b=w))

    def diagonal_blocks(self):
        return None

    @functools.cached_property
    def _cho(self):
        return _dense_factor(self.Gh, self.We, self.Wu, self.Wd)

    def affine(self):
        N = self.N
        IN = np.eye(N)
        Be = sla.cho_solve(self._cho, _weighted(self.Gh, self.We).T)  # We symmetric
        Au = np.eye(N * self.nu) - sla.cho_solve(self._cho, np.kron(IN, self.Wu))
        return Au, Be

    def affine_frequency(self, omega):
        if not isinstance(self.Gh, LiftedSystem):
            return None
        H = self.Gh.frequency_response(omega).transpose(2, 0, 1)
        Hh = H.conj().transpose(0, 2, 1)
        M = Hh @ self.We @ H + self.Wd + self.Wu
        Minv = np.linalg.inv(M)
        nu = self.nu
        return np.eye(nu) - Minv @ self.Wu, Minv @ Hh @ self.We


class _NormOptimalDense(_NormOptimalBase):
    def __init__(self, Gh, We, Wu, Wd):
        super().__init__(Gh, We, Wu, Wd)
        _ = self._cho  # factorise now: a singular M fails at binding

    def solve(self, q=None, b=None):
        rhs = np.zeros((self.nu, self.N)) if b is None else b
        if q is not None:
            rhs = rhs + self.Gh._adjoint2d(q)
        return sla.cho_solve(self._cho, rhs.T.reshape(-1)).reshape(self.N, self.nu).T


class _NormOptimalRiccati(_NormOptimalBase):
    def __init__(self, Gh, We, Wu, Wd, solver):
        super().__init__(Gh, We, Wu, Wd)
        self.solver = solver

    def solve(self, q=None, b=None):
        return self.solver.solve(q=q, b=b)
