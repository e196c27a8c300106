"""The default study behind ``ilc report``, as data.

:func:`run_study` runs every part of the study and returns a :class:`Study`: one
plain, frozen data object per section holding its tables, numbers and the
results its figures are drawn from.  Nothing here writes a file or draws;
:mod:`ilc.reporting.report` turns a :class:`Study` into ``report.md`` and figures.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "ArmStudy",
    "DesignStudy",
    "LinearStudy",
    "NonlinearStudy",
    "PositioningStudy",
    "RefinementStudy",
    "RobustnessStudy",
    "Study",
    "StudyPool",
    "ThrowingStudy",
    "TrajectoryStudy",
    "UserPlant",
    "arm_study",
    "design_study",
    "linear_study",
    "load_object",
    "nonlinear_study",
    "positioning_study",
    "refinement_study",
    "robustness_study",
    "run_study",
    "study_pool",
    "study_steps",
    "throwing_study",
    "trajectory_study",
]

#: ``progress(label)``: called after each step of the study.
Progress = Callable[[str], None]


def _silent(label: str) -> None:
    return None


@dataclass(frozen=True)
class LinearStudy:
    """Operator comparison on the flexible servo (model errors of 0, 10 and 50 %).

    ``table`` is :func:`ilc.compare`'s; ``omega`` (rad/s) and ``curves`` (law ->
    ``σ_max(T(e^{jω}))``) the frequency-domain figure; ``trials`` simulated per law.
    """

    table: Any
    omega: np.ndarray
    curves: dict
    trials: int


@dataclass(frozen=True)
class ArmStudy:
    """Certificates on the arm's trial map, linearised along the Table 1 trajectory."""

    table: Any
    horizon: int
    shape: tuple


@dataclass(frozen=True)
class TrajectoryStudy:
    """The paper's trajectory learning (eqs. 18–22), model-based and Arimoto-style.

    ``runs`` (operator -> :class:`~ilc.tasks.trajectory.TrajectoryResult`, four
    movements each); ``needed`` (operator -> practice movements to reach ``target``,
    the model-based run's fourth-movement error, within ``budget``).
    """

    runs: dict
    needed: dict
    target: float
    budget: int
    seed: int


@dataclass(frozen=True)
class PositioningStudy:
    """Positioning at a visual target: ``cases`` (label -> PositioningResult)."""

    cases: dict

    @property
    def rate_mismatch(self) -> float:
        """Largest relative difference between observed and predicted rates."""
        return max(abs(r.observed_rate / r.predicted_rate - 1) for r in self.cases.values())


@dataclass(frozen=True)
class ThrowingStudy:
    """Throwing with a gravity-only model (Figure 4): ``fixed`` and ``refined`` runs.

    ``robustness``: the single output offset against the modular learner with a model
    error in the motion or the flight part (:func:`ilc.tasks.throwing_robustness`);
    ``hole_tilt``: the task's one calibrated quantity (rad).
    """

    fixed: Any
    refined: Any
    robustness: Any
    hole_tilt: float


@dataclass(frozen=True)
class RobustnessStudy:
    """Robust margins, the gain/bandwidth trade-off, parametric worst cases, noise.

    ``tradeoff``: the rows of :func:`ilc.robustness_tradeoff` over ``cutoffs``;
    ``worst``: law -> measure -> :class:`~ilc.WorstCase` (``starts`` optimiser starts,
    ``samples`` grid points per axis); ``noise_rows``: per law, its spectral radius and,
    when stable, the predicted and Monte Carlo RMS errors, the Monte Carlo trials and
    the noise gain; ``noise``: the measurement noise.
    """

    tradeoff: list
    cutoffs: tuple
    worst: dict
    starts: int
    samples: int
    noise: float
    noise_rows: list

    @property
    def noise_gains(self) -> dict:
        """Law -> noise gain, for the stable laws."""
        return {r["law"]: r["noise_gain"] for r in self.noise_rows if r["stable"]}


@dataclass(frozen=True)
class RefinementStudy:
    """Learning the model during practice: counts with and without refinement.

    ``rows``: (task, model, tolerance, fixed count, refined count, unit) with counts
    ``None`` when not reached; ``trajectory``: the refined trajectory run (its
    parameter estimates); ``movements`` of the trajectory runs; ``transfer``: the
    first attempts at unseen trajectories after the practice
    (:func:`ilc.tasks.transfer`).
    """

    rows: list
    trajectory: Any
    movements: int
    transfer: Any


@dataclass(frozen=True)
class Study:
    """Every section's data, in the report's order."""

    quick: bool
    seed: int
    linear: LinearStudy | None
    arm: ArmStudy | None
    trajectory: TrajectoryStudy | None
    positioning: PositioningStudy | None
    throwing: ThrowingStudy | None
    robustness: RobustnessStudy | None
    refinement: RefinementStudy | None
    extra: dict = field(default_factory=dict)
    design: DesignStudy | None = None
    user: UserPlant | None = None
    nonlinear: NonlinearStudy | None = None


@dataclass(frozen=True)
class UserPlant:
    """A user's plant for ``ilc report --plant``: the plant, its model and the uncertainty.

    Attributes
    ----------
    plant : control.LTI
        The (nominal) plant, discrete.
    model : control.LTI or None
        The model inside the model-based operators (``None``: the plant itself).
    uncertainty : float, control.LTI, sequence of control.LTI, ParameterBox or None
        As in :func:`ilc.design`.
    name : str
        How the report names it (``FILE.py:NAME``).
    """

    plant: Any
    model: Any = None
    uncertainty: Any = None
    name: str = "your plant"


def load_object(spec: str, what: str = "--plant"):
    """The object ``NAME`` defined by the Python file of ``FILE.py:NAME`` (called if callable).

    Raises
    ------
    ValueError
        If ``spec`` is not ``FILE.py:NAME``, the file does not exist or does not
        define ``NAME``, naming the argument ``what``.
    """
    import importlib.util
    from pathlib import Path

    path, sep, name = spec.rpartition(":")
    if not sep or not path.endswith(".py") or not name.isidentifier():
        raise ValueError(f"{what} must be FILE.py:NAME (a Python file and a name it defines), "
                         f"got {spec!r}")
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"{what}: no such file {path!r}")
    module_spec = importlib.util.spec_from_file_location(f"_ilc_user_{file.stem}", file)
    module = importlib.util.module_from_spec(module_spec)  # type: ignore[arg-type]
    module_spec.loader.exec_module(module)  # type: ignore[union-attr]
    if not hasattr(module, name):
        raise ValueError(f"{what}: {path} defines no {name!r}")
    obj = getattr(module, name)
    import control as ct

    return obj() if callable(obj) and not isinstance(obj, ct.LTI) else obj


@dataclass(frozen=True)
class NonlinearStudy:
    """The pendulum swing-up learned by the nonlinear laws (:mod:`ilc.nonlinear`)."""

    table: Any
    duration: float
    quick: bool


def nonlinear_study(quick: bool, seed: int, progress: Progress = _silent) -> NonlinearStudy:
    """Trials to tolerance, time per trial and the local rate of each nonlinear law."""
    import pandas as pd

    from ilc.nonlinear.examples import pendulum_swing_up
    from ilc.nonlinear.study import swing_up_comparison

    duration = 1.0 if quick else 4.0  # quick: a 1 s swing, without the bounded laws
    rows = swing_up_comparison(pendulum_swing_up(duration=duration), certify=not quick,
                               bounded=not quick)
    progress("nonlinear: swing-up")
    table = pd.DataFrame.from_dict({
        name: {"first error": row["error_norms"][0], "last error": row["error_norms"][-1],
               "trials to tolerance": row["trials_to_tolerance"],
               "tolerance": row["tolerance"], "s per trial": row["seconds_per_trial"],
               "local rate": row["spectral_radius"], "local error bound": row["error_bound"],
               "local verdict": row.get("verdict")}
        for name, row in rows.items()}, orient="index")
    table.index.name = "law"
    return NonlinearStudy(table, duration, quick)


@dataclass(frozen=True)
class DesignStudy:
    """The design assistant on the study's plant (:func:`ilc.design`)."""

    name: str
    result: Any
    N: int
    cases: dict = field(default_factory=dict)


def design_study(quick: bool, seed: int, progress: Progress = _silent,
                 user: UserPlant | None = None) -> DesignStudy:
    """Which law, and why: :func:`ilc.design` on the user's plant, or on the flexible servo
    with ±30 % gain uncertainty and on its non-minimum-phase (load-angle) variant."""
    from ilc.reporting.assistant import design
    from ilc.reporting.examples import flexible_servo

    N, trials = (60, 12) if quick else (150, 20)
    noise = 1e-4
    if user is not None:
        result = design(user.plant, model=user.model, uncertainty=user.uncertainty, noise=noise,
                        N=N, trials=trials)
        progress("design")
        return DesignStudy(user.name, result, N)
    servo = design(flexible_servo(), uncertainty=0.3, noise=noise, N=N, trials=trials)
    progress("design: servo")
    nmp = design(flexible_servo(output="load"), uncertainty=0.3, noise=noise, N=N,
                 trials=trials)
    progress("design: non-minimum-phase servo")
    return DesignStudy("the flexible servo (motor angle), ±30 % gain", servo, N,
                       {"the flexible servo measured at the load (non-minimum phase), ±30 % gain":
                        nmp})


def linear_study(quick: bool, seed: int, progress: Progress = _silent,
                 user: UserPlant | None = None) -> LinearStudy:
    """Compare every operator on the flexible servo, or the user's plant (:func:`ilc.compare`)."""
    from ilc.reporting.comparison import compare, frequency_curves

    N, trials = (120, 15) if quick else (300, 30)
    plant, model = (None, None) if user is None else (user.plant, user.model)
    table = compare(plant, model, N=N, trials=trials, seed=seed,
                    progress=lambda i, n, label: progress(f"comparison: {label}"))
    G, laws = table.attrs["lifted"], table.attrs["laws"]
    omega = np.geomspace(2 * np.pi * 0.1, np.pi / G.dt, 600)
    return LinearStudy(table, omega, frequency_curves(G, laws, omega), trials)


def arm_study(quick: bool, seed: int, progress: Progress = _silent) -> ArmStudy:
    """Certify every operator on the arm's linearised trial map."""
    import pandas as pd

    from ilc.certificates.convergence import convergence
    from ilc.core.laws.update import UpdateLaw
    from ilc.core.operators.model import ModelInverse
    from ilc.tasks.trajectory import arimoto_gains, linearized_trials

    horizon = 60 if quick else 150
    true, model = linearized_trials(horizon, seed=seed)
    laws = {}
    for family in ("p", "d", "pd"):
        g = arimoto_gains(family, seed=seed)
        laws[f"{family.upper()}-type (g = {g.scale:.3g})"] = UpdateLaw(g.operator())
    laws["model inverse (model arm)"] = UpdateLaw(ModelInverse(model))
    laws["model inverse (true arm)"] = UpdateLaw(ModelInverse(true))
    rows = {}
    for name, law in laws.items():
        rep = convergence(true, law, max_power=30)
        rows[name] = {k: rep.as_dict()[k] for k in ("verdict", "spectral_radius",
                                                    "monotone_bound", "error_monotone_bound",
                                                    "transient_growth")}
        progress(f"arm: {name}")
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "law"
    return ArmStudy(table, horizon, tuple(true.shape))


def trajectory_study(quick: bool, seed: int, progress: Progress = _silent) -> TrajectoryStudy:
    """Trajectory learning with every operator, and the practice each needs."""
    from ilc.tasks.trajectory import movements_to_reach, trajectory_learning

    runs = {}
    for op in ("model", "p", "d", "pd"):
        runs[op] = trajectory_learning(op, movements=4, seed=seed)
        progress(f"trajectory learning: {op}")
    target = float(runs["model"].error_norms[3])
    budget = 12 if quick else 30
    needed = {}
    for op in ("p", "d", "pd"):
        needed[op] = movements_to_reach(target, op, budget=budget, seed=seed)
        progress(f"movements to reach: {op}")
    return TrajectoryStudy(runs, needed, target, budget, seed)


def _bad_camera():
    from ilc.tasks.camera import Camera, default_camera

    cam = default_camera()
    return Camera(cam.angle + math.radians(75.0), cam.scale, cam.offset)


def positioning_study(quick: bool, seed: int, progress: Progress = _silent) -> PositioningStudy:
    """Positioning in both forms, and with a camera model 75° off."""
    from ilc.tasks.target_positioning import positioning, positioning_rate

    bad_camera = _bad_camera()
    bad_rate = positioning_rate("output", model_camera=bad_camera)
    cases = {
        "input form, default model": positioning("input", attempts=10),
        "output form, default model": positioning("output", attempts=10),
        "output form, camera 75° off": positioning(
            "output", attempts=10, model_camera=bad_camera,
            q_start=bad_rate.fixed_point + np.array([0.005, -0.005])),
    }
    progress("positioning")
    return PositioningStudy(cases)


def throwing_study(quick: bool, seed: int, progress: Progress = _silent) -> ThrowingStudy:
    """Eight throws with the fixed and with the refined model; single against modular."""
    from ilc.tasks.ball_throwing import THROWING_CALIBRATION, throwing
    from ilc.tasks.modular import throwing_robustness

    fixed = throwing(8)
    refined = throwing(8, refine_model=True)
    robust = throwing_robustness((-0.3, 0.3) if quick else (-0.3, -0.15, 0.0, 0.15, 0.3),
                                 throws=8)
    progress("throwing")
    return ThrowingStudy(fixed, refined, robust, THROWING_CALIBRATION.hole_tilt)


def robustness_study(quick: bool, seed: int, progress: Progress = _silent) -> RobustnessStudy:
    """The trade-off, the parametric worst cases and the noise of the servo's laws."""
    from dataclasses import replace

    import control as ct

    from ilc.certificates.convergence import convergence
    from ilc.certificates.noise import converged_error_covariance, monte_carlo
    from ilc.certificates.robust import parametric_worst_case, robustness_tradeoff
    from ilc.core.laws.norm_optimal import NormOptimal
    from ilc.core.laws.update import UpdateLaw
    from ilc.core.lifted import LiftedSystem
    from ilc.core.operators.arimoto import DType
    from ilc.core.operators.filters import ZeroPhaseLowPass
    from ilc.core.operators.model import ModelInverse
    from ilc.core.signals import smooth_step
    from ilc.reporting.comparison import arimoto_gain
    from ilc.reporting.examples import ServoParameters, flexible_servo

    dt = 1e-3
    model = flexible_servo(dt)
    # model error of 10 % at low frequency, growing past 100 % above about 15 Hz
    weight = ct.c2d(ct.tf([1 / (2 * np.pi * 15), 0.1], [1 / (2 * np.pi * 150), 1]), dt)
    cutoffs = (None, 40.0, 20.0, 8.0)
    rows = robustness_tradeoff(model, gains=(1.0, 0.5, 0.25), cutoffs_hz=cutoffs,
                               weight=weight, N=100 if quick else 200)
    progress("robustness trade-off")

    def plant(p):
        return flexible_servo(dt, replace(ServoParameters(), J_load=p[0], stiffness=p[1]))

    lower, upper = [0.01, 25.0], [0.03, 75.0]
    N, starts, samples = (60, 1, 3) if quick else (100, 2, 5)
    worst = {}
    for label, law in (("model inverse, gain 0.5", UpdateLaw(ModelInverse(model, gain=0.5))),
                       ("model inverse, gain 0.5, Q at 8 Hz",
                        UpdateLaw(ModelInverse(model, gain=0.5), ZeroPhaseLowPass(8.0)))):
        worst[label] = {m: parametric_worst_case(plant, law, lower, upper, N=N, measure=m,
                                                 starts=starts, samples_per_axis=samples,
                                                 seed=seed, max_iter=15)
                        for m in ("spectral_radius", "monotone_bound")}
    progress("parametric worst case")

    Nn = 60 if quick else 100
    G = LiftedSystem(flexible_servo(dt), Nn)
    hr = G.markov[0, 0, 0]
    noise = 1e-3
    gd = arimoto_gain(G, "d")
    laws: dict[str, Any] = {"model inverse, gain 1": UpdateLaw(ModelInverse(model)),
            "model inverse, gain 0.3": UpdateLaw(ModelInverse(model, gain=0.3)),
            f"D-type, Γ = {gd:.3g} (best monotone)": UpdateLaw(DType(gd)),
            "D-type, Γ = 0.3 dt/h_r": UpdateLaw(DType(0.3 * dt / hr)),
            "norm-optimal": NormOptimal(model, change_weight=1e-8)}
    ref = smooth_step(Nn, dt)
    noise_rows = []
    for label, law in laws.items():
        rep = convergence(G, law, max_power=1)
        if rep.spectral_radius >= 1:
            noise_rows.append({"law": label, "spectral_radius": rep.spectral_radius,
                               "stable": False})
            continue
        cov = converged_error_covariance(G, law, noise=noise)
        trials = int(min(60, np.ceil(np.log(1e-6) / np.log(max(rep.spectral_radius, 1e-3)))))
        trials = max(trials, 3)
        mc = monte_carlo(G, law, ref, trials=trials, runs=40 if quick else 120,
                         noise=noise, seed=seed)
        noise_rows.append({"law": label, "spectral_radius": rep.spectral_radius,
                           "stable": True, "predicted_rms": cov.error_rms,
                           "monte_carlo_rms": mc.error_rms, "trials": trials,
                           "noise_gain": cov.noise_gain})
    progress("noise")
    return RobustnessStudy(rows, cutoffs, worst, starts, samples, noise, noise_rows)


def refinement_study(quick: bool, seed: int, progress: Progress = _silent) -> RefinementStudy:
    """Every task with a fixed model and with the model refined during practice."""
    from ilc.tasks.ball_throwing import throwing
    from ilc.tasks.target_positioning import positioning, positioning_rate
    from ilc.tasks.task_transfer import transfer
    from ilc.tasks.trajectory import trajectory_learning

    rows = []
    for form in ("input", "output"):
        a, b = (positioning(form, attempts=10, refine_model=r) for r in (False, True))
        rows.append((f"positioning, {form} form", "default", "1 µm",
                     a.first_below(1e-6, relative=False), b.first_below(1e-6, relative=False),
                     "attempts"))
    bad_cam = _bad_camera()
    start = positioning_rate("output", model_camera=bad_cam).fixed_point + np.array([0.005,
                                                                                     -0.005])
    a, b = (positioning("output", attempts=10, model_camera=bad_cam, q_start=start,
                        refine_model=r) for r in (False, True))
    rows.append(("positioning, output form", "camera 75° off", "1 mm",
                 a.first_below(1e-3, relative=False), b.first_below(1e-3, relative=False),
                 "attempts"))
    progress("refinement: positioning")
    movements = 4 if quick else 6
    fixed, refined = (trajectory_learning("model", movements=movements, seed=seed,
                                          refine_model=r) for r in (False, True))
    for tol in (0.01, 0.005):
        rows.append(("trajectory learning", "inertial errors, friction", f"{tol:g} rad/s",
                     fixed.first_below(tol, relative=False),
                     refined.first_below(tol, relative=False), "practice movements"))
    progress("refinement: trajectory")
    t_fixed, t_refined = throwing(8), throwing(8, refine_model=True)
    rows.append(("throwing", "gravity only", "ball radius", t_fixed.first_hit,
                 t_refined.first_hit, "throw"))
    moved = transfer(movements=movements, seed=seed, dt=2e-3 if quick else 1e-3)
    progress("refinement: transfer")
    return RefinementStudy(rows, refined, movements, moved)


def study_steps(quick: bool, user: bool = False) -> int:
    """How many times :func:`run_study` calls ``progress``."""
    if user:
        return 1 + 11
    return 2 + 11 + 5 + 7 + 1 + 1 + 3 + 3 + 1


#: The sections of the default study, in the report's order.
_SECTIONS = ("design", "linear", "arm", "trajectory", "positioning", "throwing", "robustness",
             "refinement", "nonlinear")

#: The tasks a pool runs them as, slowest first (so that the last to finish is short); the
#: trajectory learning shares the arm's compiled model, so it runs after the arm in one task.
_POOL_TASKS = (("nonlinear",), ("linear",), ("robustness",), ("arm", "trajectory"),
               ("design",), ("refinement",), ("throwing",), ("positioning",))


def _run_section(name: str, quick: bool, seed: int, progress: Progress,
                 user: UserPlant | None):
    """One section's data: ``{name}_study(quick, seed, progress[, user])``, looked up when
    called (the user's plant goes to the sections that take one)."""
    fn: Callable[..., Any] = globals()[f"{name}_study"]
    return fn(quick, seed, progress) if user is None else fn(quick, seed, progress, user)


def _run_sections(names, quick: bool, seed: int, user: UserPlant | None):
    """Sections in a worker: ``({name: data}, progress labels, warnings as (category,
    text))``."""
    import warnings

    labels: list[str] = []
    data = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            for name in names:
                data[name] = _run_section(name, quick, seed, labels.append, user)
        except KeyboardInterrupt:  # a pool passes exceptions back, not interrupts
            return _INTERRUPTED, labels, []
    return data, labels, [(w.category, str(w.message)) for w in caught]


_INTERRUPTED = "interrupted"


def _one_blas_thread() -> None:  # pragma: no cover - runs in the workers
    """Worker initialiser: one BLAS thread per process (the problems are small), and
    Ctrl-C left to the parent, which stops the workers."""
    import signal

    from threadpoolctl import threadpool_limits

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    global _BLAS_LIMIT
    _BLAS_LIMIT = threadpool_limits(limits=1, user_api="blas")


_BLAS_LIMIT = None


class StudyPool:
    """Worker processes for :func:`run_study` (:func:`study_pool`): ``submit(fn, *args)``
    returns a future with ``done()`` and ``result()``; :meth:`close` waits for the
    workers, :meth:`terminate` stops them at once (Ctrl-C)."""

    def __init__(self, jobs: int):
        import multiprocessing

        # fork on Linux (the workers start with the study's modules imported); elsewhere
        # fork is unsafe with the system's libraries, and a fresh interpreter per worker is
        # the safe choice
        context = multiprocessing.get_context("fork" if sys.platform.startswith("linux")
                                              else "spawn")
        self.jobs = jobs
        self._pool = context.Pool(jobs, initializer=_one_blas_thread)

    def submit(self, fn, *args):
        return _PoolFuture(self._pool.apply_async(fn, args))

    def close(self) -> None:
        self._pool.close()
        self._pool.join()

    def terminate(self) -> None:
        self._pool.terminate()
        self._pool.join()


class _PoolFuture:
    def __init__(self, async_result):
        self._result = async_result

    def done(self) -> bool:
        return self._result.ready()

    def result(self):
        return self._result.get()


def study_pool(jobs: int) -> StudyPool | None:
    """``jobs`` worker processes for :func:`run_study` (one BLAS thread each), or ``None``
    for ``jobs = 1`` (the sections then run in this process)."""
    from ilc._validate import count

    jobs = count(jobs, "jobs", minimum=1)
    return None if jobs == 1 else StudyPool(jobs)


def _sections(names, quick, seed, step, user, executor) -> dict:
    """Every named section's data, serially or on ``executor``; progress and warnings
    replayed here as each section completes (the data do not depend on where it ran)."""
    import time
    import warnings

    if executor is None:
        return {n: _run_section(n, quick, seed, step, user) for n in names}
    tasks = [t for t in _POOL_TASKS if set(t) <= set(names)]
    tasks += [(n,) for n in names if not any(n in t for t in tasks)]
    pending = {executor.submit(_run_sections, t, quick, seed, user): t for t in tasks}
    out: dict = {}
    while pending:
        ready = [f for f in pending if not callable(getattr(f, "done", None)) or f.done()]
        if not ready:
            time.sleep(0.02)
            continue
        for future in ready:
            data, labels, caught = future.result()
            if isinstance(data, str) and data == _INTERRUPTED:
                raise KeyboardInterrupt
            for category, message in caught:
                warnings.warn(message, category, stacklevel=3)
            for label in labels:
                step(label)
            pending.pop(future)
            out.update(data)
    return out


def run_study(quick: bool = False, seed: int = 0, progress: Progress | None = None,
              user: UserPlant | None = None, executor=None) -> Study:
    """Run the whole default study.

    Parameters
    ----------
    quick : bool
        Shorter trials and fewer repetitions (for a smoke test).
    seed : int
        Seed of every noisy simulation.
    progress : callable, optional
        Called with a label after each of the :func:`study_steps` steps.
    user : UserPlant, optional
        Run the study on the user's plant: the design table and the operator
        comparison (the paper's experiments, which are about the arm, are left out).
    executor : concurrent.futures.Executor, optional
        Run the sections as parallel tasks (e.g. :func:`study_pool`); each section
        seeds its own randomness, so the study is the same as a serial run.

    Returns
    -------
    Study
    """
    from ilc._validate import check_executor

    step = _silent if progress is None else progress
    executor = check_executor(executor)
    if user is not None:
        got = _sections(("design", "linear"), quick, seed, step, user, executor)
        return Study(quick, seed, linear=got["linear"], arm=None,
                     trajectory=None, positioning=None, throwing=None, robustness=None,
                     refinement=None, design=got["design"], user=user)
    got = _sections(_SECTIONS, quick, seed, step, None, executor)
    return Study(quick, seed, got["linear"], got["arm"], got["trajectory"], got["positioning"],
                 got["throwing"], got["robustness"], got["refinement"], design=got["design"],
                 nonlinear=got["nonlinear"])
