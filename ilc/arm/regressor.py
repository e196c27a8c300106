"""The planar arm's dynamics as linear in its inertial parameters, and their estimation.

The inverse dynamics of eq. 18 (Atkeson et al. 1988) are linear in the inertial
parameters: ``tau = Y(q, qd, qdd) pi``.  :class:`InertialRegressor` builds the
*regressor* ``Y`` once, symbolically (CasADi ``SX``), for a :class:`~ilc.arm.model.PlanarArm`
whose kinematics (link lengths) and gravity are known.  :class:`RecursiveLeastSquares`
estimates ``pi`` from measured motions and torques, one block of samples at a time.

Standard and base parameters
----------------------------
Per link ``i`` the *standard* parameters are the mass ``m_i``, the first moment
``mx_i = m_i c_i`` and the inertia about the joint ``zz_i = I_i + m_i c_i²``.  With
``o_i`` the joint's position, ``a_i = (cos φ_i, sin φ_i)`` the link's direction,
``n_i`` its normal and ``ω_i`` its angular velocity, the link's kinetic and potential
energy are linear in them::

    T_i = ½ m_i |ȯ_i|² + mx_i ω_i (ȯ_i · n_i) + ½ zz_i ω_i²,   V_i = g (m_i o_iy + mx_i a_iy)

Lagrange's equations (as in :class:`~ilc.arm.model.PlanarArm`) then give ``tau``, and the
*standard regressor* is ``casadi.jacobian(tau, p)``, exact because ``tau`` is linear
in ``p``.  Not every standard parameter is identifiable: the shoulder is fixed, so
``m_1`` never appears, and ``m_k`` (``k > 1``) acts only through the joints'
positions, as a point mass at joint ``k`` added to the links before it.  The
identifiable combinations are the ``2n`` *base parameters* (the grouping of Khalil &
Dombre, *Modeling, Identification and Control of Robots*, 2002, for parallel
revolute joints)::

    zz_i* = zz_i + l_i² Σ_{k>i} m_k          mx_i* = mx_i + l_i Σ_{k>i} m_k

(for two links: ``zz_1 + m_2 l_1²``, ``m_1 c_1 + m_2 l_1``, ``I_2 + m_2 c_2²``,
``m_2 c_2``).  The regressor of the base parameters is ``casadi.jacobian`` of the
dynamics written with all masses zero and ``(zz_i, mx_i) = (zz_i*, mx_i*)``; the
column of each ``m_k`` in the standard regressor is then ``Σ_{i<k} (l_i² Y_zz_i + l_i
Y_mx_i)``, which the tests check.  With ``friction=True`` the vector ends with the
joints' viscous and Coulomb coefficients (``viscous * qd + coulomb * tanh(qd / eps)``,
``eps = COULOMB_SMOOTHING``, as in :class:`~ilc.arm.model.PlanarArm`)::

    pi = [zz_1*, mx_1*, ..., zz_n*, mx_n*, viscous_1..n, coulomb_1..n]

Physical consistency
--------------------
Base parameters come from a physical arm (positive masses, non-negative inertias
about the centres of mass) if :meth:`InertialRegressor.realization` can build one:
from the last link inwards it chooses the smallest masses that keep every inertia
non-negative (which leaves the most room for the links inside).  For two links that
is exact: a realization exists iff ``zz_2* > 0`` and ``zz_1* zz_2* > l_1² mx_2*²``,
i.e. iff the mass matrix is positive definite at every ``q``.
"""

from __future__ import annotations

from types import MappingProxyType

import casadi as ca
import numpy as np

from ilc._validate import as_array, boolean, instance, shape_text
from ilc.arm.model import COULOMB_SMOOTHING, PlanarArm, _to_numpy
from ilc.errors import DimensionError

__all__ = [
    "InertialRegressor",
    "RecursiveLeastSquares",
]


def _link_energies(q, qd, lengths, gravity, m, mx, zz):
    """Kinetic and potential energy of the chain, linear in ``(m, mx, zz)`` (symbolic)."""
    joint, phi, omega = ca.SX.zeros(2, 1), 0, 0
    kinetic, potential = 0, 0
    for i in range(len(lengths)):
        phi, omega = phi + q[i], omega + qd[i]
        axis = ca.vertcat(ca.cos(phi), ca.sin(phi))
        normal = ca.vertcat(-ca.sin(phi), ca.cos(phi))
        v = ca.jtimes(joint, q, qd)
        kinetic += 0.5 * m[i] * ca.dot(v, v) + mx[i] * omega * ca.dot(v, normal) \
            + 0.5 * zz[i] * omega**2
        potential += gravity * (m[i] * joint[1] + mx[i] * axis[1])
        joint = joint + lengths[i] * axis
    return kinetic, potential


def _lagrange(q, qd, qdd, kinetic, potential):
    """``M(q)`` and ``M qdd + C(q, qd) qd + g(q)`` by Lagrange's equations (symbolic)."""
    mass = ca.hessian(kinetic, qd)[0]
    coriolis = ca.jtimes(ca.mtimes(mass, qd), q, qd) - ca.gradient(kinetic, q)
    return mass, ca.mtimes(mass, qdd) + coriolis + ca.gradient(potential, q)


class InertialRegressor:
    """The regressor ``Y(q, qd, qdd)`` with ``tau = Y pi`` for a planar arm's base parameters.

    Parameters
    ----------
    arm : PlanarArm
        Supplies the kinematics (``lengths``) and ``gravity``, taken as known; its
        inertial parameters are not used (see :meth:`parameters`).
    friction : bool, default True
        Append per-joint viscous and Coulomb friction coefficients to ``pi``.

    Attributes
    ----------
    n : int
        Number of links.
    n_parameters : int
        Length ``p`` of ``pi``: ``2n`` (``4n`` with friction).
    names : tuple of str
        ``"zz1*", "mx1*", ...``, then ``"viscous1", ..., "coulomb1", ...``.
    lengths : numpy.ndarray, shape (n,)
    gravity : float
    functions : mapping of str to casadi.Function
        ``regressor`` (q, qd, qdd -> Y, shape (n, p)), ``standard_regressor`` (q, qd,
        qdd -> Y_std, columns ``m_i, mx_i, zz_i`` per link, then friction),
        ``inverse_dynamics`` (q, qd, qdd, pi -> tau) and ``mass_matrix`` (q, pi -> M).

    Raises
    ------
    TypeError
        If ``arm`` is not a PlanarArm.

    Examples
    --------
    >>> from ilc.arm.model import direct_drive_arm
    >>> arm = direct_drive_arm(viscous=0.5)
    >>> reg = InertialRegressor(arm)
    >>> q, qd, qdd = np.array([0.3, -0.8]), np.array([1.0, -2.0]), np.array([0.5, 3.0])
    >>> bool(np.allclose(reg.regressor(q, qd, qdd) @ reg.parameters(arm),
    ...                  arm.inverse_dynamics(q, qd, qdd), rtol=0, atol=1e-10))
    True
    """

    def __init__(self, arm, friction=True):
        instance(arm, "arm", PlanarArm)
        self.n, self.friction = arm.n, boolean(friction, "friction")
        self.lengths, self.gravity = np.array(arm.lengths), float(arm.gravity)
        self.lengths.setflags(write=False)
        n = self.n
        names = [f"{kind}{i + 1}*" for i in range(n) for kind in ("zz", "mx")]
        if friction:
            names += [f"viscous{i + 1}" for i in range(n)] + [f"coulomb{i + 1}" for i in range(n)]
        self.names = tuple(names)
        self.n_parameters = len(names)
        self.functions = MappingProxyType(self._build())
        self._mapped: dict[tuple[str, int], ca.Function] = {}

    def __repr__(self) -> str:
        return (f"InertialRegressor(n={self.n}, lengths={self.lengths.tolist()}, "
                f"gravity={self.gravity}, friction={self.friction})")

    def _friction(self, qd, viscous, coulomb):
        if not self.friction:
            return 0
        return viscous * qd + coulomb * ca.tanh(qd / COULOMB_SMOOTHING)

    def _build(self) -> dict[str, ca.Function]:
        n, lengths, g = self.n, self.lengths, self.gravity
        q, qd, qdd = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
        nf = 2 * n if self.friction else 0
        fr = ca.SX.sym("friction", nf)
        visc, coul = (fr[:n], fr[n:]) if self.friction else (None, None)
        # standard parameters m_i, mx_i, zz_i (per link), then friction
        std = ca.SX.sym("p", 3 * n)
        T, V = _link_energies(q, qd, lengths, g, std[0::3], std[1::3], std[2::3])
        _, tau_std = _lagrange(q, qd, qdd, T, V)
        tau_std = tau_std + self._friction(qd, visc, coul)
        # base parameters: all masses zero, (zz_i, mx_i) = (zz_i*, mx_i*)
        pi = ca.SX.sym("pi", 2 * n + nf)
        zeros = ca.SX.zeros(n, 1)
        T, V = _link_energies(q, qd, lengths, g, zeros, pi[1:2 * n:2], pi[0:2 * n:2])
        mass, tau = _lagrange(q, qd, qdd, T, V)
        fb = pi[2 * n:]
        tau = tau + self._friction(qd, fb[:n] if nf else None, fb[n:] if nf else None)
        Y = ca.jacobian(tau, pi)
        Y_std = ca.jacobian(tau_std, ca.vertcat(std, fr))
        F = ca.Function
        return {
            "regressor": F("regressor", [q, qd, qdd], [Y], ["q", "qd", "qdd"], ["Y"]),
            "standard_regressor": F("standard_regressor", [q, qd, qdd], [Y_std],
                                    ["q", "qd", "qdd"], ["Y_std"]),
            "inverse_dynamics": F("inverse_dynamics", [q, qd, qdd, pi], [tau],
                                  ["q", "qd", "qdd", "pi"], ["tau"]),
            "mass_matrix": F("mass_matrix", [q, pi], [mass], ["q", "pi"], ["M"]),
        }

    # -- parameters ------------------------------------------------------------------

    def _check_arm(self, arm) -> PlanarArm:
        instance(arm, "arm", PlanarArm)
        if (arm.n != self.n or not np.allclose(arm.lengths, self.lengths, rtol=1e-12, atol=0)
                or arm.gravity != self.gravity):
            raise ValueError(f"arm must have the regressor's kinematics (lengths "
                             f"{self.lengths.tolist()}, gravity {self.gravity}), got {arm!r}")
        return arm

    def standard_parameters(self, arm) -> np.ndarray:
        """``[m_i, m_i c_i, I_i + m_i c_i²]`` per link, then friction, of ``arm``.

        Raises
        ------
        TypeError, ValueError
            If ``arm`` is not a PlanarArm with this regressor's lengths and gravity.
        """
        arm = self._check_arm(arm)
        m, c = np.asarray(arm.masses), np.asarray(arm.com)
        std = np.column_stack([m, m * c, arm.inertias + m * c**2]).ravel()
        if self.friction:
            std = np.concatenate([std, arm.viscous, arm.coulomb])
        return std

    def parameters(self, arm) -> np.ndarray:
        """The base parameters ``pi`` of ``arm`` (module docstring), shape ``(p,)``.

        Raises
        ------
        TypeError, ValueError
            If ``arm`` is not a PlanarArm with this regressor's lengths and gravity.
        """
        std = self.standard_parameters(arm)
        n, lengths = self.n, self.lengths
        m, mx, zz = std[0:3 * n:3], std[1:3 * n:3], std[2:3 * n:3]
        outer = np.concatenate([np.cumsum(m[::-1])[::-1][1:], [0.0]])  # Σ_{k>i} m_k
        base = np.column_stack([zz + lengths**2 * outer, mx + lengths * outer]).ravel()
        return np.concatenate([base, std[3 * n:]])

    def _pi(self, pi) -> np.ndarray:
        return as_array(pi, "pi", shape=(self.n_parameters,))

    def realization(self, pi, masses=None) -> PlanarArm:
        """A physical arm with base parameters ``pi`` (module docstring, "Physical consistency").

        Parameters
        ----------
        pi : array_like, shape (p,)
            Base parameters.
        masses : array_like, shape (n,), optional
            Preferred masses (e.g. a model's), used where they keep every inertia
            non-negative and leave the inner links realizable; otherwise the smallest
            such masses are used.

        Returns
        -------
        PlanarArm
            Same lengths and gravity, ``regressor(...) @ pi`` as its inverse dynamics.

        Raises
        ------
        ValueError
            If no positive masses with non-negative inertias reproduce ``pi``, or a
            friction coefficient is negative.
        DimensionError
            If ``pi`` or ``masses`` has the wrong shape.
        """
        pi = self._pi(pi)
        n, lengths = self.n, self.lengths
        zz, mx = pi[0:2 * n:2], pi[1:2 * n:2]
        prefer = None if masses is None else as_array(masses, "masses", shape=(n,))
        for attempt in (prefer, None):
            arm = self._realize(zz, mx, attempt)
            if arm is not None:
                break
        else:
            raise ValueError(f"the base parameters {np.round(pi[:2 * n], 6).tolist()} are not "
                             "those of any arm with positive masses and non-negative inertias")
        friction = {}
        if self.friction:
            visc, coul = pi[2 * n:3 * n], pi[3 * n:]
            if np.any(visc < 0) or np.any(coul < 0):
                raise ValueError(f"friction coefficients must be non-negative, got viscous "
                                 f"{visc.tolist()}, coulomb {coul.tolist()}")
            friction = {"viscous": visc, "coulomb": coul}
        m, c, inertia = arm
        return PlanarArm(lengths, m, c, inertia, gravity=self.gravity, **friction)

    def _realize(self, zz, mx, prefer):
        n, lengths = self.n, self.lengths
        m, c, inertia = np.zeros(n), np.zeros(n), np.zeros(n)
        outer = 0.0
        for i in range(n - 1, -1, -1):
            J = zz[i] - lengths[i] ** 2 * outer  # inertia of link i about its joint
            first = mx[i] - lengths[i] * outer  # its first moment m_i c_i
            scale = max(abs(J), abs(first), 1e-300)
            if 1e-12 * scale >= J:
                return None
            least = first**2 / J
            mass = least * (1 + 1e-9) if least > 0 else 1e-9 * max(J, 1e-12)
            if prefer is not None:
                mass = max(mass, prefer[i])
            m[i], c[i] = mass, first / mass
            inertia[i] = max(J - first**2 / mass, 0.0)
            outer += mass
        return m, c, inertia

    # -- numeric evaluation ------------------------------------------------------------

    def _states(self, values: dict):
        arrays = {}
        for name, value in values.items():
            arr = as_array(value, name, ndim=(1, 2))
            if arr.shape[0] != self.n or (arr.ndim == 2 and arr.shape[1] < 1):
                raise DimensionError(f"{name} must have shape {shape_text((self.n,))} or "
                                     f"{shape_text((self.n, 'N'))}, got {shape_text(arr.shape)}")
            arrays[name] = arr
        first = next(iter(arrays.values()))
        for name, arr in arrays.items():
            if arr.shape != first.shape:
                raise DimensionError(f"{name} must have the shape of q, "
                                     f"{shape_text(first.shape)}, got {shape_text(arr.shape)}")
        return list(arrays.values())

    def _call(self, fname: str, arrays, extra=(), kind="matrix"):
        if arrays[0].ndim == 1:
            return _to_numpy(self.functions[fname].call([*arrays, *extra])[0], None, kind)
        N = arrays[0].shape[1]
        key = (fname, N)
        if key not in self._mapped:
            self._mapped[key] = self.functions[fname].map(N)
        return _to_numpy(self._mapped[key].call([*arrays, *extra])[0], N, kind)

    def regressor(self, q, qd, qdd) -> np.ndarray:
        """``Y(q, qd, qdd)``: shape ``(n, p)``, or ``(N, n, p)`` for ``(n, N)`` arguments.

        Raises
        ------
        DimensionError
            If an argument is not shaped ``(n,)`` or ``(n, N)``, or the shapes differ.
        ValueError
            If an argument holds NaN or infinite values.
        """
        arrays = self._states({"q": q, "qd": qd, "qdd": qdd})
        Y = self._call("regressor", arrays)
        return Y if Y.ndim == 2 else Y.transpose(2, 0, 1)

    def inverse_dynamics(self, q, qd, qdd, pi) -> np.ndarray:
        """``tau = Y(q, qd, qdd) pi``: shape ``(n,)`` or ``(n, N)``.

        Raises
        ------
        DimensionError
            If a state argument is not ``(n,)`` or ``(n, N)`` or ``pi`` not ``(p,)``.
        ValueError
            On NaN or infinite values.
        """
        arrays = self._states({"q": q, "qd": qd, "qdd": qdd})
        return self._call("inverse_dynamics", arrays, [self._pi(pi)], kind="vector")

    def mass_matrix(self, q, pi) -> np.ndarray:
        """``M(q)`` of the base parameters ``pi``: shape ``(n, n)`` or ``(n, n, N)``.

        Raises
        ------
        DimensionError
            If ``q`` is not ``(n,)`` or ``(n, N)`` or ``pi`` not ``(p,)``.
        ValueError
            On NaN or infinite values.
        """
        arrays = self._states({"q": q})
        return self._call("mass_matrix", arrays, [self._pi(pi)])

    def stacked(self, q, qd, qdd) -> np.ndarray:
        """The regressor rows of ``N`` samples stacked time-major: shape ``(N n, p)``.

        Row ``t n + j`` is joint ``j``'s torque equation at sample ``t``, matching
        :func:`ilc.core.signals.lift` of a torque signal ``(n, N)``.
        """
        Y = self.regressor(q, qd, qdd)
        return Y.reshape(-1, self.n_parameters) if Y.ndim == 3 else Y


class RecursiveLeastSquares:
    """Recursive least squares with a Gaussian prior and exponential forgetting.

    The estimate after blocks ``1..k`` minimises::

        λ^k |π - π_0|²_{P_0⁻¹} + Σ_j λ^(k-j) |y_j - Y_j π|² / σ²

    updated block by block in information form, ``Λ_k = λ Λ_{k-1} + Y_kᵀ Y_k / σ²``,
    ``π_k = π_{k-1} + Λ_k⁻¹ Y_kᵀ (y_k - Y_k π_{k-1}) / σ²`` with ``Λ_0 = P_0⁻¹``: the
    same estimate as the sample-by-sample RLS recursion run through the block (with
    ``λ`` applied once per block), for ``p × p`` work instead of one gain per sample.

    Parameters
    ----------
    prior : array_like, shape (p,)
        Prior estimate ``π_0``.
    prior_std : array_like, shape (p,)
        Prior standard deviations (positive): ``P_0 = diag(prior_std²)``.
    noise_std : float, default 1
        Standard deviation ``σ`` of the equation error of one row.
    forgetting : float, default 1
        ``λ`` in ``(0, 1]``; 1 is no forgetting.

    Attributes
    ----------
    estimate, prior : numpy.ndarray, shape (p,)
        The current estimate and ``π_0``.
    information : numpy.ndarray, shape (p, p)
        ``Λ = P⁻¹``; :attr:`covariance` is its inverse.
    blocks : int
        Number of updates so far.

    Raises
    ------
    ValueError, DimensionError
        On non-positive ``prior_std`` or ``noise_std``, ``forgetting`` outside
        ``(0, 1]``, or shapes that do not match.

    Examples
    --------
    >>> rls = RecursiveLeastSquares([0.0, 0.0], [1e3, 1e3])
    >>> Y = np.array([[1.0, 0.0], [1.0, 1.0], [1.0, 2.0]])
    >>> rls.update(Y, Y @ [2.0, -1.0]).round(4)  # the weak prior pulls by 1e-6
    array([ 2., -1.])
    """

    def __init__(self, prior, prior_std, noise_std=1.0, forgetting=1.0):
        self.estimate = as_array(prior, "prior", ndim=1).copy()
        self.prior = self.estimate.copy()
        p = self.estimate.size
        std = as_array(prior_std, "prior_std", shape=(p,))
        if np.any(std <= 0):
            raise ValueError(f"prior_std must be positive, got {std}")
        self.noise_std = float(as_array(noise_std, "noise_std", shape=()))
        if not self.noise_std > 0:
            raise ValueError(f"noise_std must be positive, got {self.noise_std}")
        self.forgetting = float(as_array(forgetting, "forgetting", shape=()))
        if not 0 < self.forgetting <= 1:
            raise ValueError(f"forgetting must be in (0, 1], got {self.forgetting}")
        self.information = np.diag(1.0 / std**2)
        self.blocks = 0

    @property
    def covariance(self) -> np.ndarray:
        """``P = Λ⁻¹``, the estimate's covariance (under the model's assumptions)."""
        return np.linalg.inv(self.information)

    def candidate(self, Y, y):
        """The estimate and information an :meth:`update` with ``(Y, y)`` would give.

        Returns
        -------
        estimate : numpy.ndarray, shape (p,)
        information : numpy.ndarray, shape (p, p)
        """
        p = self.estimate.size
        Y = as_array(Y, "Y", shape=(None, p))
        y = as_array(y, "y", shape=(Y.shape[0],))
        w = 1.0 / self.noise_std**2
        info = self.forgetting * self.information + w * (Y.T @ Y)
        step = np.linalg.solve(info, w * (Y.T @ (y - Y @ self.estimate)))
        return self.estimate + step, info

    def update(self, Y, y) -> np.ndarray:
        """Take in a block of equations ``y ≈ Y π``; returns the new estimate.

        Parameters
        ----------
        Y : array_like, shape (m, p)
        y : array_like, shape (m,)

        Raises
        ------
        DimensionError
            If ``Y`` is not ``(m, p)`` or ``y`` not ``(m,)``.
        ValueError
            On NaN or infinite values.
        """
        self.estimate, self.information = self.candidate(Y, y)
        self.blocks += 1
        return self.estimate.copy()
