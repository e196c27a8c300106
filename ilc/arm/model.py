"""Planar rigid-body arm in CasADi: kinematics, dynamics and the trial map.

:class:`PlanarArm` is an ``n``-link arm in a vertical plane.  Joint 1's angle is
measured from the +x axis, joint ``i``'s angle from link ``i-1`` (relative
angles), gravity points along −y.  Link ``i`` has length ``lengths[i]``, mass
``masses[i]``, its centre of mass at ``com[i]`` along the link from its joint and
inertia ``inertias[i]`` about that centre of mass.

The dynamics are derived once, symbolically (CasADi ``SX``), by Lagrange's
method: the kinetic energy ``T`` is summed from the centre-of-mass velocities
(``casadi.jtimes`` of the COM positions) and the link angular velocities, the
mass matrix is ``M = hessian(T, qd)``, the velocity terms are
``C(q, qd) qd = d(M qd)/dq · qd - dT/dq`` and the gravity terms
``g(q) = dV/dq``.  That gives eq. 18 of Atkeson et al. (1988),
``tau = M(q) qdd + C(q, qd) qd + g(q)``, plus joint friction
``viscous * qd + coulomb * tanh(qd / COULOMB_SMOOTHING)`` when it is given.

Trials of the arm under PD feedback are in :mod:`ilc.arm.trial`
(:class:`~ilc.arm.trial.ArmTrial`, re-exported here).
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np

from ilc._typing import ArrayLike
from ilc._validate import (
    all_finite,
    as_array,
    choice,
    frozen,
    instance,
    per_joint,
    positive,
    real_scalar,
    shape_text,
)
from ilc.errors import DimensionError, DivergenceError

__all__ = [
    "COULOMB_SMOOTHING",
    "DEFAULT_KD",
    "DEFAULT_KP",
    "DIRECT_DRIVE_PARAMETERS",
    "MASS_RTOL",
    "SERIAL_LINK_PARAMETERS",
    "PlanarArm",
    "direct_drive_arm",
    "pd_gains",
    "serial_link_arm",
]

#: Velocity scale (rad/s) of the smooth Coulomb friction ``coulomb * tanh(qd / eps)``.
COULOMB_SMOOTHING = 1e-2

#: A mass matrix whose smallest eigenvalue is below ``MASS_RTOL`` times its largest
#: (at the configurations :class:`PlanarArm` checks) is singular: the arm is refused.
MASS_RTOL = 1e-12


#: Representative (not measured) parameters of a two-link direct-drive arm of the
#: size of the MIT Serial Link Direct Drive Arm: SI units (m, kg, kg m²).
DIRECT_DRIVE_PARAMETERS = MappingProxyType(
    {
        "lengths": (0.46, 0.44),
        "masses": (9.0, 4.0),
        "com": (0.20, 0.19),
        "inertias": (0.30, 0.08),
        "gravity": 9.81,
    }
)


#: Representative (not measured) parameters of a three-joint planar direct-drive arm in
#: the manner of the MIT Serial Link Direct Drive Arm (shoulder, elbow, wrist): SI units.
SERIAL_LINK_PARAMETERS = MappingProxyType(
    {
        "lengths": (0.40, 0.40, 0.20),
        "masses": (8.0, 4.0, 1.5),
        "com": (0.18, 0.17, 0.08),
        "inertias": (0.25, 0.07, 0.01),
        "gravity": 9.81,
    }
)


#: Default per-joint PD gains (N m/rad, N m s/rad) for :func:`direct_drive_arm`.  Joint by
#: joint, with the stretched arm's diagonal inertias M_ii, they give natural frequencies
#: sqrt(kp/M_ii)/2π ≈ 2.0 and 2.6 Hz and damping ratios kd/(2 sqrt(kp M_ii)) ≈ 0.64 and 0.68.
DEFAULT_KP = (400.0, 60.0)


DEFAULT_KD = (40.0, 5.0)


def _to_numpy(out, n_samples: int | None, kind: str) -> Any:
    """Convert a (mapped) Function output of ``kind`` "vector", "matrix" or "scalar".

    Single evaluations give ``(r,)``, ``(r, c)`` or a float; mapped ones (outputs
    concatenated horizontally) give ``(r, N)``, ``(r, c, N)`` or ``(N,)``.
    """
    arr = np.array(out, dtype=float)
    if n_samples is not None:
        r, c = arr.shape[0], arr.shape[1] // n_samples
        arr = arr.reshape(r, n_samples, c).transpose(0, 2, 1)
    if kind == "scalar":
        return float(arr[0, 0]) if n_samples is None else arr[0, 0]
    return arr[:, 0] if kind == "vector" else arr


_MATRIX_OUTPUTS = frozenset({"jacobian", "mass_matrix", "joint_positions"})


class PlanarArm:
    """An ``n``-link planar arm in a vertical plane, with CasADi dynamics.

    Parameters
    ----------
    lengths : array_like, shape (n,)
        Link lengths, positive; ``n = len(lengths) >= 1`` is the number of links.
    masses : array_like, shape (n,)
        Link masses, positive.
    com : array_like, shape (n,)
        Distance of each link's centre of mass from its joint, along the link.
    inertias : array_like, shape (n,)
        Link inertias about their centres of mass, non-negative.
    gravity : float, default 9.81
        Gravitational acceleration, acting along −y.
    viscous, coulomb : float or array_like of shape (n,), optional
        Per-joint friction coefficients: ``viscous * qd + coulomb * tanh(qd / eps)``
        with ``eps = COULOMB_SMOOTHING`` rad/s (smooth, hence differentiable).

    Attributes
    ----------
    n : int
        Number of links (and joints).
    functions : mapping of str to casadi.Function
        Named Functions, built once at construction: ``forward_kinematics``
        (q -> x), ``joint_positions`` (q -> P, shape (2, n+1)), ``jacobian`` (q -> J),
        ``mass_matrix`` (q -> M), ``gravity`` (q -> g), ``coriolis``
        (q, qd -> c = C(q, qd) qd), ``friction`` (qd -> tau_f), ``inverse_dynamics``
        (q, qd, qdd -> tau), ``forward_dynamics`` (q, qd, tau -> qdd) and
        ``energy`` (q, qd -> E = kinetic + potential).

    Raises
    ------
    DimensionError
        If a parameter has the wrong shape.
    ValueError
        If a parameter is NaN/infinite, a length or mass is not positive, or an
        inertia or friction coefficient is negative.

    Notes
    -----
    The numeric methods accept one configuration ``(n,)`` or ``N`` of them as the
    columns of an ``(n, N)`` array (evaluated with ``Function.map(N)``); a 1-D
    argument always means a single configuration.

    Examples
    --------
    >>> arm = PlanarArm([1.0, 1.0], [1.0, 1.0], [0.5, 0.5], [0.1, 0.1])
    >>> arm.forward_kinematics([0.0, np.pi / 2]).round(12)
    array([1., 1.])
    >>> arm.inverse_dynamics([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]).round(4)
    array([19.62 ,  4.905])
    """

    def __init__(self, lengths: ArrayLike, masses: ArrayLike, com: ArrayLike,
                 inertias: ArrayLike, gravity: float = 9.81, viscous: ArrayLike | None = None,
                 coulomb: ArrayLike | None = None):
        lengths = as_array(lengths, "lengths", ndim=1)
        n = lengths.size
        if n < 1:
            raise DimensionError("lengths must hold at least one link length, got an empty array")
        if np.any(lengths <= 0):
            raise ValueError(f"lengths must be positive, got {lengths}")
        masses = as_array(masses, "masses", shape=(n,))
        if np.any(masses <= 0):
            raise ValueError(f"masses must be positive, got {masses}")
        com = as_array(com, "com", shape=(n,))
        inertias = as_array(inertias, "inertias", shape=(n,))
        if np.any(inertias < 0):
            raise ValueError(f"inertias must be non-negative, got {inertias}")
        self.n = n
        self.gravity = real_scalar(gravity, "gravity")
        viscous = per_joint(viscous, "viscous", n, default=0.0)
        coulomb = per_joint(coulomb, "coulomb", n, default=0.0)
        self.lengths, self.masses, self.com, self.inertias, self.viscous, self.coulomb = (
            frozen(a) for a in (lengths, masses, com, inertias, viscous, coulomb))
        self.functions = MappingProxyType(self._build())
        self._mapped: dict[tuple, ca.Function] = {}
        self._check_mass_matrix()

    def _check_mass_matrix(self) -> None:
        """Refuse an arm whose mass matrix is singular (a joint that moves nothing)."""
        for q in (np.zeros(self.n), np.linspace(0.3, 1.1, self.n)):
            M = np.array(self.functions["mass_matrix"](q))
            eig = np.linalg.eigvalsh(0.5 * (M + M.T))
            if not eig[0] > MASS_RTOL * max(eig[-1], 1e-300):
                raise ValueError(
                    f"the mass matrix is singular (eigenvalues {eig[0]:.3g} .. {eig[-1]:.3g} at "
                    f"q = {q.round(3).tolist()}): some joint moves no mass or inertia; every link "
                    "needs a positive inertia or a centre of mass away from its joint (com > 0)")

    def __repr__(self) -> str:
        return (f"PlanarArm(lengths={self.lengths.tolist()}, masses={self.masses.tolist()}, "
                f"com={self.com.tolist()}, inertias={self.inertias.tolist()}, "
                f"gravity={self.gravity}, viscous={self.viscous.tolist()}, "
                f"coulomb={self.coulomb.tolist()})")

    def _build(self) -> dict[str, ca.Function]:
        n = self.n
        q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
        qdd, tau = ca.SX.sym("qdd", n), ca.SX.sym("tau", n)
        joint, phi, omega = ca.SX.zeros(2, 1), 0, 0
        points, kinetic, potential = [joint], 0, 0
        for i in range(n):
            phi, omega = phi + q[i], omega + qd[i]
            axis = ca.vertcat(ca.cos(phi), ca.sin(phi))
            centre = joint + self.com[i] * axis
            v = ca.jtimes(centre, q, qd)
            kinetic += 0.5 * self.masses[i] * ca.dot(v, v) + 0.5 * self.inertias[i] * omega**2
            potential += self.masses[i] * self.gravity * centre[1]
            joint = joint + self.lengths[i] * axis
            points.append(joint)
        mass = ca.simplify(ca.hessian(kinetic, qd)[0])
        coriolis = ca.jtimes(ca.mtimes(mass, qd), q, qd) - ca.gradient(kinetic, q)
        gravity = ca.gradient(potential, q)
        friction = (ca.DM(self.viscous) * qd
                    + ca.DM(self.coulomb) * ca.tanh(qd / COULOMB_SMOOTHING))
        bias = coriolis + gravity + friction
        F = ca.Function
        return {
            "forward_kinematics": F("forward_kinematics", [q], [joint], ["q"], ["x"]),
            "joint_positions": F("joint_positions", [q], [ca.horzcat(*points)], ["q"], ["P"]),
            "jacobian": F("jacobian", [q], [ca.jacobian(joint, q)], ["q"], ["J"]),
            "mass_matrix": F("mass_matrix", [q], [mass], ["q"], ["M"]),
            "gravity": F("gravity", [q], [gravity], ["q"], ["g"]),
            "coriolis": F("coriolis", [q, qd], [coriolis], ["q", "qd"], ["c"]),
            "friction": F("friction", [qd], [friction], ["qd"], ["tau_f"]),
            "inverse_dynamics": F("inverse_dynamics", [q, qd, qdd],
                                  [ca.mtimes(mass, qdd) + bias],
                                  ["q", "qd", "qdd"], ["tau"]),
            "forward_dynamics": F("forward_dynamics", [q, qd, tau],
                                  [ca.solve(mass, tau - bias)],
                                  ["q", "qd", "tau"], ["qdd"]),
            "energy": F("energy", [q, qd], [kinetic + potential], ["q", "qd"], ["E"]),
        }

    def _states(self, value, name: str, rows: int | None = None) -> np.ndarray:
        rows = self.n if rows is None else rows
        arr = as_array(value, name, finite=False)
        if arr.ndim not in (1, 2) or arr.shape[0] != rows or (arr.ndim == 2
                                                              and arr.shape[1] < 1):
            raise DimensionError(f"{name} must have shape {shape_text((rows,))} or "
                                 f"{shape_text((rows, 'N'))} with N >= 1, "
                                 f"got {shape_text(arr.shape)}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or infinite values")
        return arr

    def _evaluate(self, fname: str, **arguments):
        names = list(arguments)
        arrays = [self._states(arguments[k], k) for k in names]
        for name, arr in zip(names[1:], arrays[1:], strict=True):
            if arr.shape != arrays[0].shape:
                raise DimensionError(f"{name} must have the shape of {names[0]}, "
                                     f"{shape_text(arrays[0].shape)}, "
                                     f"got {shape_text(arr.shape)}")
        kind = ("matrix" if fname in _MATRIX_OUTPUTS
                else "scalar" if fname == "energy" else "vector")
        if arrays[0].ndim == 1:
            return _to_numpy(self.functions[fname].call(arrays)[0], None, kind)
        N = arrays[0].shape[1]
        key = (fname, N)
        if key not in self._mapped:
            self._mapped[key] = self.functions[fname].map(N)
        return _to_numpy(self._mapped[key].call(arrays)[0], N, kind)

    def forward_kinematics(self, q: ArrayLike) -> np.ndarray:
        """Tip position.

        Parameters
        ----------
        q : array_like, shape (n,) or (n, N)
            Joint angles (rad).

        Returns
        -------
        numpy.ndarray, shape (2,) or (2, N)

        Raises
        ------
        DimensionError
            If ``q`` is not shaped ``(n,)`` or ``(n, N)``.
        ValueError
            If ``q`` holds NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0, 0.5], [1.0, 1.0], [0.5, 0.25], [0.0, 0.0])
        >>> arm.forward_kinematics([[0.0, np.pi / 2], [0.0, 0.0]]).round(12) + 0.0
        array([[1.5, 0. ],
               [0. , 1.5]])
        """
        return self._evaluate("forward_kinematics", q=q)

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """Tip Jacobian ``dx/dq`` (``casadi.jacobian`` of the tip position).

        Parameters
        ----------
        q : array_like, shape (n,) or (n, N)
            Joint angles (rad).

        Returns
        -------
        numpy.ndarray, shape (2, n) or (2, n, N)

        Raises
        ------
        DimensionError
            If ``q`` is not shaped ``(n,)`` or ``(n, N)``.
        ValueError
            If ``q`` holds NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0, 1.0], [1.0, 1.0], [0.5, 0.5], [0.0, 0.0])
        >>> arm.jacobian([0.0, 0.0]).round(12) + 0.0
        array([[0., 0.],
               [2., 1.]])
        """
        return self._evaluate("jacobian", q=q)

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Joint-space mass matrix ``M(q)`` (symmetric positive definite).

        Parameters
        ----------
        q : array_like, shape (n,) or (n, N)
            Joint angles (rad).

        Returns
        -------
        numpy.ndarray, shape (n, n) or (n, n, N)

        Raises
        ------
        DimensionError
            If ``q`` is not shaped ``(n,)`` or ``(n, N)``.
        ValueError
            If ``q`` holds NaN or infinite values.

        Examples
        --------
        >>> PlanarArm([1.0], [2.0], [0.5], [0.1]).mass_matrix([0.3]).round(12)
        array([[0.6]])
        """
        return self._evaluate("mass_matrix", q=q)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> np.ndarray:
        """Joint torques of eq. 18, ``M(q) qdd + C(q, qd) qd + g(q)``, plus friction.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,) or (n, N)
            Joint angles, velocities and accelerations, all of one shape.

        Returns
        -------
        numpy.ndarray, shape (n,) or (n, N)

        Raises
        ------
        DimensionError
            If an argument is not shaped ``(n,)`` or ``(n, N)``, or the shapes differ.
        ValueError
            If an argument holds NaN or infinite values.
        DivergenceError
            If the torques overflow; the message names the argument that is too large.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [2.0], [0.5], [0.1], gravity=10.0)
        >>> arm.inverse_dynamics([0.0], [0.0], [1.0]).round(12)
        array([10.6])
        """
        tau = self._evaluate("inverse_dynamics", q=q, qd=qd, qdd=qdd)
        return self._finite_dynamics(tau, "inverse_dynamics", q, qd, qdd, "qdd")

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """Joint accelerations: ``M(q) qdd = tau - C(q, qd) qd - g(q) - friction``.

        Parameters
        ----------
        q, qd, tau : array_like, shape (n,) or (n, N)
            Joint angles, velocities and torques, all of one shape.

        Returns
        -------
        numpy.ndarray, shape (n,) or (n, N)

        Raises
        ------
        DimensionError
            If an argument is not shaped ``(n,)`` or ``(n, N)``, or the shapes differ.
        ValueError
            If an argument holds NaN or infinite values.
        DivergenceError
            If the accelerations are not finite: the message says whether ``M(q)`` is
            singular or which argument is too large.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [2.0], [0.5], [0.1], gravity=10.0)
        >>> arm.forward_dynamics([0.0], [0.0], [10.6]).round(12)
        array([1.])
        """
        qdd = self._evaluate("forward_dynamics", q=q, qd=qd, tau=tau)
        return self._finite_dynamics(qdd, "forward_dynamics", q, qd, tau, "tau")

    def _finite_dynamics(self, out, what: str, q, qd, other, other_name: str):
        """``out`` if finite, else :class:`DivergenceError` naming the cause: a singular
        ``M(q)``, or the argument whose size overflows (found by setting it to zero)."""
        if all_finite(np.asarray(out, dtype=float)):
            return out
        M = np.asarray(self.mass_matrix(q), dtype=float)
        blocks = (M[..., None] if M.ndim == 2 else M).transpose(2, 0, 1)
        with np.errstate(all="ignore"):
            cond = np.linalg.cond(blocks) if all_finite(blocks) else np.array([np.inf])
        fname = what
        zero = {"qd": np.zeros_like(np.asarray(qd, dtype=float)),
                other_name: np.zeros_like(np.asarray(other, dtype=float))}
        args = {"q": q, "qd": qd, other_name: other}
        if not np.all(cond < 1e15):
            cause = "the mass matrix M(q) is singular at the given q"
        elif all_finite(np.asarray(self._evaluate(fname, **{**args, "qd": zero["qd"]}))):
            cause = (f"the velocities qd are too large (max |qd| = "
                     f"{np.abs(np.asarray(qd, dtype=float)).max():.3g} rad/s): the Coriolis "
                     "and centrifugal torques C(q, qd) qd, quadratic in qd, overflow")
        elif all_finite(np.asarray(self._evaluate(fname, **{**args, other_name: zero[
                other_name]}))):
            cause = (f"{other_name} is too large (max |{other_name}| = "
                     f"{np.abs(np.asarray(other, dtype=float)).max():.3g})")
        else:
            cause = "qd and " + other_name + " are too large for floating-point arithmetic"
        raise DivergenceError(f"{what} is not finite: {cause}")

    def energy(self, q: ArrayLike, qd: ArrayLike) -> float | np.ndarray:
        """Mechanical energy, kinetic plus potential (potential zero at y = 0).

        Parameters
        ----------
        q, qd : array_like, shape (n,) or (n, N)
            Joint angles and velocities, of one shape.

        Returns
        -------
        float or numpy.ndarray of shape (N,)

        Raises
        ------
        DimensionError
            If an argument is not shaped ``(n,)`` or ``(n, N)``, or the shapes differ.
        ValueError
            If an argument holds NaN or infinite values.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [2.0], [0.5], [0.1], gravity=10.0)
        >>> round(arm.energy([np.pi / 2], [1.0]), 12)
        10.3
        """
        return self._evaluate("energy", q=q, qd=qd)

    def _point_function(self, link: int) -> ca.Function:
        """``(q, qd, qdd, along, across) -> (p, v, a)`` of a point fixed to ``link``."""
        key = ("point", link)
        if key not in self._mapped:  # cached beside the mapped Functions
            n = self.n
            q, qd, qdd = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
            along, across = ca.SX.sym("along"), ca.SX.sym("across")
            joint, phi = ca.SX.zeros(2, 1), 0
            for i in range(link + 1):
                phi = phi + q[i]
                axis = ca.vertcat(ca.cos(phi), ca.sin(phi))
                normal = ca.vertcat(-ca.sin(phi), ca.cos(phi))
                point = joint + along * axis + across * normal
                joint = joint + self.lengths[i] * axis
            v = ca.jtimes(point, q, qd)
            a = ca.jtimes(v, q, qd) + ca.jtimes(v, qd, qdd)
            self._mapped[key] = ca.Function("point_motion", [q, qd, qdd, along, across],
                                            [point, v, a],
                                            ["q", "qd", "qdd", "along", "across"],
                                            ["p", "v", "a"])
        return self._mapped[key]

    def point_motion(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, along: float,
                     across: float = 0.0,
                     link: int = -1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration of a point fixed to a link.

        The point lies ``along`` from the link's joint along the link and ``across``
        perpendicular to it (counter-clockwise positive).  Its velocity is
        ``J_p(q) qd`` and its acceleration ``J_p(q) qdd + J̇_p(q, qd) qd``, both by
        CasADi automatic differentiation of its position.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (n,) or (n, N)
            Joint angles, velocities and accelerations, all of one shape.
        along, across : float
            The point's coordinates in the link's frame (m).
        link : int, default -1
            Index of the link (negative counts from the last).

        Returns
        -------
        p, v, a : numpy.ndarray, shape (2,) or (2, N)

        Raises
        ------
        DimensionError
            If an argument is not shaped ``(n,)`` or ``(n, N)``, or the shapes differ.
        ValueError
            If an argument holds NaN or infinite values or ``link`` is out of range.

        Examples
        --------
        >>> arm = PlanarArm([1.0], [1.0], [0.5], [0.0])
        >>> p, v, a = arm.point_motion([0.0], [2.0], [0.0], along=0.5)
        >>> p.round(12) + 0.0, v.round(12) + 0.0, a.round(12) + 0.0
        (array([0.5, 0. ]), array([0., 1.]), array([-2.,  0.]))
        """
        if isinstance(link, bool) or not isinstance(link, int | np.integer) \
                or not -self.n <= link < self.n:
            raise ValueError(f"link must be an integer in [{-self.n}, {self.n - 1}], "
                             f"got {link!r}")
        along, across = real_scalar(along, "along"), real_scalar(across, "across")
        arrays = [self._states(v, k) for k, v in (("q", q), ("qd", qd), ("qdd", qdd))]
        for name, arr in zip(("qd", "qdd"), arrays[1:], strict=True):
            if arr.shape != arrays[0].shape:
                raise DimensionError(f"{name} must have the shape of q, "
                                     f"{shape_text(arrays[0].shape)}, "
                                     f"got {shape_text(arr.shape)}")
        link = int(link) % self.n
        f = self._point_function(link)
        if arrays[0].ndim == 1:
            out = f(*arrays, along, across)
            p, v, a = (np.array(o, dtype=float)[:, 0] for o in out)
            return p, v, a
        N = arrays[0].shape[1]
        key = ("point", link, N)
        if key not in self._mapped:
            self._mapped[key] = f.map(N)
        out = self._mapped[key](*arrays, np.full((1, N), along), np.full((1, N), across))
        p, v, a = (np.array(o, dtype=float) for o in out)
        return p, v, a

    def inverse_kinematics(self, x: ArrayLike, elbow: str = "up") -> np.ndarray:
        """Joint angles that put the tip at ``x`` (analytic, two links only).

        Parameters
        ----------
        x : array_like, shape (2,) or (2, N)
            Tip target(s).
        elbow : {"up", "down"}, default "up"
            ``"up"`` gives ``q2`` in ``[-pi, 0]``: the elbow lies on the
            counter-clockwise side of the shoulder-to-target line (above it for
            a target on the +x axis); ``"down"`` gives ``q2`` in ``[0, pi]``.

        Returns
        -------
        numpy.ndarray, shape (2,) or (2, N)
            Joint angles, ``q1`` wrapped into ``[-pi, pi)``.

        Raises
        ------
        NotImplementedError
            If the arm does not have exactly two links.
        ValueError
            If ``elbow`` is not "up" or "down", or a target is outside the
            reachable annulus ``[|l1 - l2|, l1 + l2]``.
        DimensionError
            If ``x`` is not shaped ``(2,)`` or ``(2, N)``.

        Examples
        --------
        >>> arm = PlanarArm([1.0, 1.0], [1.0, 1.0], [0.5, 0.5], [0.0, 0.0])
        >>> (arm.inverse_kinematics([1.0, 1.0]) / np.pi).round(12)
        array([ 0.5, -0.5])
        """
        if self.n != 2:
            raise NotImplementedError(
                f"inverse_kinematics is analytic for two-link arms only; this arm has "
                f"{self.n} links (solve forward_kinematics(q) = x numerically instead)")
        choice(elbow, "elbow", ("up", "down"))
        target = self._states(x, "x", rows=2)
        px, py = target[0], target[1]
        l1, l2 = self.lengths
        r = np.hypot(px, py)
        lo, hi = abs(l1 - l2), l1 + l2
        tol = 1e-12 * hi
        bad = np.flatnonzero(np.atleast_1d((r < lo - tol) | (r > hi + tol)))
        if bad.size:
            k = bad[0]
            where = "" if target.ndim == 1 else f" (sample {k})"
            dist = np.atleast_1d(r)[k]
            raise ValueError(
                f"target x{where} is unreachable: its distance from the shoulder is {dist:.6g}, "
                f"outside the reachable annulus [|l1-l2|, l1+l2] = [{lo:.6g}, {hi:.6g}]")
        c2 = np.clip((r**2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
        s2 = np.sqrt(1.0 - c2**2) * (-1.0 if elbow == "up" else 1.0)
        q2 = np.arctan2(s2, c2)
        q1 = np.arctan2(py, px) - np.arctan2(l2 * s2, l1 + l2 * c2)
        q1 = (q1 + np.pi) % (2 * np.pi) - np.pi
        return np.stack([q1, q2])


def _arm_of(name: str, parameters, overrides: dict) -> PlanarArm:
    """A :class:`PlanarArm` of a parameter set, some parameters overridden."""
    allowed = {*parameters, "viscous", "coulomb"}
    unknown = sorted(set(overrides) - allowed)
    if unknown:
        raise TypeError(f"{name} got unknown argument(s) {unknown}; "
                        f"allowed: {sorted(allowed)}")
    return PlanarArm(**{**parameters, **overrides})


def direct_drive_arm(**overrides) -> PlanarArm:
    """A plausible two-link direct-drive arm (representative values, not measured).

    Parameters
    ----------
    **overrides
        Any :class:`PlanarArm` argument (``lengths``, ``masses``, ``com``,
        ``inertias``, ``gravity``, ``viscous``, ``coulomb``) replacing the default of
        :data:`DIRECT_DRIVE_PARAMETERS`.

    Returns
    -------
    PlanarArm

    Raises
    ------
    TypeError
        If an override is not a :class:`PlanarArm` argument.

    Examples
    --------
    >>> direct_drive_arm(viscous=0.5).viscous
    array([0.5, 0.5])
    """
    return _arm_of("direct_drive_arm", DIRECT_DRIVE_PARAMETERS, overrides)


def serial_link_arm(**overrides) -> PlanarArm:
    """A three-joint planar direct-drive arm (:data:`SERIAL_LINK_PARAMETERS`, representative).

    Parameters
    ----------
    **overrides
        Any :class:`PlanarArm` argument replacing the default.

    Returns
    -------
    PlanarArm

    Raises
    ------
    TypeError
        If an override is not a :class:`PlanarArm` argument.

    Examples
    --------
    >>> serial_link_arm().n
    3
    """
    return _arm_of("serial_link_arm", SERIAL_LINK_PARAMETERS, overrides)


def pd_gains(arm: PlanarArm, q: ArrayLike, frequency: float = 2.0,
             damping: float = 0.65) -> tuple[np.ndarray, np.ndarray]:
    """Joint-by-joint PD gains for a natural frequency and damping ratio at a configuration.

    With ``M_ii`` the diagonal of the mass matrix at ``q``: ``kp_i = M_ii (2π f)²``,
    ``kd_i = 2 ζ sqrt(kp_i M_ii)``.

    Parameters
    ----------
    arm : PlanarArm
    q : array_like, shape (n,)
        The configuration (rad).
    frequency : float, default 2.0
        Natural frequency (Hz), positive.
    damping : float, default 0.65
        Damping ratio, positive.

    Returns
    -------
    kp, kd : numpy.ndarray, shape (n,)

    Raises
    ------
    TypeError
        If ``arm`` is not a PlanarArm.
    ValueError
        If ``frequency`` or ``damping`` is not positive and finite.

    Examples
    --------
    >>> kp, kd = pd_gains(PlanarArm([1.0], [1.0], [0.5], [0.0]), [0.0], frequency=1.0,
    ...                   damping=0.5)
    >>> round(float(kp[0] / (0.25 * (2 * np.pi) ** 2)), 12), round(float(kd[0]), 6)
    (1.0, 1.570796)
    """
    instance(arm, "arm", PlanarArm)
    frequency, damping = positive(frequency, "frequency"), positive(damping, "damping")
    m = np.diag(arm.mass_matrix(as_array(q, "q", shape=(arm.n,))))
    kp = m * (2 * np.pi * frequency) ** 2
    return kp, 2 * damping * np.sqrt(kp * m)
