"""The default study behind ``ilc report``: comparison tables, the paper's experiments, figures.

:func:`write_report` runs every section, writes ``report.md`` (tables, figure
links and one paragraph per finding) and PNG figures into a directory, and
returns what it wrote.  Every number in the report is computed in the run;
every sentence that states a finding is generated from the numbers it states.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ilc.reporting.comparison import _fmt

__all__ = [
    "MARKER",
    "ReportError",
    "Section",
    "arm_section",
    "linear_section",
    "nonlinear_section",
    "positioning_section",
    "prepare_directory",
    "refinement_section",
    "robustness_section",
    "throwing_section",
    "trajectory_section",
    "write_report",
]

#: File that marks a directory as written by ``ilc report`` (so it may be overwritten).
MARKER = ".ilc-report"


class ReportError(RuntimeError):
    """The report cannot be written (for example, the output directory is not ours)."""


@dataclass
class Section:
    """One part of the report: a title, markdown text and figures (name -> matplotlib figure)."""

    title: str
    text: str
    figures: dict = field(default_factory=dict)
    data: dict = field(default_factory=dict)


class _Progress:
    """A one-line progress bar on a stream (stderr by default)."""

    def __init__(self, total: int, stream=None, width: int = 28):
        self.total, self.done, self.width = total, 0, width
        self.stream = sys.stderr if stream is None else stream
        self.t0 = time.perf_counter()

    def step(self, label: str):
        self.done += 1
        filled = round(self.width * self.done / self.total)
        bar = "#" * filled + "-" * (self.width - filled)
        elapsed = time.perf_counter() - self.t0
        self.stream.write(f"\r[{bar}] {self.done}/{self.total} {elapsed:5.1f}s {label[:40]:<40}")
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def prepare_directory(out, *, force: bool = False) -> Path:
    """Create the output directory, or check that it may be written into.

    A missing or empty directory is fine; a directory written by an earlier
    report (it holds :data:`MARKER`) is fine; any other non-empty directory is
    refused unless ``force``.

    Raises
    ------
    ReportError
        If ``out`` is a file, or a non-empty directory not written by ``ilc report``.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ReportError(f"output path {out} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).exists() and not force:
        raise ReportError(
            f"output directory {out} is not empty and was not written by ilc report; "
            "choose another --out or pass --force"
        )
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("written by ilc report\n")
    return out


def linear_section(quick: bool, seed: int, progress) -> Section:
    """Operator comparison on the flexible servo (model errors of 0, 10 and 50 %)."""
    from ilc._plotting import plot_error_norms
    from ilc.reporting.comparison import compare, frequency_curves, to_markdown
    from ilc.reporting.figures import plot_frequency_curves

    N, trials = (120, 15) if quick else (300, 30)
    table = compare(N=N, trials=trials, seed=seed,
                    progress=lambda i, n, label: progress.step(f"servo: {label}"))
    G, laws = table.attrs["lifted"], table.attrs["laws"]
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.set_prop_cycle(color=plt.cm.tab20(np.linspace(0, 1, len(laws))))
    for name, norms in table.attrs["error_norms"].items():
        plot_error_norms(norms, ax=ax, label=name, relative=True)
    ax.set_title("Flexible servo: error norm per trial")
    ax.legend(fontsize=6, ncol=2)
    omega = np.geomspace(2 * np.pi * 0.1, np.pi / G.dt, 600)
    curves = frequency_curves(G, laws, omega)
    fig2, ax2 = plt.subplots(figsize=(7, 4))
    plot_frequency_curves(omega, curves, ax=ax2)
    ax2.set_title(r"$\sigma_{max}(Q(I - L z^r G))$ per operator")

    best = table[~table["diverged"].astype(bool)]
    fastest = best["trials_to_tolerance"].dropna()
    fastest_name = fastest.astype(float).idxmin() if len(fastest) else None
    p_rows = [k for k in table.index if k.startswith("P-type") and not k.endswith("+ Q")]
    p = table.loc[p_rows[0]]
    filtered = table.loc["model inverse (50 % error) + Q"]
    t = [table.loc[f"model inverse ({m})", "trials_to_tolerance"]
         for m in ("exact", "10 % error", "50 % error")]
    reached = all(x is not None and not (isinstance(x, float) and math.isnan(x)) for x in t)
    ordered = reached and t[0] <= t[1] <= t[2]
    findings = [
        f"- The model-based operator with the exact model converges in "
        f"{_fmt(table.loc['model inverse (exact)', 'trials_to_tolerance'])} trial(s); with 10 % "
        f"and 50 % parameter error it needs "
        f"{_fmt(table.loc['model inverse (10 % error)', 'trials_to_tolerance'])} and "
        f"{_fmt(table.loc['model inverse (50 % error)', 'trials_to_tolerance'])} trials to reach "
        "a relative error of 1e-3"
        + (": a better model learns faster." if ordered else
           ": in this run the better model does not learn faster."),
        f"- P-type learning ({p_rows[0]}) satisfies Arimoto's condition (spectral radius "
        f"{_fmt(p['spectral_radius'])}) yet its error can first grow by a factor "
        f"{_fmt(p['transient_growth'])}; in simulation it "
        + ("diverged past the divergence threshold." if p["diverged"] else
           f"reached {_fmt(p['final_error'])} of its first error."),
        "- A Q filter below the frequency where the worst model's inverse stops reducing the "
        "error trades speed for robustness: the frequency bound of the 50 % model inverse drops "
        f"from {_fmt(table.loc['model inverse (50 % error)', 'frequency_bound'])} to "
        f"{_fmt(filtered['frequency_bound'])}, at the price of a non-zero converged error "
        f"({_fmt(filtered['final_error'])} of the first).",
    ]
    if fastest_name is not None:
        findings.append(f"- Fastest to the tolerance: {fastest_name} "
                        f"({_fmt(fastest.loc[fastest_name])} trials).")
    text = (
        f"Flexible servo under PD feedback, N = {G.N} samples at dt = {G.dt:g} s (delay r = "
        f"{G.delay}); each law is certified by `ilc.convergence` and simulated for {trials} "
        "trials (noise gain: measurement noise σ = 1e-4).\n\n" + to_markdown(table) + "\n\n"
        + "\n".join(findings)
    )
    return Section("Operator comparison on a linear plant", text,
                   {"error_norms_servo.png": fig, "frequency_bound.png": fig2},
                   {"table": table})


def arm_section(quick: bool, seed: int, progress) -> Section:
    """Certificates on the arm's trial map, linearised along the Table 1 trajectory."""
    import pandas as pd

    from ilc.certificates.bounds import convergence
    from ilc.core.laws.update import UpdateLaw
    from ilc.core.operators.model import ModelInverse
    from ilc.reporting.comparison import to_markdown
    from ilc.tasks.trajectory import arimoto_gains, linearised_trials

    horizon = 60 if quick else 150
    true, model = linearised_trials(horizon, seed=seed)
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
        progress.step(f"arm: {name}")
    table = pd.DataFrame.from_dict(rows, orient="index")
    table.index.name = "law"
    model_row = table.loc["model inverse (model arm)"]
    text = (
        f"The closed-loop trial map of the true arm (PD feedback, feedforward torques → "
        f"measured joint angles and velocities) linearised by CasADi along the first "
        f"{horizon} samples of Table 1, at the model's feedforward (eq. 19): a lifted, "
        f"time-varying {true.shape[0]} × {true.shape[1]} system.  Arimoto gains as chosen by "
        "`ilc.tasks.trajectory.arimoto_gains` (their stability condition, then a scan); "
        "transient growth searched over 30 trials.\n\n" + to_markdown(table) + "\n\n"
        f"- The inverse of the *model* arm's linearisation has spectral radius "
        f"{_fmt(model_row['spectral_radius'])} on the true arm; the inverse of the true arm's "
        f"own linearisation has {_fmt(table.loc['model inverse (true arm)', 'spectral_radius'])}:"
        " the same operator, and the model error alone sets the rate."
    )
    return Section("The arm, linearised along the trajectory", text, {}, {"table": table})


def trajectory_section(quick: bool, seed: int, progress) -> Section:
    """The paper's trajectory learning (eqs. 18–22), model-based and Arimoto-style."""
    import matplotlib.pyplot as plt

    from ilc._plotting import plot_error_norms
    from ilc.reporting.figures import plot_feedforward, plot_velocity_errors
    from ilc.tasks.trajectory import movements_to_reach, trajectory_learning

    runs = {}
    for op in ("model", "p", "d", "pd"):
        runs[op] = trajectory_learning(op, movements=4, seed=seed)
        progress.step(f"trajectory learning: {op}")
    target = float(runs["model"].error_norms[3])
    budget = 12 if quick else 30
    needed = {}
    for op in ("p", "d", "pd"):
        needed[op] = movements_to_reach(target, op, budget=budget, seed=seed)
        progress.step(f"movements to reach: {op}")
    rows = ["| operator | RMS velocity error per movement (rad/s) | reduction by movement 4 "
            f"| practice movements to reach {target:.3g} rad/s (budget {budget}) |",
            "|---|---|---|---|"]
    for op, res in runs.items():
        reach = "3 (the reference)" if op == "model" else (
            "not within budget" if needed[op] is None else str(needed[op]))
        rows.append(f"| {op} | {', '.join(f'{v:.3g}' for v in res.error_norms)} | "
                    f"{res.error_norms[0] / res.error_norms[3]:.3g}× | {reach} |")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for op, res in runs.items():
        plot_error_norms(res.error_norms, ax=ax, label=op)
    ax.set_xlabel("practice movement")
    ax.set_ylabel("RMS velocity error (rad/s)")
    ax.set_title("Trajectory learning on the arm (Table 1)")
    fig6, axes6 = plt.subplots(2, 1, figsize=(6, 4.4), sharex=True)
    plot_feedforward(runs["model"], axes6)
    axes6[0].set_title("Figure 6: feedforward torques, model vs learned")
    fig7, axes7 = plt.subplots(2, 1, figsize=(6, 4.4), sharex=True)
    plot_velocity_errors(runs["model"], (0, 3), axes7)
    axes7[0].set_title("Figure 7: velocity errors, first vs fourth movement")
    model = runs["model"]
    text = (
        "The Table 1 quintic (1.5 s, joint 1 from 0.5 to 4.5 rad, joint 2 from 5.0 to 1.0 rad) "
        "on an arm whose masses, centres of mass and inertias differ from the model's by 10–25 %"
        " and which has friction the model lacks; measurement noise on (seed "
        f"{seed}); learning data and references through the 8 Hz zero-phase filter.  Every "
        "operator starts from the model's feedforward (eq. 19) with the same noise.\n\n"
        + "\n".join(rows) + "\n\n"
        f"- Model-based learning (eqs. 21–22) reduces the RMS velocity error "
        f"{model.error_norms[0] / model.error_norms[3]:.3g}× in three practice movements.\n"
        + "".join(
            f"- {op.upper()}-type learning, with its gain as large as its convergence condition "
            "and a scan allow, "
            + ("does not reach that error within " + str(budget) + " practice movements.\n"
               if needed[op] is None else f"needs {needed[op]} practice movements to reach it "
               "(the model-based operator: 3).\n")
            for op in ("p", "d", "pd"))
    )
    return Section("Learning a trajectory with an inverse-dynamics model", text,
                   {"trajectory_learning.png": fig, "figure6_feedforward.png": fig6,
                    "figure7_velocity_errors.png": fig7}, {"runs": runs, "needed": needed})


def positioning_section(quick: bool, seed: int, progress) -> Section:
    """Positioning at a visual target: predicted (eq. 15) against observed rates."""

    import matplotlib.pyplot as plt

    from ilc._plotting import plot_error_norms
    from ilc.reporting.figures import plot_eigenvalues
    from ilc.tasks.camera import Camera, default_camera
    from ilc.tasks.target_positioning import positioning, positioning_rate

    cam = default_camera()
    bad_camera = Camera(cam.angle + math.radians(75.0), cam.scale, cam.offset)
    bad_rate = positioning_rate("output", model_camera=bad_camera)
    cases = {
        "input form, default model": positioning("input", attempts=10),
        "output form, default model": positioning("output", attempts=10),
        "output form, camera 75° off": positioning(
            "output", attempts=10, model_camera=bad_camera,
            q_start=bad_rate.fixed_point + np.array([0.005, -0.005])),
    }
    progress.step("positioning")
    rows = ["| case | eigenvalues of I − Ĵ⁻¹J | predicted rate | observed rate | first error (m) "
            "| last error (m) |", "|---|---|---|---|---|---|"]
    for name, r in cases.items():
        ev = ", ".join(f"{z.real:.3g}{z.imag:+.3g}j" if abs(z.imag) > 1e-12 else f"{z.real:.3g}"
                       for z in r.eigenvalues)
        rows.append(f"| {name} | {ev} | {r.predicted_rate:.4g} | {r.observed_rate:.4g} | "
                    f"{r.error_norms[0]:.3g} | {r.error_norms[-1]:.3g} |")
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.8))
    plot_eigenvalues({k: r.eigenvalues for k, r in cases.items()}, ax=ax1)
    ax1.set_title("eigenvalues of I − Ĵ⁻¹J")
    for name, r in cases.items():
        plot_error_norms(r.error_norms, ax=ax2, label=name)
    ax2.set_xlabel("attempt")
    ax2.set_ylabel("tip distance from target (m)")
    bad = cases["output form, camera 75° off"]
    mismatch = max(abs(r.observed_rate / r.predicted_rate - 1) for r in cases.values())
    text = (
        "A camera measures the tip; the model has wrong link lengths (+8 %, −6 %) and a wrong "
        "camera calibration (angle +3°, scale +4 %, offset a few cm).  Input-disturbance "
        "learning (eqs. 7–10) and output-disturbance learning (eqs. 16–17); the rate is "
        "predicted by the spectral radius of I − Ĵ⁻¹J at the fixed point (eq. 15, CasADi "
        "Jacobians) and observed as the ratio of successive errors.\n\n" + "\n".join(rows)
        + f"\n\n- Predicted and observed rates agree within {100 * mismatch:.2g} %; with the "
        "camera model 75° off an "
        f"eigenvalue leaves the unit circle (rate {bad.predicted_rate:.3g}) and practice makes "
        f"performance worse: the error grows from {bad.error_norms[0]:.3g} m to "
        f"{bad.error_norms[-1]:.3g} m in 10 attempts."
    )
    return Section("Positioning at a visual target", text, {"positioning.png": fig},
                   {"cases": cases})


def throwing_section(quick: bool, seed: int, progress) -> Section:
    """Throwing a ball at a target with a gravity-only model (Figure 4)."""
    import matplotlib.pyplot as plt

    from ilc.reporting.figures import plot_throws
    from ilc.tasks.ball_throwing import throwing

    fixed = throwing(12)
    refined = throwing(12, refine_model=True)
    progress.step("throwing")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    plot_throws({"fixed model": fixed, "model refined during practice": refined}, ax=ax)
    ax.set_title("Figure 4: throws at a target 5 m away")
    text = (
        "The last link as a catapult on a quintic from 225° to 45°, the ball released at 135°, "
        "the throw's duration as the command; the model is gravity-only ballistics, the true "
        "throw has what it ignores: air drag on a 4 cm ball, a release that comes late, and "
        "the ball seated beyond the link's end (calibrated so that the first throw lands "
        "about 28 cm high, as in the paper).  Output-offset learning "
        "(eqs. 16–17): aim lower when hitting high, the model deciding by how much.\n\n"
        f"- First throw: {100 * fixed.errors[0]:+.1f} cm above the target.\n"
        f"- With the fixed model the ball lands within its radius "
        f"({100 * fixed.hit_radius:.0f} cm) of the target on throw {fixed.throws_to_hit}; "
        f"refining the model during practice gets there on throw {refined.throws_to_hit}."
    )
    return Section("Throwing at a target", text, {"figure4_throwing.png": fig},
                   {"fixed": fixed, "refined": refined})


def robustness_section(quick: bool, seed: int, progress) -> Section:
    """Robust margins, the gain/bandwidth trade-off, parametric worst cases, noise."""
    from dataclasses import replace

    import control as ct
    import matplotlib.pyplot as plt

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
    progress.step("robustness trade-off")
    fig, ax = plt.subplots(figsize=(6, 3.8))
    for c in cutoffs:
        pts = [r for r in rows if r["cutoff_hz"] == c]
        ax.plot([r["rate"] for r in pts], [r["margin"] for r in pts], marker="o",
                label="no Q filter" if c is None else f"Q at {c:g} Hz")
    ax.set_xlabel("nominal convergence rate ρ (gain 1 → 0.25)")
    ax.set_ylabel("robust margin γ*")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    ax.set_title("Reducing or filtering the correction buys robustness")
    trade = ["| gain | Q bandwidth | robust margin γ* | nominal rate ρ | unlearned share of y_d |",
             "|---|---|---|---|---|"]
    for r in rows:
        band = "none" if r["cutoff_hz"] is None else f"{r['cutoff_hz']:g} Hz"
        trade.append(f"| {r['gain']:g} | {band} | {r['margin']:.3g} | {r['rate']:.3g} | "
                     f"{r['residual']:.3g} |")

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
    progress.step("parametric worst case")
    wc_rows = ["| law | worst ρ | at (J_load, stiffness) | grid's worst ρ | worst ‖T‖₂ | "
               "at (J_load, stiffness) |", "|---|---|---|---|---|---|"]
    for label, w in worst.items():
        r, m = w["spectral_radius"], w["monotone_bound"]
        wc_rows.append(f"| {label} | {r.value:.3g} | ({r.parameters[0]:.3g}, "
                       f"{r.parameters[1]:.3g}) | {r.sampled_value:.3g} | {m.value:.3g} | "
                       f"({m.parameters[0]:.3g}, {m.parameters[1]:.3g}) |")

    Nn = 60 if quick else 100
    G = LiftedSystem(flexible_servo(dt), Nn)
    hr = G.markov[0, 0, 0]
    noise = 1e-3
    gd = arimoto_gain(G, "d")
    laws = {"model inverse, gain 1": UpdateLaw(ModelInverse(model)),
            "model inverse, gain 0.3": UpdateLaw(ModelInverse(model, gain=0.3)),
            f"D-type, Γ = {gd:.3g} (best monotone)": UpdateLaw(DType(gd)),
            "D-type, Γ = 0.3 dt/h_r": UpdateLaw(DType(0.3 * dt / hr)),
            "norm-optimal": NormOptimal(model, change_weight=1e-8)}
    ref = smooth_step(Nn, dt)
    noise_rows = ["| law | ρ | predicted RMS error | Monte Carlo RMS error (trials) | noise gain |",
                  "|---|---|---|---|---|"]
    gains = {}
    for label, law in laws.items():
        from ilc.certificates.bounds import convergence

        rep = convergence(G, law, max_power=1)
        if rep.spectral_radius >= 1:
            noise_rows.append(f"| {label} | {rep.spectral_radius:.3g} | unstable | – | – |")
            continue
        cov = converged_error_covariance(G, law, noise=noise)
        trials = int(min(60, np.ceil(np.log(1e-6) / np.log(max(rep.spectral_radius, 1e-3)))))
        mc = monte_carlo(G, law, ref, trials=max(trials, 3), runs=40 if quick else 120,
                         noise=noise, seed=seed, n_jobs=2)
        gains[label] = cov.noise_gain
        noise_rows.append(f"| {label} | {rep.spectral_radius:.4g} | {cov.error_rms:.3g} | "
                          f"{mc.error_rms:.3g} ({max(trials, 3)}) | {cov.noise_gain:.3g} |")
    progress.step("noise")
    most = max(gains, key=gains.get)
    text = (
        "**Trade-off.**  Model error of 10 % at low frequency growing past 100 % above about "
        "15 Hz (a weight W); the robust margin γ* certifies monotone convergence for every "
        "plant Ĝ(1 + WΔ), ‖Δ‖∞ < γ* (`ilc.robust_margin`).\n\n" + "\n".join(trade)
        + "\n\n" + _tradeoff_finding(rows) + "\n\n"
        "**Parametric worst case.**  Load inertia in [0.01, 0.03] kg m² and coupling "
        "stiffness in [25, 75] N m/rad (the model: 0.02 and 50), by CasADi `nlpsol` from "
        f"{starts} start(s), checked on a {samples} × {samples} grid "
        "(`ilc.parametric_worst_case`).\n\n"
        + "\n".join(wc_rows) + "\n\n"
        f"**Noise.**  Measurement noise σ = {noise:g} on the flexible servo; the converged "
        "error's covariance predicted from the lifted model (a discrete Lyapunov equation) "
        "against Monte Carlo.\n\n" + "\n".join(noise_rows) + "\n\n"
        f"- The largest noise amplification: {most} (noise gain {gains[most]:.3g}).  The exact "
        "model inverse passes each trial's noise once (gain 1); a smaller learning gain "
        "averages it over trials."
    )
    return Section("Robustness and noise", text, {"robustness_tradeoff.png": fig},
                   {"tradeoff": rows, "worst": worst, "noise_gains": gains})


def refinement_section(quick: bool, seed: int, progress) -> Section:
    """Learning the model during practice: counts with and without refinement."""

    from ilc.tasks.ball_throwing import throwing
    from ilc.tasks.camera import Camera, default_camera
    from ilc.tasks.target_positioning import positioning, positioning_rate
    from ilc.tasks.trajectory import trajectory_learning

    rows = ["| task | model | tolerance | fixed model | refined during practice |",
            "|---|---|---|---|---|"]

    def count(v, unit=""):
        return "not reached" if v is None else f"{v}{unit}"

    for form in ("input", "output"):
        a, b = (positioning(form, attempts=10, refine_model=r) for r in (False, True))
        rows.append(f"| positioning, {form} form | default | 1 µm | "
                    f"{count(a.attempts_to(1e-6), ' attempts')} | "
                    f"{count(b.attempts_to(1e-6), ' attempts')} |")
    cam = default_camera()
    bad_cam = Camera(cam.angle + math.radians(75.0), cam.scale, cam.offset)
    start = positioning_rate("output", model_camera=bad_cam).fixed_point + np.array([0.005,
                                                                                     -0.005])
    a, b = (positioning("output", attempts=10, model_camera=bad_cam, q_start=start,
                        refine_model=r) for r in (False, True))
    rows.append(f"| positioning, output form | camera 75° off | 1 mm | "
                f"{count(a.attempts_to(1e-3), ' attempts')} | "
                f"{count(b.attempts_to(1e-3), ' attempts')} |")
    progress.step("refinement: positioning")
    movements = 4 if quick else 6
    fixed, refined = (trajectory_learning("model", movements=movements, seed=seed,
                                          refine_model=r) for r in (False, True))
    for tol in (0.01, 0.005):
        rows.append(f"| trajectory learning | inertial errors, friction | {tol:g} rad/s | "
                    f"{count(fixed.movements_to(tol), ' practice movements')} | "
                    f"{count(refined.movements_to(tol), ' practice movements')} |")
    progress.step("refinement: trajectory")
    t_fixed, t_refined = throwing(12), throwing(12, refine_model=True)
    rows.append(f"| throwing | gravity only | ball radius | "
                f"{_throw(t_fixed.throws_to_hit)} | {_throw(t_refined.throws_to_hit)} |")
    err = np.abs(refined.parameters[-1] / refined.true_parameters - 1)
    prior, true = refined.prior_parameters, refined.true_parameters
    true_inertial = np.abs(prior) > 0
    text = (
        "Positioning refines the learner's Jacobian by Broyden's secant update from each "
        "attempt; trajectory learning estimates the arm's base inertial and friction "
        "parameters by recursive least squares from each movement (the dynamics are linear "
        "in them; the regressor is built with CasADi) and uses the refined model as the "
        "learning operator; throwing refines the ballistic model from the observed throws.  "
        "A refinement is adopted only if its certificate passes (a contraction check for "
        "the Jacobian; a physically valid model whose predicted correction does not increase "
        "the error for the arm).\n\n" + "\n".join(rows) + "\n\n"
        f"- After {movements} movements the estimated arm parameters are within "
        f"{100 * err.max():.2g} % of the true arm's; the model's inertial parameters are off by "
        f"up to {100 * np.abs(prior / true - 1)[true_inertial].max():.2g} % and it has no "
        "friction."
    )
    return Section("Learning the model during practice", text, {}, {"trajectory": refined})


def nonlinear_section(quick: bool, seed: int, progress) -> Section:
    """The swing-up learned by the nonlinear laws: trials to tolerance, time, local rate."""
    import pandas as pd

    from ilc.nonlinear.examples import pendulum_swing_up
    from ilc.nonlinear.study import swing_up_comparison
    from ilc.reporting.comparison import to_markdown

    duration = 1.0 if quick else 4.0  # quick: a 1 s swing, without the bounded laws
    rows = swing_up_comparison(pendulum_swing_up(duration=duration), certify=not quick,
                               bounded=not quick)
    progress.step("nonlinear: swing-up")
    table = pd.DataFrame.from_dict({
        name: {"first error": row["error_norms"][0], "last error": row["error_norms"][-1],
               "trials to tolerance": row["trials_to_tolerance"],
               "tolerance": row["tolerance"], "s per trial": row["seconds_per_trial"],
               "local rate": row["spectral_radius"], "local error bound": row["error_bound"]}
        for name, row in rows.items()}, orient="index")
    table.index.name = "law"
    text = (
        "A pendulum (0.38 kg, 0.5 m, viscous friction) under PD feedback swings 0 → 180° → 0 "
        f"in {duration:g} s at 500 Hz (forward Euler); the model's mass is 1 % and its "
        "friction 5 % off. "
        "Each law starts from the input learned offline on the model and runs 5 plant "
        "experiments; ‖e‖₂ in rad.  The local rate is the spectral radius of the linearised "
        "learning iteration at the last input (`ilc.convergence` with `operating_input`)"
        + (" (skipped in the quick report, as are the torque-bounded laws)" if quick else "")
        + ".\n\n" + to_markdown(table)
    )
    return Section("Nonlinear learning: the pendulum swing-up", text, {}, {"table": table})


def _throw(k) -> str:
    return "not reached" if k is None else f"throw {k}"


def _tradeoff_finding(rows) -> str:
    """The trade-off's finding, in words generated from its numbers."""
    def margin(g, c):
        return next(r["margin"] for r in rows if r["gain"] == g and r["cutoff_hz"] == c)

    gains = sorted({r["gain"] for r in rows}, reverse=True)
    cuts = [c for c in dict.fromkeys(r["cutoff_hz"] for r in rows) if c is not None]
    g0, c_low = gains[0], cuts[-1]
    unfiltered = [margin(g, None) for g in gains]
    same = np.allclose(unfiltered, unfiltered[0], rtol=1e-6)
    return (
        f"- Filtering buys margin: at gain {g0:g} it rises from {margin(g0, None):.3g} without "
        f"a Q filter to {margin(g0, c_low):.3g} with one at {c_low:g} Hz, while more of the "
        "reference stays unlearned.  Reducing the gain slows every trial (ρ = 1 − gain) and, "
        f"with a Q filter at {c_low:g} Hz, raises the margin from {margin(g0, c_low):.3g} to "
        f"{margin(gains[-1], c_low):.3g}"
        + ("; without a filter it leaves the margin unchanged (the disc |1 − g(1 + Δ)| < 1 "
           "allows |Δ| < 1 at any gain g ≤ 1, so the high-frequency model error decides)"
           if same else "")
        + ".  This is the paper's \"reducing or filtering the estimated command correction "
        "will make model-based learning more robust to modelling errors; convergence will be "
        "slowed\"."
    )


def write_report(out="ilc-report", *, quick: bool = False, seed: int = 0, force: bool = False,
                 stream=None) -> Path:
    """Run the default study and write ``report.md`` and its figures into ``out``.

    Parameters
    ----------
    out : str or Path, default "ilc-report"
        Output directory (created; see :func:`prepare_directory`).
    quick : bool
        Shorter trials and fewer repetitions (for a smoke test).
    seed : int
        Seed of every noisy simulation.
    force : bool
        Write into a non-empty directory not written by ``ilc report``.
    stream : file, optional
        Where the progress bar goes (stderr by default).

    Returns
    -------
    Path
        The report file.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = prepare_directory(out, force=force)
    builders = [linear_section, arm_section, trajectory_section, positioning_section,
                throwing_section, robustness_section, refinement_section, nonlinear_section]
    progress = _Progress(total=_steps(quick), stream=stream)
    sections = [build(quick, seed, progress) for build in builders]
    lines = ["# ilc report", "",
             f"Generated by `ilc report{' --quick' if quick else ''} --seed {seed}`.", ""]
    for sec in sections:
        lines += [f"## {sec.title}", "", sec.text, ""]
        for name, fig in sec.figures.items():
            fig.savefig(out / name, dpi=110, bbox_inches="tight")
            plt.close(fig)
            lines += [f"![{name}]({name})", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


def _steps(quick: bool) -> int:
    return 11 + 5 + 7 + 1 + 1 + 3 + 2 + 1
