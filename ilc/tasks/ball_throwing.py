"""Learning to throw a ball at a target with a ballistic model (Atkeson et al. 1988, Fig. 4).

The experiment
--------------
The last link of a two-link arm (:func:`~ilc.arm.model.direct_drive_arm`, upper arm
held at ``shoulder_angle``, default vertical) is a catapult.  Its link angle
``φ`` (from +x) follows a quintic (:func:`ilc.arm.trajectories.quintic`) from 225° to
45° — clockwise, through 180° and 90° — in ``T`` seconds; the ball is let go as
the link passes 135°, where the quintic is at its midpoint and fastest and the
ball leaves at 45° towards +x.  The *command* is the throw's duration ``T``.
A ball of radius ``R_b`` sitting at the radius ``r`` from the link's joint ``c``
leaves from and with::

    p_r = c + r (cos φ_r, sin φ_r),     v_r = r φ̇_r (-sin φ_r, cos φ_r)

The target is a plate ``plate_distance`` = 5 m from the shoulder (horizontally)
at ``target_height`` = 0.75 m, about the release height (0.77 m), where a 45°
throw is close to its range optimum.  The *outcome* is the height ``h`` at
which the ball crosses the plate's distance; the error is ``e = h - h_target``.

The model (gravity only, closed form)
-------------------------------------
With the ball at the link's end (``r = l2``) and let go exactly at 135°, a flight
without air gives, with ``d = D - p_x``::

    ĥ(T) = p_y + d v_y/v_x - g d² / (2 v_x²)  = a - b T²      (v ∝ 1/T)

so ``ĥ`` falls monotonically with ``T`` and no duration reaches a height of
``a`` (an infinitely fast, straight throw) or more.  ``ĥ⁻¹`` is the positive
root of that quadratic.

The true system (what the model ignores)
----------------------------------------
* **Air drag** on a 4 cm rubber ball: ``a = -g ŷ - k |v| v``,
  ``k = ρ c_d A / (2 m)``, ``c_d = 0.47`` (a sphere at Re ≈ 2·10⁴, subcritical),
  ``ρ = 1.2 kg/m³``, ``m = 45 g`` (solid rubber, 1.3 g/cm³), integrated with
  ``scipy.integrate.solve_ivp`` up to an event at the plate's distance.  On
  the default first throw (8.4 m/s, 25° up) it costs 7 cm of height at the plate.
* **A late release**: the latch lets go ``release_delay`` = 21 ms after the
  link passes 135° (a solenoid or electromagnet releases in 10–30 ms).  During
  the delay the link turns on by ``φ̇ · 21 ms`` — 20° at the default pace, the
  ball leaving at 115° — so the ball leaves flatter and, the quintic now
  decelerating, slower.  The overshoot grows with the speed ``∝ 1/T``: a faster
  throw loses more height to it.  This is what makes the *true* sensitivity
  ``∂h/∂T`` 3.2 times smaller than the model's (ratio 0.31 at the first
  command), the physical cause of slow learning: the model over-estimates how
  much a change of duration moves the ball, so each correction is too timid.
  (It also gives the true ``h(T)`` a maximum, about 1.5 m near ``T`` = 0.26 s:
  faster throws than that land lower.)
* **The ball's seat**: the ball sits in a cup whose centre is ``ball_offset``
  beyond the link's end; the model takes it at the end (``r = l2``).  This
  offset is the calibration knob for the first throw: with the delay above,
  ``ball_offset`` = 8.75 cm (:func:`calibrate_ball_offset`) puts the first throw
  ``T_1 = ĥ⁻¹(h_target)`` 28 cm above the target, as in the paper.  The true
  ball then leaves 17 % faster and 20° flatter than the model believes; the two
  errors nearly cancel in the first throw's height, but not in its slope —
  a model can predict one outcome well and still learn slowly.
* Optional throw-to-throw variability: a Gaussian jitter of the release delay
  (``variability`` seconds, seeded), off by default.  Each millisecond of
  jitter moves the ball about 7 cm, so a jitter of more than ~0.2 ms puts the
  2 cm hit out of reliable reach; the secant of ``refine_model`` amplifies it.

Learning
--------
Output-offset learning (eqs. 16–17): aim lower when hitting high, the model
deciding by how much::

    Δ_i = Δ_{i-1} - γ (h_{i-1} - h_target),   T_i = ĥ⁻¹(h_target + Δ_i),   Δ_1 = 0

(throws are numbered from 1; ``γ = gain`` = 1 is the paper's law).  Linearised,
``e_{i+1} = (1 - γ h'/ĥ') e_i``: with the calibrated true system the factor is
0.65–0.69 and the ball lands within its radius (2 cm) of the target on the
eighth throw, as in the paper — from the physics (the model's wrong slope), not
from a reduced gain.  The two true-system knobs were chosen for that: the delay
(21 ms) for the number of throws, then the ball offset for the first error.

``refine_model=True`` also improves the model during practice: the residual
``r_j = h_j - ĥ(T_j)`` of the last two throws is fitted by a line
``c(T) = r_k + c_1 (T - T_k)`` (a secant), and the next duration solves
``ĥ(T) + c(T) = h_target``.  With one throw, ``c_1 = 0`` and this is exactly the
output-offset step (``Δ_i = -r_{i-1}``); with two, the corrected model has the
true slope and learning is Newton-like (the paper's faster open triangles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ilc._results import Result, deprecated_alias
from ilc._typing import Axes
from ilc._validate import as_array, boolean, count, freeze_fields, non_negative, positive
from ilc._validate import seed as check_seed
from ilc.arm.model import PlanarArm, direct_drive_arm
from ilc.arm.trajectories import quintic

__all__ = [
    "BALL_OFFSET",
    "FIRST_THROW_ERROR",
    "RELEASE_DELAY",
    "Ball",
    "Catapult",
    "Release",
    "ThrowingResult",
    "ThrowingTask",
    "calibrate_ball_offset",
    "throwing",
]

#: Release latency of the true latch (s), chosen so that the learning needs about eight throws.
RELEASE_DELAY = 0.021


#: Distance of the ball's centre beyond the link's end in the true system (m), from
#: :func:`calibrate_ball_offset` with the defaults (first throw 28 cm high).
BALL_OFFSET = 0.0875


#: The paper's first throw: 28 cm above the target.
FIRST_THROW_ERROR = 0.28


@dataclass(frozen=True)
class Ball:
    """A ball for the throwing task (SI units).

    Parameters
    ----------
    diameter : float, default 0.04
    mass : float, default 0.045
    drag_coefficient : float, default 0.47
    air_density : float, default 1.2

    Raises
    ------
    ValueError
        If a parameter is not positive (``drag_coefficient`` and ``air_density``
        may be zero: no drag) or not finite.

    Examples
    --------
    >>> round(Ball().drag_constant, 6)
    0.007875
    """

    diameter: float = 0.04
    mass: float = 0.045
    drag_coefficient: float = 0.47
    air_density: float = 1.2

    def __post_init__(self):
        for name in ("diameter", "mass"):
            object.__setattr__(self, name, positive(getattr(self, name), name))
        for name in ("drag_coefficient", "air_density"):
            object.__setattr__(self, name, non_negative(getattr(self, name), name))

    @property
    def radius(self) -> float:
        """Ball radius (m)."""
        return self.diameter / 2

    @property
    def drag_constant(self) -> float:
        """``k = ρ c_d A / (2 m)`` (1/m): the drag deceleration is ``k |v| v``."""
        return self.air_density * self.drag_coefficient * math.pi * self.radius**2 / (
            2 * self.mass)


@dataclass(frozen=True)
class Release:
    """The ball's state when it leaves the catapult.

    Attributes
    ----------
    time, angle, rate : float
        Release time (s from the start of the throw), link angle (rad) and link
        angular velocity (rad/s).
    position, velocity : numpy.ndarray, shape (2,)
        The ball's centre and velocity (m, m/s).
    """

    time: float
    angle: float
    rate: float
    position: np.ndarray
    velocity: np.ndarray

    def __post_init__(self):
        freeze_fields(self)


@dataclass(frozen=True)
class Catapult:
    """A link swung on a quintic from ``start_angle`` to ``end_angle``, letting a ball go.

    Parameters
    ----------
    pivot : tuple of float
        The link's joint (m), shoulder at the origin.
    radius : float
        Distance of the ball's centre from the joint (m).
    start_angle, end_angle, release_angle : float
        Link angles from +x (rad): 225°, 45° and 135° by default.
    release_delay : float, default 0
        Time (s) from the link passing ``release_angle`` to the ball's release.

    Raises
    ------
    ValueError
        If ``radius`` is not positive, ``release_delay`` is negative, or
        ``release_angle`` is not strictly between the start and end angles.

    Examples
    --------
    >>> cat = Catapult(pivot=(0.0, 0.46), radius=0.44)
    >>> rel = cat.release(0.5)
    >>> round(rel.time, 12), round(math.degrees(rel.angle), 9)
    (0.25, 135.0)
    >>> round(rel.rate, 6) == round(-15 / 8 * math.pi / 0.5, 6)
    True
    """

    pivot: tuple[float, float]
    radius: float
    start_angle: float = math.radians(225.0)
    end_angle: float = math.radians(45.0)
    release_angle: float = math.radians(135.0)
    release_delay: float = 0.0
    _phase: float = field(init=False, repr=False, compare=False, default=0.5)

    def __post_init__(self):
        pivot = as_array(self.pivot, "pivot", shape=(2,))
        object.__setattr__(self, "pivot", (float(pivot[0]), float(pivot[1])))
        object.__setattr__(self, "radius", positive(self.radius, "radius"))
        for name in ("start_angle", "end_angle", "release_angle"):
            object.__setattr__(self, name, float(as_array(getattr(self, name), name, shape=())))
        object.__setattr__(self, "release_delay",
                           non_negative(self.release_delay, "release_delay"))
        lo, hi = sorted((self.start_angle, self.end_angle))
        if not lo < self.release_angle < hi:
            raise ValueError(f"release_angle {self.release_angle} must lie strictly between "
                             f"start_angle {self.start_angle} and end_angle {self.end_angle}")
        # phase s = t/T at which the quintic passes the release angle (independent of T)
        phase = brentq(lambda s: quintic(self.start_angle, self.end_angle, 1.0, [s])[0][0]
                       - self.release_angle, 0.0, 1.0, xtol=1e-15)
        object.__setattr__(self, "_phase", phase)

    def release(self, duration, extra_delay: float = 0.0) -> Release:
        """The ball's :class:`Release` for a throw of ``duration`` seconds (the command ``T``).

        ``extra_delay`` (s) is added to :attr:`release_delay` (throw-to-throw jitter).

        Raises
        ------
        ValueError
            If ``duration`` is not positive and finite, or the total delay puts
            the release outside the motion ``[0, T)``.
        """
        T = positive(duration, "duration")
        t = self._phase * T + self.release_delay + extra_delay
        if not 0 <= t < T:
            raise ValueError(f"the release at t = {t:.4g} s falls outside the throw's motion "
                             f"[0, {T:.4g}) s: release delay too long for this duration")
        angle, rate, _ = quintic(self.start_angle, self.end_angle, T, [t])
        phi, w = float(angle[0]), float(rate[0])
        e = np.array([math.cos(phi), math.sin(phi)])
        n = np.array([-math.sin(phi), math.cos(phi)])
        return Release(t, phi, w, np.array(self.pivot) + self.radius * e, self.radius * w * n)


class ThrowingTask:
    """The catapult, the gravity-only model and the true (drag, late release) system.

    Parameters
    ----------
    arm : PlanarArm, optional
        Two-link arm whose last link throws; default :func:`~ilc.arm.model.direct_drive_arm`.
    shoulder_angle : float, default π/2
        Angle of the upper arm, held still (rad).
    plate_distance : float, default 5.0
        Horizontal distance of the plate from the shoulder (m).
    target_height : float, default 0.75
        Height of the plate's centre (m).
    ball : Ball, optional
        Default :class:`Ball` ().
    release_delay : float, default RELEASE_DELAY
        The true latch's latency (s).
    ball_offset : float, default BALL_OFFSET
        The ball's centre beyond the link's end in the true system (m).
    drag : bool, default True
        Whether the true flight has air drag.

    Attributes
    ----------
    model_catapult, true_catapult : Catapult
        The model's (ball at the link's end, no delay) and the true catapult.
    gravity : float
        The arm's gravitational acceleration.

    Raises
    ------
    TypeError
        If ``arm`` is not a two-link PlanarArm or ``ball`` not a Ball.
    ValueError
        If a parameter is out of range or the plate is not beyond the release point.

    Examples
    --------
    >>> task = ThrowingTask()
    >>> T = task.model_duration(task.target_height)
    >>> round(task.model_height(T) - task.target_height, 12)
    0.0
    """

    def __init__(self, arm=None, *, shoulder_angle=math.pi / 2, plate_distance=5.0,
                 target_height=0.75, ball=None, release_delay=RELEASE_DELAY,
                 ball_offset=BALL_OFFSET, drag=True):
        arm = direct_drive_arm() if arm is None else arm
        if not isinstance(arm, PlanarArm) or arm.n != 2:
            raise TypeError(f"arm must be a two-link PlanarArm, got {arm!r}")
        ball = Ball() if ball is None else ball
        if not isinstance(ball, Ball):
            raise TypeError(f"ball must be a Ball, got {type(ball).__name__}")
        self.arm, self.ball, self.drag = arm, ball, bool(drag)
        self.shoulder_angle = float(as_array(shoulder_angle, "shoulder_angle", shape=()))
        self.plate_distance = float(as_array(plate_distance, "plate_distance", shape=()))
        self.target_height = float(as_array(target_height, "target_height", shape=()))
        self.gravity = float(arm.gravity)
        pivot = np.array(arm.functions["joint_positions"]([self.shoulder_angle, 0.0]))[:, 1]
        length = float(arm.lengths[-1])
        self.model_catapult = Catapult(tuple(pivot), length)
        self.true_catapult = Catapult(tuple(pivot),
                                      length + non_negative(ball_offset, "ball_offset"),
                                      release_delay=release_delay)
        self._model_release = self.model_catapult.release(1.0)
        p, v = self._model_release.position, self._model_release.velocity
        if not (v[0] > 0 and self.plate_distance > p[0]):
            raise ValueError(f"the plate at {self.plate_distance} m must lie beyond the release "
                             f"point x = {p[0]:.4g} m in the throwing direction")
        d = self.plate_distance - p[0]
        # ĥ(T) = a - b T²: release geometry is independent of T and v = v(1) / T
        self.limit = float(p[1] + d * v[1] / v[0])
        self._b = float(self.gravity * d**2 / (2 * v[0] ** 2))

    def model_height(self, duration) -> float:
        """Gravity-only closed-form crossing height at the plate's distance (m).

        Raises
        ------
        ValueError
            If ``duration`` is not positive and finite.
        """
        rel = self.model_catapult.release(duration)
        d = self.plate_distance - rel.position[0]
        vx, vy = rel.velocity
        return float(rel.position[1] + d * vy / vx - self.gravity * d**2 / (2 * vx**2))

    def model_slope(self, duration) -> float:
        """``dĥ/dT = -2 b T`` (m/s)."""
        T = float(as_array(duration, "duration", shape=()))
        return -2 * self._b * T

    def model_duration(self, height) -> float:
        """``ĥ⁻¹(h)``: the duration the model predicts crosses the plate at ``height``.

        Raises
        ------
        ValueError
            If no duration reaches ``height`` (it is at or above :attr:`limit`,
            the crossing height of an infinitely fast throw).
        """
        h = float(as_array(height, "height", shape=()))
        if h >= self.limit:
            raise ValueError(f"no throw duration reaches a height of {h:.4g} m at the plate: "
                             f"the model's crossing height is below {self.limit:.4g} m "
                             f"(the limit of an infinitely fast throw) for every duration")
        return math.sqrt((self.limit - h) / self._b)

    def flight(self, duration, *, true=True, extra_delay=0.0, drag=None):
        """Integrate a throw to the plate's distance.

        Parameters
        ----------
        duration : float
            The command ``T`` (s).
        true : bool, default True
            Throw with the true catapult (ball offset, late release) or the model's.
        extra_delay : float, default 0
            Release-delay jitter (s).
        drag : bool, optional
            Air drag on or off; default :attr:`drag` for the true catapult, off for
            the model's.

        Returns
        -------
        height : float
            Crossing height at the plate's distance (m).
        release : Release
        solution : scipy OdeResult
            The flight ``(x, y, vx, vy)`` from release to the plate.

        Raises
        ------
        ValueError
            If ``duration`` is invalid or the ball does not reach the plate.
        """
        catapult = self.true_catapult if true else self.model_catapult
        rel = catapult.release(duration, extra_delay)
        use_drag = (self.drag and true) if drag is None else bool(drag)
        k = self.ball.drag_constant if use_drag else 0.0
        g, D = self.gravity, self.plate_distance

        def rhs(_t, s):
            speed = math.hypot(s[2], s[3])
            return [s[2], s[3], -k * speed * s[2], -g - k * speed * s[3]]

        def plate(_t, s):
            return s[0] - D

        plate.terminal, plate.direction = True, 1
        sol = solve_ivp(rhs, (0.0, 30.0), [*rel.position, *rel.velocity], events=plate,
                        rtol=1e-11, atol=1e-12, dense_output=True)
        if not sol.t_events[0].size:
            raise ValueError(f"the ball thrown with duration {float(duration):.4g} s does not "
                             f"reach the plate's distance {D} m")
        return float(sol.y_events[0][0][1]), rel, sol

    def true_height(self, duration, extra_delay=0.0) -> float:
        """Crossing height of the true throw (m); see :meth:`flight`."""
        return self.flight(duration, extra_delay=extra_delay)[0]


def calibrate_ball_offset(first_error=FIRST_THROW_ERROR, **task_options) -> float:
    """The ball offset that puts the first throw ``first_error`` above the target.

    Parameters
    ----------
    first_error : float, default 0.28
        Desired height of the first throw ``T_1 = ĥ⁻¹(h_target)`` above the target (m).
    **task_options
        Other :class:`ThrowingTask` arguments (not ``ball_offset``).

    Returns
    -------
    float
        ``ball_offset`` (m), by a scalar root solve on [0, 0.3] m.

    Raises
    ------
    ValueError
        If no offset in [0, 0.3] m gives that first error.

    Examples
    --------
    >>> bool(abs(calibrate_ball_offset() - BALL_OFFSET) < 1e-3)
    True
    """
    first_error = float(as_array(first_error, "first_error", shape=()))
    base = ThrowingTask(**task_options, ball_offset=0.0)
    T1 = base.model_duration(base.target_height)

    def miss(offset):
        task = ThrowingTask(**task_options, ball_offset=offset)
        return task.true_height(T1) - task.target_height - first_error

    lo, hi = miss(0.0), miss(0.3)
    if lo * hi > 0:
        raise ValueError(f"no ball offset in [0, 0.3] m puts the first throw {first_error} m "
                         f"above the target (misses {lo + first_error:.3g} and "
                         f"{hi + first_error:.3g} m at the ends)")
    return float(brentq(miss, 0.0, 0.3, xtol=1e-9))


@dataclass(frozen=True, repr=False)
class ThrowingResult(Result):
    """A throwing run; throw ``k`` (numbered from 1) is entry ``k - 1``.

    A :class:`~ilc._results.Result`: its performance sequence is :attr:`error_norms`
    (miss distance, m), one entry per throw; ``first_below(hit_radius,
    relative=False)`` is the index of the first hit (:attr:`first_hit` is that plus
    1, the throw's number); ``plot()`` draws the heights against the plate;
    ``to_frame()`` has one row per throw.

    Attributes
    ----------
    commands, heights, predicted_heights : numpy.ndarray, shape (throws,)
        Throw durations ``T_i`` (s), true crossing heights at the plate's
        distance (m) and what the (unrefined) model predicted, ``ĥ(T_i)``.
    errors, error_norms : numpy.ndarray, shape (throws,)
        Signed heights above the target (m) and their magnitudes.
    release_angles : numpy.ndarray, shape (throws,)
        True link angles at release (rad).
    offsets : numpy.ndarray, shape (throws,)
        The output offset ``Δ_i`` aimed at (model height minus target) per throw.
    target_height, plate_distance, hit_radius : float
        The plate (m) and the hit tolerance, the ball's radius (m).
    refine_model : bool
        Whether the model was refined during practice.
    """

    commands: np.ndarray
    heights: np.ndarray
    predicted_heights: np.ndarray
    errors: np.ndarray
    error_norms: np.ndarray
    release_angles: np.ndarray
    offsets: np.ndarray
    target_height: float
    plate_distance: float
    hit_radius: float
    refine_model: bool

    index_name = "throw"
    frame_columns = ("commands", "heights", "predicted_heights", "errors", "offsets")

    @property
    def first_hit(self) -> int | None:
        """Number of the first throw within ``hit_radius`` of the target (1 = the first) or None."""
        k = self.first_below(self.hit_radius, relative=False)
        return None if k is None else k + 1

    @property
    def throws_to_hit(self) -> int | None:
        """Deprecated alias of :attr:`first_hit`."""
        deprecated_alias("ThrowingResult.throws_to_hit", "ThrowingResult.first_hit")
        return self.first_hit

    def _headline(self) -> str:
        hit = self.first_hit
        return (f"{'refined' if self.refine_model else 'fixed'} model, "
                + (f"hit on throw {hit}" if hit else "no hit"))

    def _numbers(self) -> dict:
        return {"throws": len(self.errors), "first_hit": self.first_hit,
                "first miss (m)": float(self.errors[0]) if len(self.errors) else None,
                "final miss (m)": float(self.errors[-1]) if len(self.errors) else None,
                "target_height": self.target_height, "plate_distance": self.plate_distance,
                "hit_radius": self.hit_radius, "refine_model": self.refine_model}

    def plot(self, ax: Axes | None = None, **kwargs: Any) -> Axes:
        """Height at the plate per throw, the target and the hit band.

        Returns
        -------
        matplotlib.axes.Axes
        """
        from ilc._plotting import plot_sequence

        n = np.arange(1, len(self.heights) + 1)
        ax = plot_sequence(self.heights, ax, x=n, xlabel="throw", ylabel="height at plate (m)",
                           log=False, label="height", **kwargs)
        ax.axhspan(self.target_height - self.hit_radius, self.target_height + self.hit_radius,
                   color="C2", alpha=0.2, label="hit")
        ax.axhline(self.target_height, color="C2", lw=0.8)
        ax.legend(fontsize=8)
        return ax

    def __post_init__(self):
        freeze_fields(self)


def _refined_duration(task: ThrowingTask, commands, heights) -> float:
    """Solve ``ĥ(T) + r_k + c1 (T - T_k) = h_target`` for the root nearest ``T_k``."""
    Tk, rk = commands[-1], heights[-1] - task.model_height(commands[-1])
    c1 = 0.0
    if len(commands) > 1 and commands[-1] != commands[-2]:
        r_prev = heights[-2] - task.model_height(commands[-2])
        c1 = (rk - r_prev) / (commands[-1] - commands[-2])
    # -b T² + c1 T + (a + rk - c1 Tk - h_t) = 0
    b, const = task._b, task.limit + rk - c1 * Tk - task.target_height
    roots = np.roots([-b, c1, const]) if b else np.array([])
    roots = roots[np.isreal(roots)].real
    roots = roots[roots > 0]
    if not roots.size:
        raise ValueError(f"the refined model (offset {rk:.4g} m, slope correction {c1:.4g} m/s) "
                         f"has no duration reaching the target height {task.target_height} m")
    return float(roots[np.argmin(np.abs(roots - Tk))])


def throwing(throws=12, refine_model=False, *, seed=None, gain=1.0, variability=0.0,
             **task_options) -> ThrowingResult:
    """Learn to hit a plate with a ball by output-offset learning on a ballistic model.

    Parameters
    ----------
    throws : int, default 12
        Number of throws (the first uses ``T_1 = ĥ⁻¹(h_target)``).
    refine_model : bool, default False
        Also correct the model from the last two throws (see the module docstring).
    seed : int, optional
        Seed of the release-delay jitter.
    gain : float, default 1
        ``γ`` of the offset update ``Δ_i = Δ_{i-1} - γ e_{i-1}`` (fixed model only).
    variability : float, default 0
        Standard deviation (s) of a per-throw jitter of the release delay.
    **task_options
        :class:`ThrowingTask` arguments: ``arm``, ``shoulder_angle``,
        ``plate_distance``, ``target_height``, ``ball``, ``release_delay``,
        ``ball_offset``, ``drag``.

    Returns
    -------
    ThrowingResult

    Raises
    ------
    ValueError
        If ``throws`` or ``variability`` is negative, ``gain`` is not positive, the
        target height is beyond the model's reach (no duration reaches it), or a
        learned command is invalid.
    TypeError
        If ``throws`` is not an integer or a task option is unknown.

    Examples
    --------
    >>> res = throwing(10)
    >>> bool(abs(res.errors[0] - 0.28) < 0.03), res.first_hit
    (True, 8)
    """
    throws = count(throws, "throws")
    gain = positive(gain, "gain")
    variability = non_negative(variability, "variability")
    refine_model = boolean(refine_model, "refine_model")
    rng = np.random.default_rng(check_seed(seed))
    task = ThrowingTask(**task_options)
    offset = 0.0
    commands, heights, angles, offsets = [], [], [], []  # type: ignore[var-annotated]
    for i in range(throws):
        if i and refine_model:
            T = _refined_duration(task, commands, heights)
            offset = task.model_height(T) - task.target_height
        else:
            if i:
                offset -= gain * (heights[-1] - task.target_height)
            T = task.model_duration(task.target_height + offset)
        jitter = variability * rng.standard_normal() if variability else 0.0
        h, rel, _ = task.flight(T, extra_delay=jitter)
        commands.append(T)
        heights.append(h)
        angles.append(rel.angle)
        offsets.append(offset)
    commands, heights = np.array(commands), np.array(heights)
    errors = heights - task.target_height
    return ThrowingResult(
        commands=commands, heights=heights,
        predicted_heights=np.array([task.model_height(T) for T in commands]),
        errors=errors, error_norms=np.abs(errors), release_angles=np.array(angles),
        offsets=np.array(offsets), target_height=task.target_height,
        plate_distance=task.plate_distance, hit_radius=task.ball.radius,
        refine_model=bool(refine_model))
