"""Tests of ilc.arm: kinematics, dynamics (vs textbook closed forms), trials and their Jacobians."""

import casadi as ca
import numpy as np
import pytest

from ilc.arm.model import (
    COULOMB_SMOOTHING,
    DEFAULT_KD,
    DEFAULT_KP,
    DIRECT_DRIVE_PARAMETERS,
    PlanarArm,
    direct_drive_arm,
)
from ilc.arm.trajectories import TABLE1
from ilc.arm.trial import ArmTrial
from ilc.core.signals import lift, unlift
from ilc.errors import DimensionError

THREE_LINKS = {"lengths": [0.5, 0.4, 0.3], "masses": [3.0, 2.0, 1.0], "com": [0.25, 0.2, 0.1],
               "inertias": [0.1, 0.05, 0.02]}


# ---------------------------------------------------------------------------------------------
# independent textbook formulas (numpy), two links with relative angles (Spong, Hutchinson &
# Vidyasagar, "Robot Modeling and Control", sec. 7.4), gravity along -y
# ---------------------------------------------------------------------------------------------
def textbook_terms(p, q, qd):
    """M(q), C(q, qd) (matrix, so that C qd are the velocity terms) and g(q) of a two-link arm."""
    (l1, _), (m1, m2), (c1, c2), (i1, i2), g = (p["lengths"], p["masses"], p["com"],
                                                p["inertias"], p["gravity"])
    cos2, sin2 = np.cos(q[1]), np.sin(q[1])
    m11 = m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2) + i1 + i2
    m12 = m2 * (c2**2 + l1 * c2 * cos2) + i2
    m22 = m2 * c2**2 + i2
    M = np.array([[m11, m12], [m12, m22]])
    h = -m2 * l1 * c2 * sin2
    C = np.array([[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0.0]])
    grav = np.array([(m1 * c1 + m2 * l1) * g * np.cos(q[0]) + m2 * c2 * g * np.cos(q[0] + q[1]),
                     m2 * c2 * g * np.cos(q[0] + q[1])])
    return M, C, grav


def textbook_tip(lengths, q):
    phi = np.cumsum(q, axis=0)
    lengths = np.asarray(lengths)[:, None] if np.ndim(q) == 2 else np.asarray(lengths)
    return np.array([np.sum(lengths * np.cos(phi), axis=0), np.sum(lengths * np.sin(phi), axis=0)])


@pytest.fixture(scope="module")
def arm():
    return direct_drive_arm()


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(20240518)


# ---------------------------------------------------------------------------------------------
# kinematics
# ---------------------------------------------------------------------------------------------
def test_forward_kinematics_matches_hand_formula(arm, rng):
    q = rng.uniform(-np.pi, np.pi, size=(2, 7))
    np.testing.assert_allclose(arm.forward_kinematics(q), textbook_tip(arm.lengths, q),
                               atol=1e-14)
    np.testing.assert_allclose(arm.forward_kinematics(q[:, 3]), textbook_tip(arm.lengths,
                                                                             q[:, 3]), atol=1e-14)
    arm3 = PlanarArm(**THREE_LINKS)
    q3 = rng.uniform(-np.pi, np.pi, size=(3, 5))
    np.testing.assert_allclose(arm3.forward_kinematics(q3),
                               textbook_tip(THREE_LINKS["lengths"], q3), atol=1e-14)
    P = np.array(arm3.functions["joint_positions"](q3[:, 0]))
    assert P.shape == (2, 4)
    np.testing.assert_allclose(P[:, 0], 0.0)
    np.testing.assert_allclose(P[:, -1], arm3.forward_kinematics(q3[:, 0]), atol=1e-14)


@pytest.mark.parametrize("params", [DIRECT_DRIVE_PARAMETERS, THREE_LINKS])
def test_tip_jacobian_matches_finite_differences(params, rng):
    arm = PlanarArm(**params)
    n = arm.n
    q = rng.uniform(-np.pi, np.pi, size=(n, 4))
    J = arm.jacobian(q)
    assert J.shape == (2, n, 4)
    eps = 1e-6
    for k in range(4):
        fd = np.column_stack([
            (arm.forward_kinematics(q[:, k] + eps * e) - arm.forward_kinematics(q[:, k] - eps * e))
            / (2 * eps) for e in np.eye(n)])
        np.testing.assert_allclose(J[:, :, k], fd, atol=1e-8)
        np.testing.assert_allclose(arm.jacobian(q[:, k]), J[:, :, k], atol=1e-15)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_inverse_kinematics_round_trip(arm, rng, elbow):
    l1, l2 = arm.lengths
    radius = rng.uniform(abs(l1 - l2) + 1e-3, l1 + l2 - 1e-3, size=9)
    angle = rng.uniform(-np.pi, np.pi, size=9)
    x = np.array([radius * np.cos(angle), radius * np.sin(angle)])
    q = arm.inverse_kinematics(x, elbow=elbow)
    assert q.shape == (2, 9)
    np.testing.assert_allclose(arm.forward_kinematics(q), x, atol=1e-12)
    assert np.all(q[1] < 0) if elbow == "up" else np.all(q[1] > 0)
    assert np.all((-np.pi <= q[0]) & (q[0] < np.pi))
    single = arm.inverse_kinematics(x[:, 0], elbow=elbow)
    assert single.shape == (2,)
    np.testing.assert_allclose(single, q[:, 0])


def test_inverse_kinematics_elbow_up_is_above_for_target_on_x_axis(arm):
    x = np.array([0.6, 0.0])
    for elbow, above in (("up", True), ("down", False)):
        q = arm.inverse_kinematics(x, elbow=elbow)
        elbow_y = arm.lengths[0] * np.sin(q[0])
        assert (elbow_y > 0) == above
    # annulus boundaries are reachable (stretched and folded)
    np.testing.assert_allclose(arm.inverse_kinematics([arm.lengths.sum(), 0.0]), [0.0, 0.0],
                               atol=1e-7)
    q = arm.inverse_kinematics([0.0, 0.02])  # |l1 - l2| = 0.02
    np.testing.assert_allclose(abs(q[1]), np.pi, atol=1e-6)


def test_inverse_kinematics_errors(arm):
    with pytest.raises(ValueError, match=r"distance from the shoulder is 1\.*.*annulus "
                                         r"\[\|l1-l2\|, l1\+l2\] = \[0\.02, 0\.9\]"):
        arm.inverse_kinematics([1.0, 0.0])
    with pytest.raises(ValueError, match=r"\(sample 1\).*distance from the shoulder is 0\.01"):
        arm.inverse_kinematics([[0.5, 0.01], [0.0, 0.0]])
    with pytest.raises(ValueError, match="elbow must be one of 'up', 'down', got 'left'"):
        arm.inverse_kinematics([0.5, 0.0], elbow="left")
    with pytest.raises(DimensionError, match=r"x must have shape \(2,\) or \(2, N\)"):
        arm.inverse_kinematics([0.5, 0.0, 0.0])
    with pytest.raises(NotImplementedError, match="two-link arms only; this arm has 3 links"):
        PlanarArm(**THREE_LINKS).inverse_kinematics([0.5, 0.0])


# ---------------------------------------------------------------------------------------------
# dynamics
# ---------------------------------------------------------------------------------------------
def test_inverse_dynamics_matches_textbook_equations(arm, rng):
    p = dict(DIRECT_DRIVE_PARAMETERS)
    q, qd, qdd = rng.uniform(-4, 4, size=(3, 2, 25))
    tau = arm.inverse_dynamics(q, qd, qdd)
    assert tau.shape == (2, 25)
    M_all = arm.mass_matrix(q)
    for k in range(25):
        M, C, g = textbook_terms(p, q[:, k], qd[:, k])
        expected = M @ qdd[:, k] + C @ qd[:, k] + g
        np.testing.assert_allclose(tau[:, k], expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(arm.inverse_dynamics(q[:, k], qd[:, k], qdd[:, k]),
                                   expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(M_all[:, :, k], M, rtol=1e-13)
        np.testing.assert_allclose(arm.functions["gravity"](q[:, k]).full().ravel(), g,
                                   rtol=1e-13)
        np.testing.assert_allclose(arm.functions["coriolis"](q[:, k], qd[:, k]).full().ravel(),
                                   C @ qd[:, k], rtol=1e-12, atol=1e-12)


def test_friction_terms(rng):
    viscous, coulomb = np.array([0.7, 0.3]), np.array([1.5, 0.4])
    plain = direct_drive_arm()
    rough = direct_drive_arm(viscous=viscous, coulomb=coulomb)
    q, qd, qdd = rng.uniform(-3, 3, size=(3, 2, 10))
    friction = viscous[:, None] * qd + coulomb[:, None] * np.tanh(qd / COULOMB_SMOOTHING)
    np.testing.assert_allclose(rough.inverse_dynamics(q, qd, qdd),
                               plain.inverse_dynamics(q, qd, qdd) + friction, rtol=1e-12)
    scalar = direct_drive_arm(viscous=0.7)
    np.testing.assert_array_equal(scalar.viscous, [0.7, 0.7])


@pytest.mark.parametrize("params", [DIRECT_DRIVE_PARAMETERS, THREE_LINKS])
@pytest.mark.parametrize("friction", [False, True])
def test_forward_dynamics_inverts_inverse_dynamics(params, friction, rng):
    extra = {"viscous": 0.4, "coulomb": 0.8} if friction else {}
    arm = PlanarArm(**params, **extra)
    q, qd, qdd = rng.uniform(-3, 3, size=(3, arm.n, 12))
    np.testing.assert_allclose(arm.forward_dynamics(q, qd, arm.inverse_dynamics(q, qd, qdd)),
                               qdd, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(
        arm.forward_dynamics(q[:, 0], qd[:, 0], arm.inverse_dynamics(q[:, 0], qd[:, 0],
                                                                     qdd[:, 0])),
        qdd[:, 0], rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("params", [DIRECT_DRIVE_PARAMETERS, THREE_LINKS])
def test_mass_matrix_symmetric_positive_definite(params, rng):
    arm = PlanarArm(**params)
    q = rng.uniform(-np.pi, np.pi, size=(arm.n, 40))
    M = arm.mass_matrix(q)
    assert M.shape == (arm.n, arm.n, 40)
    for k in range(40):
        np.testing.assert_allclose(M[:, :, k], M[:, :, k].T, rtol=1e-14)
        assert np.linalg.eigvalsh(M[:, :, k]).min() > 0
    # M = hessian of T in qd: it must not depend on qd, and 0.5 qd^T M qd = T (no gravity)
    no_gravity = PlanarArm(**{**dict(params), "gravity": 0.0})
    qd = rng.normal(size=arm.n)
    kinetic = 0.5 * qd @ no_gravity.mass_matrix(q[:, 0]) @ qd
    np.testing.assert_allclose(no_gravity.energy(q[:, 0], qd), kinetic, rtol=1e-13)
    q_sym, qd_sym = ca.SX.sym("q", arm.n), ca.SX.sym("qd", arm.n)
    assert not ca.depends_on(arm.functions["mass_matrix"](q_sym), qd_sym)


def test_default_gains_match_their_documented_loop_shape(arm):
    inertia = np.diag(arm.mass_matrix([0.0, 0.0]))  # stretched arm
    kp, kd = np.array(DEFAULT_KP), np.array(DEFAULT_KD)
    np.testing.assert_allclose(np.sqrt(kp / inertia) / (2 * np.pi), [2.0, 2.6], atol=0.05)
    np.testing.assert_allclose(kd / (2 * np.sqrt(kp * inertia)), [0.64, 0.68], atol=0.01)


def test_named_functions(arm):
    f = arm.functions
    assert set(f) >= {"forward_kinematics", "jacobian", "mass_matrix", "inverse_dynamics",
                      "forward_dynamics", "energy"}
    assert f["inverse_dynamics"].name_in() == ["q", "qd", "qdd"]
    assert f["inverse_dynamics"].name_out() == ["tau"]
    assert f["forward_dynamics"].name_in() == ["q", "qd", "tau"]
    assert f["jacobian"].size_out(0) == (2, 2)
    with pytest.raises(TypeError):
        f["energy"] = None


def test_energy_conserved_in_free_motion():
    """Free swing (no friction, no feedback, zero torque) for 2 s at dt = 1 ms, RK4.

    The drift is measured relative to the peak kinetic energy (the energy the arm
    exchanges).  RK4's global error is O(h⁴); with the fastest joint speed here
    ~22 rad/s, (h ω)⁴ ≈ 2e-7 bounds the relative drift per unit time scale, and
    the observed drift is ~1e-9.  We assert 1e-7, and that halving dt cuts the
    drift by at least 8 (fourth order would give 16).
    """
    arm = direct_drive_arm()
    drifts = []
    for dt in (1e-3, 5e-4):
        N = round(2.0 / dt)
        zeros = np.zeros((2, N))
        trial = ArmTrial(arm, zeros, zeros, kp=0.0, kd=0.0, dt=dt, q0=[0.3, 1.0], qd0=[0, 0])
        run = trial.run(zeros)
        E = arm.energy(run.q, run.qd)
        kinetic = E - arm.energy(run.q, np.zeros_like(run.qd))
        assert kinetic.max() > 10.0  # it really swings
        drifts.append(np.abs(E - E[0]).max() / kinetic.max())
    assert drifts[0] < 1e-7
    assert drifts[1] < drifts[0] / 8


def test_energy_decreases_with_friction():
    arm = direct_drive_arm(viscous=0.2, coulomb=0.3)
    N = 2000
    zeros = np.zeros((2, N))
    run = ArmTrial(arm, zeros, zeros, kp=0.0, kd=0.0, q0=[0.3, 1.0], qd0=[0, 0]).run(zeros)
    E = arm.energy(run.q, run.qd)
    assert np.all(np.diff(E) < 0)
    assert E[-1] < E[0] - 5.0


def test_arm_parameter_validation():
    good = dict(THREE_LINKS)
    cases = [
        ({"lengths": [[0.5, 0.4]]}, DimensionError, r"lengths must have 1 dimension"),
        ({"lengths": []}, DimensionError, r"lengths must hold at least one link"),
        ({"lengths": [0.5, -0.4, 0.3]}, ValueError, r"lengths must be positive"),
        ({"masses": [1.0, 2.0]}, DimensionError, r"masses must have shape \(3,\), got \(2,\)"),
        ({"masses": [1.0, 0.0, 1.0]}, ValueError, r"masses must be positive"),
        ({"com": [0.1, np.nan, 0.1]}, ValueError, r"com contains NaN"),
        ({"inertias": [0.1, -0.1, 0.1]}, ValueError, r"inertias must be non-negative"),
        ({"inertias": [0.1, 0.1]}, DimensionError, r"inertias must have shape \(3,\)"),
        ({"gravity": [9.81, 0.0]}, DimensionError, r"gravity must have shape \(\)"),
        ({"gravity": np.inf}, ValueError, r"gravity must be a finite real number"),
        ({"viscous": [0.1, 0.1]}, DimensionError,
         r"viscous must be a scalar or have shape \(3,\), got \(2,\)"),
        ({"coulomb": -1.0}, ValueError, r"coulomb must be non-negative"),
    ]
    for override, error, message in cases:
        with pytest.raises(error, match=message):
            PlanarArm(**{**good, **override})
    with pytest.raises(TypeError, match=r"unknown argument\(s\) \['length'\]"):
        direct_drive_arm(length=(1.0, 1.0))
    PlanarArm(**{**good, "com": [-0.1, 0.6, 0.0]})  # com outside [0, l] is allowed


def test_state_argument_validation(arm):
    with pytest.raises(DimensionError, match=r"q must have shape \(2,\) or \(2, N\).*got \(3,\)"):
        arm.mass_matrix([0.0, 0.0, 0.0])
    with pytest.raises(DimensionError, match=r"q must have shape \(2,\) or .*got \(2, 2, 2\)"):
        arm.forward_kinematics(np.zeros((2, 2, 2)))
    with pytest.raises(DimensionError, match=r"with N >= 1, got \(2, 0\)"):
        arm.jacobian(np.zeros((2, 0)))
    with pytest.raises(ValueError, match="qd contains NaN or infinite values"):
        arm.inverse_dynamics([0, 0], [np.nan, 0], [0, 0])
    with pytest.raises(DimensionError,
                       match=r"qdd must have the shape of q, \(2, 3\), got \(2, 4\)"):
        arm.inverse_dynamics(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(DimensionError, match=r"tau must have the shape of q, \(2,\), got \(2, 1\)"):
        arm.forward_dynamics([0, 0], [0, 0], [[0], [0]])
    with pytest.raises(DimensionError, match=r"qd must have shape \(2,\) or \(2, N\)"):
        arm.energy([0, 0], [0])


def test_single_and_batched_agree(arm, rng):
    q, qd = rng.normal(size=(2, 2, 3))
    E = arm.energy(q, qd)
    assert E.shape == (3,)
    assert isinstance(arm.energy(q[:, 1], qd[:, 1]), float)
    np.testing.assert_allclose([arm.energy(q[:, k], qd[:, k]) for k in range(3)], E)
    one = PlanarArm([1.0], [2.0], [0.5], [0.1])
    assert one.mass_matrix([0.1]).shape == (1, 1)
    assert one.mass_matrix([[0.1, 0.2]]).shape == (1, 1, 2)
    assert one.inverse_dynamics([0.1], [0.0], [0.0]).shape == (1,)


# ---------------------------------------------------------------------------------------------
# trials
# ---------------------------------------------------------------------------------------------
def numpy_closed_loop(p, x0, u, q_ref, qd_ref, kp, kd, dt, meas_noise):
    """Independent numpy version of the trial: digital PD, ZOH torque, one RK4 step per sample."""

    def rate(x, tau):
        M, C, g = textbook_terms(p, x[:2], x[2:])
        return np.concatenate([x[2:], np.linalg.solve(M, tau - C @ x[2:] - g)])

    x, states, applied = np.array(x0, float), [np.array(x0, float)], []
    for t in range(u.shape[1]):
        meas = x + meas_noise[:, t]
        tau = u[:, t] + kp * (q_ref[:, t] - meas[:2]) + kd * (qd_ref[:, t] - meas[2:])
        k1 = rate(x, tau)
        k2 = rate(x + dt / 2 * k1, tau)
        k3 = rate(x + dt / 2 * k2, tau)
        k4 = rate(x + dt * k3, tau)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(x)
        applied.append(tau)
    return np.array(states).T, np.array(applied).T


@pytest.fixture(scope="module")
def table1():
    _, q, qd, qdd = TABLE1.sample(1e-3)
    return q, qd, qdd


def test_trial_matches_independent_numpy_simulation(arm, table1):
    q, qd, qdd = table1
    N = 60
    q_ref, qd_ref = q[:, :N], qd[:, :N]
    u = arm.inverse_dynamics(q_ref, qd_ref, qdd[:, :N]) + 2.0
    kp, kd = np.array(DEFAULT_KP), np.array(DEFAULT_KD)
    trial = ArmTrial(arm, q_ref, qd_ref, kp=kp, kd=kd, q0=q_ref[:, 0] + 0.01,
                     noise=[1e-3, 2e-3, 1e-2, 2e-2], seed=7)
    run = trial.run(u)
    noise = np.vstack([run.q_meas - run.q, run.qd_meas - run.qd])
    states, applied = numpy_closed_loop(dict(DIRECT_DRIVE_PARAMETERS), trial.x0, u, q_ref,
                                        qd_ref, kp, kd, trial.dt, noise)
    np.testing.assert_allclose(np.vstack([run.q, run.qd]), states, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(run.tau, applied, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(run.tau, run.tau_ff + run.tau_fb, rtol=1e-15)
    np.testing.assert_array_equal(run.tau_ff, u)
    np.testing.assert_allclose(run.t, trial.dt * np.arange(N + 1))
    assert run.q.shape == run.qd.shape == run.q_meas.shape == (2, N + 1)
    assert run.tau.shape == run.tau_fb.shape == (2, N)


def test_trial_output_window_and_attributes(arm, table1):
    q, qd, _ = table1
    trial = ArmTrial(arm, q[:, :40], qd[:, :40], kp=DEFAULT_KP, kd=DEFAULT_KD)
    assert (trial.N, trial.dt, trial.n_inputs, trial.n_outputs, trial.delay) == (40, 1e-3, 2, 4, 1)
    assert trial.arm is arm
    u = np.ones((2, 40))
    y, run = trial(u), trial.run(u)
    assert y.shape == (4, 40)
    np.testing.assert_array_equal(y, np.vstack([run.q[:, 1:], run.qd[:, 1:]]))
    # relative degree 1: changing u(t) leaves samples 1..t unchanged and moves sample t+1
    bumped = u.copy()
    bumped[:, 10] += 5.0
    y2 = trial(bumped)
    np.testing.assert_array_equal(y2[:, :10], y[:, :10])
    assert np.all(np.abs(y2[2:, 10] - y[2:, 10]) > 1e-4)
    np.testing.assert_array_equal(run.q[:, 0], q[:, 0])  # defaults: start on the reference


def test_feedforward_from_model_tracks_table1(arm, table1):
    q, qd, qdd = table1
    N = q.shape[1] - 1
    trial = ArmTrial(arm, q[:, :N], qd[:, :N], kp=DEFAULT_KP, kd=DEFAULT_KD)
    desired = np.vstack([q[:, 1:], qd[:, 1:]])
    error_fb = np.abs(trial(np.zeros((2, N)))[:2] - desired[:2]).max()
    error_ff = np.abs(trial(arm.inverse_dynamics(q[:, :N], qd[:, :N], qdd[:, :N]))[:2]
                      - desired[:2]).max()
    assert error_fb > 0.05  # PD alone lags
    assert error_ff < 0.02 * error_fb  # the exact model's feedforward nearly removes the error


def test_trial_noise(arm, table1):
    q, qd, _ = table1
    N, std = 400, np.array([1e-3, 2e-3, 5e-3, 1e-2])
    make = lambda seed: ArmTrial(arm, q[:, :N], qd[:, :N], kp=DEFAULT_KP, kd=DEFAULT_KD,  # noqa: E731
                                 noise=std, seed=seed)
    u = np.zeros((2, N))
    a, b = make(3), make(3)
    y1, y2 = a(u), a(u)
    np.testing.assert_array_equal(y1, b(u))  # same seed -> same sequence
    np.testing.assert_array_equal(y2, b(u))
    assert not np.allclose(y1, y2)  # successive trials draw new noise
    clean = a(u, noise=False)
    np.testing.assert_array_equal(clean, make(None)(u, noise=False))
    run = a.run(u)
    meas_noise = np.vstack([run.q_meas - run.q, run.qd_meas - run.qd])
    np.testing.assert_allclose(meas_noise.std(axis=1), std, rtol=0.15)
    fb = np.array(DEFAULT_KP)[:, None] * (q[:, :N] - run.q_meas[:, :N]) \
        + np.array(DEFAULT_KD)[:, None] * (qd[:, :N] - run.qd_meas[:, :N])
    np.testing.assert_allclose(run.tau_fb, fb, rtol=1e-12, atol=1e-12)  # noise enters feedback
    assert not np.allclose(run.q, ArmTrial(arm, q[:, :N], qd[:, :N], kp=DEFAULT_KP,
                                           kd=DEFAULT_KD).run(u).q, atol=1e-7)
    scalar = ArmTrial(arm, q[:, :N], qd[:, :N], kp=DEFAULT_KP, kd=DEFAULT_KD, noise=0.01)
    np.testing.assert_array_equal(scalar.noise, [0.01] * 4)


def test_substeps_converge(arm, table1):
    q, qd, qdd = table1
    N = 300
    u = arm.inverse_dynamics(q[:, :N], qd[:, :N], qdd[:, :N])
    out = {s: ArmTrial(arm, q[:, :N], qd[:, :N], kp=DEFAULT_KP, kd=DEFAULT_KD, dt=5e-3,
                       substeps=s)(u) for s in (1, 2, 8)}
    coarse, fine = np.abs(out[1] - out[8]).max(), np.abs(out[2] - out[8]).max()
    assert fine < coarse / 8


@pytest.fixture(scope="module")
def small_trial(arm, table1):
    q, qd, qdd = table1
    N = 30
    sl = slice(400, 400 + N)  # mid-motion, where the dynamics are most nonlinear
    trial = ArmTrial(arm, q[:, sl], qd[:, sl], kp=DEFAULT_KP, kd=DEFAULT_KD,
                     noise=0.01, seed=1)  # noise must be ignored by the Jacobians
    u = arm.inverse_dynamics(q[:, sl], qd[:, sl], qdd[:, sl]) + 3.0
    return trial, u


def test_trial_jacobian_matches_finite_differences(small_trial):
    trial, u = small_trial
    J = trial.jacobian(u)
    N, n, m = trial.N, 2, 4
    assert J.shape == (N * m, N * n)
    eps = 1e-3  # torques are ~50 N m; a smaller step drowns in round-off
    fd = np.empty_like(J)
    for k in range(N * n):
        du = unlift(np.eye(N * n)[k], n) * eps
        fd[:, k] = lift(trial(u + du, noise=False) - trial(u - du, noise=False)) / (2 * eps)
    np.testing.assert_allclose(J, fd, atol=1e-9 * np.abs(J).max() + 1e-12, rtol=1e-6)


def test_trial_jacobian_matches_casadi_mapaccum_jacobian(small_trial):
    trial, u = small_trial
    U = ca.MX.sym("U", 2, trial.N)
    X, _ = trial.functions["trial"](trial.x0, U, trial.q_ref, trial.qd_ref,
                                    np.zeros((4, trial.N)))
    jac = ca.Function("J", [U], [ca.jacobian(ca.vec(X), ca.vec(U))])
    np.testing.assert_allclose(trial.jacobian(u), jac(u).full(), rtol=1e-12, atol=1e-15)


def test_trial_jacobian_structure(small_trial, arm):
    trial, u = small_trial
    J = trial.jacobian(u)
    N, n, m = trial.N, 2, 4
    blocks = J.reshape(N, m, N, n)
    for i in range(N):
        assert np.all(blocks[i, :, i + 1:, :] == 0.0)  # causal: block lower triangular
        assert np.abs(blocks[i, :, i, :]).max() > 0
    # the first diagonal block is dx(1)/du(0) ≈ [dt²/2 M⁻¹; dt M⁻¹] for a short sample time
    Minv = np.linalg.inv(arm.mass_matrix(trial.x0[:2]))
    np.testing.assert_allclose(blocks[0, 2:, 0, :], trial.dt * Minv, rtol=0.05, atol=1e-6)
    np.testing.assert_allclose(blocks[0, :2, 0, :], trial.dt**2 / 2 * Minv, rtol=0.05, atol=1e-9)


def test_jvp_vjp_match_dense_jacobian(small_trial, rng):
    trial, u = small_trial
    J = trial.jacobian(u)
    v, w = rng.normal(size=(2, trial.N)), rng.normal(size=(4, trial.N))
    jv, vj = trial.jvp(u, v), trial.vjp(u, w)
    assert jv.shape == (4, trial.N) and vj.shape == (2, trial.N)
    np.testing.assert_allclose(lift(jv), J @ lift(v), rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(lift(vj), J.T @ lift(w), rtol=1e-10, atol=1e-14)


def test_trial_validation(arm, table1):
    q, qd, _ = table1
    q_ref, qd_ref = q[:, :20], qd[:, :20]
    ok = {"kp": DEFAULT_KP, "kd": DEFAULT_KD}
    trial = ArmTrial(arm, q_ref, qd_ref, **ok)
    with pytest.raises(DimensionError, match=r"u must have shape \(2, 20\), got \(2, 19\)"):
        trial(np.zeros((2, 19)))
    with pytest.raises(DimensionError,
                       match=r"u must have shape \(2, 20\) \(2 signals\), got a 1-D"):
        trial.run(np.zeros(20))
    with pytest.raises(ValueError, match="u contains NaN or infinite values"):
        trial(np.full((2, 20), np.nan))
    with pytest.raises(DimensionError, match=r"v must have shape \(2, 20\)"):
        trial.jvp(np.zeros((2, 20)), np.zeros((4, 20)))
    with pytest.raises(DimensionError, match=r"w must have shape \(4, 20\)"):
        trial.vjp(np.zeros((2, 20)), np.zeros((2, 20)))
    cases = [
        ((q[:, :20].T, qd_ref), {}, DimensionError,
         r"q_ref must have shape \(2, N\), got \(20, 2\)"),
        ((q_ref, qd[:, :21]), {}, DimensionError,
         r"qd_ref must have shape \(2, 20\), got \(2, 21\)"),
        ((q_ref, qd_ref), {"dt": 0.0}, ValueError, r"dt must be positive and finite, got 0.0"),
        ((q_ref, qd_ref), {"dt": -1e-3}, ValueError, r"dt must be positive"),
        ((q_ref, qd_ref), {"kp": -1.0}, ValueError, r"kp must be non-negative"),
        ((q_ref, qd_ref), {"kd": [1.0, -1.0]}, ValueError, r"kd must be non-negative"),
        ((q_ref, qd_ref), {"kp": [1.0, 2.0, 3.0]}, DimensionError,
         r"kp must be a scalar or have shape \(2,\)"),
        ((q_ref, qd_ref), {"noise": -0.1}, ValueError, r"noise must be non-negative"),
        ((q_ref, qd_ref), {"noise": [0.1, 0.1]}, DimensionError,
         r"noise must be a scalar or have shape \(4,\)"),
        ((q_ref, qd_ref), {"q0": [0.0]}, DimensionError, r"q0 must have shape \(2,\)"),
        ((q_ref, qd_ref), {"qd0": [0.0, np.inf]}, ValueError, r"qd0 contains NaN"),
        ((q_ref, qd_ref), {"substeps": 0}, ValueError, r"substeps must be an integer >= 1"),
        ((q_ref, qd_ref), {"substeps": 1.5}, TypeError, r"substeps must be an integer"),
    ]
    for args, kwargs, error, message in cases:
        with pytest.raises(error, match=message):
            ArmTrial(arm, *args, **{**ok, **kwargs})
    with pytest.raises(TypeError, match="arm must be a PlanarArm, got dict"):
        ArmTrial({}, q_ref, qd_ref, **ok)


def test_trial_does_not_freeze_caller_arrays(arm):
    q_ref, qd_ref = np.zeros((2, 5)), np.zeros((2, 5))
    lengths = np.array([0.5, 0.4])
    PlanarArm(lengths, [1.0, 1.0], [0.2, 0.2], [0.1, 0.1])
    trial = ArmTrial(arm, q_ref, qd_ref, kp=1.0, kd=1.0)
    q_ref[0, 0] = lengths[0] = 1.0  # still writable, and the trial kept its own copy
    assert trial.q_ref[0, 0] == 0.0
    assert not trial.q_ref.flags.writeable


def test_point_motion_matches_the_tip_jacobian_and_finite_differences():
    """A point fixed to a link: at the tip it is forward_kinematics and J qd; its
    acceleration equals the second central difference along a motion."""
    from ilc.arm.model import serial_link_arm

    arm = serial_link_arm()
    rng = np.random.default_rng(4)
    q, qd, qdd = rng.uniform(-1.0, 1.0, (3, 3))
    p, v, _ = arm.point_motion(q, qd, qdd, along=arm.lengths[-1])
    np.testing.assert_allclose(p, arm.forward_kinematics(q), atol=1e-12)
    np.testing.assert_allclose(v, arm.jacobian(q) @ qd, atol=1e-12)
    h = 1e-4

    def at(t):  # the motion q(t) = q + qd t + qdd t²/2, a point off link 2's line
        return arm.point_motion(q + qd * t + qdd * t**2 / 2, qd + qdd * t, qdd,
                                along=0.3, across=-0.02, link=1)[0]

    _, v, a = arm.point_motion(q, qd, qdd, along=0.3, across=-0.02, link=1)
    np.testing.assert_allclose(v, (at(h) - at(-h)) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(a, (at(h) - 2 * at(0.0) + at(-h)) / h**2, atol=1e-4)
    # several configurations at once, and a bad link index
    Q = np.stack([q, 2 * q], axis=1)
    P, _, _ = arm.point_motion(Q, Q, Q, along=0.1, link=0)
    np.testing.assert_allclose(P[:, 0], arm.point_motion(q, q, q, along=0.1, link=0)[0])
    with pytest.raises(ValueError, match=r"link must be an integer in \[-3, 2\], got 3"):
        arm.point_motion(q, qd, qdd, along=0.1, link=3)
