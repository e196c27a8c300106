"""Writing ``ilc report``: markdown and figures from the study's data.

:func:`write_report` runs the study (:func:`ilc.reporting.study.run_study`), renders
each section's data as markdown (tables, figure links and one paragraph per
finding) and PNG figures, writes them into a directory and returns what it wrote.
Every number in the report is computed in the run; every sentence that states a
finding is generated from the numbers it states.

Files are written atomically (a temporary file in the directory, then
:func:`os.replace`), so an interrupted run leaves whole files only, and never
through a symbolic link: replacing a link replaces the link itself.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ilc._parallel import worker_pool
from ilc.errors import ReportError
from ilc.reporting.assistant import CERTIFIED, NON_EXPANSIVE
from ilc.reporting.comparison import _fmt
from ilc.reporting.study import (
    ArmStudy,
    DesignStudy,
    LinearStudy,
    NonlinearStudy,
    PositioningStudy,
    RefinementStudy,
    RobustnessStudy,
    Study,
    ThrowingStudy,
    TrajectoryStudy,
    UserPlant,
    run_study,
    study_steps,
)

__all__ = [
    "EXIT_OUTPUT",
    "EXIT_REFUSED",
    "FIGURE_DPI",
    "MARKER",
    "Section",
    "arm_section",
    "linear_section",
    "nonlinear_section",
    "positioning_section",
    "prepare_directory",
    "refinement_section",
    "render_study",
    "robustness_section",
    "throwing_section",
    "trajectory_section",
    "write_atomic",
    "write_report",
]

#: File that marks a directory as written by ``ilc report`` (so it may be overwritten).
MARKER = ".ilc-report"

#: Resolution of the report's PNG figures (dots per inch).
FIGURE_DPI = 110


#: Exit status of ``ilc report`` when the output directory is refused (not ours).
EXIT_REFUSED = 2

#: Exit status of ``ilc report`` when the output path cannot be created or written.
EXIT_OUTPUT = 3


def _os_error(exc: OSError, out) -> ReportError:
    reason = exc.strerror or type(exc).__name__
    where = exc.filename if exc.filename is not None else out
    return ReportError(f"cannot write the report to {out}: {reason}: {where}",
                       exit_code=EXIT_OUTPUT)


def write_atomic(path, data: bytes | str | None = None, *, figure=None) -> Path:
    """Write ``data`` (or a matplotlib ``figure`` as PNG) to ``path`` atomically.

    The content goes to a temporary file in the same directory, which then replaces
    ``path`` by :func:`os.replace`: a reader sees the old file or the new one, never
    a part, and a symbolic link at ``path`` is replaced, not followed.

    Returns
    -------
    Path
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.fchmod(fd, 0o666 & ~mask)  # the mode open() would give, not mkstemp's 0600
        with os.fdopen(fd, "wb") as fh:
            if figure is not None:
                fh.write(_png(figure))
            else:
                fh.write(data.encode() if isinstance(data, str) else (data or b""))
        os.replace(tmp, path)
    except BaseException:
        _unlink_quietly(tmp)
        raise
    return path


def _unlink_quietly(path) -> None:
    """Remove ``path`` if it exists (a temporary file left by an interrupted write)."""
    with contextlib.suppress(FileNotFoundError):
        os.unlink(path)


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
        If ``out`` is a file, a non-empty directory not written by ``ilc report``
        (exit code :data:`EXIT_REFUSED`), or cannot be created or written
        (:data:`EXIT_OUTPUT`).
    """
    out = Path(out)
    try:
        if out.exists() and not out.is_dir():
            raise ReportError(f"output path {out} exists and is not a directory",
                              exit_code=EXIT_OUTPUT)
        if out.is_dir() and any(out.iterdir()) and not (out / MARKER).exists() and not force:
            raise ReportError(
                f"output directory {out} is not empty and was not written by ilc report; "
                "choose another --out or pass --force", exit_code=EXIT_REFUSED)
        out.mkdir(parents=True, exist_ok=True)
        if not os.access(out, os.W_OK | os.X_OK):
            raise ReportError(f"cannot write the report to {out}: permission denied",
                              exit_code=EXIT_OUTPUT)
        write_atomic(out / MARKER, "written by ilc report\n")
    except OSError as exc:
        raise _os_error(exc, out) from None
    return out


def linear_section(data: LinearStudy) -> Section:
    """Operator comparison on the flexible servo (model errors of 0, 10 and 50 %)."""

    from ilc.reporting.comparison import to_markdown
    from ilc.reporting.figures import plot_error_norm_panels, plot_frequency_panels

    table, trials = data.table, data.trials
    G = table.attrs["lifted"]
    fig = plot_error_norm_panels(table.attrs["error_norms"], tolerance=1e-3)
    fig.suptitle("Flexible servo: error norm per trial")
    fig2 = plot_frequency_panels(data.omega, data.curves)
    fig2.suptitle(r"$\sigma_{max}(Q(I - L z^r G))$ per operator")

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


def arm_section(data: ArmStudy) -> Section:
    """Certificates on the arm's trial map, linearised along the Table 1 trajectory."""
    from ilc.reporting.comparison import to_markdown

    table, horizon = data.table, data.horizon
    model_row = table.loc["model inverse (model arm)"]
    text = (
        f"The closed-loop trial map of the true arm (PD feedback, feedforward torques → "
        f"measured joint angles and velocities) linearised by CasADi along the first "
        f"{horizon} samples of Table 1, at the model's feedforward (eq. 19): a lifted, "
        f"time-varying {data.shape[0]} × {data.shape[1]} system.  Arimoto gains as chosen by "
        "`ilc.tasks.trajectory.arimoto_gains` (their stability condition, then a scan); "
        "transient growth searched over 30 trials.\n\n" + to_markdown(table) + "\n\n"
        f"- The inverse of the *model* arm's linearisation has spectral radius "
        f"{_fmt(model_row['spectral_radius'])} on the true arm; the inverse of the true arm's "
        f"own linearisation has {_fmt(table.loc['model inverse (true arm)', 'spectral_radius'])}:"
        " the same operator, and the model error alone sets the rate."
    )
    return Section("The arm, linearised along the trajectory", text, {}, {"table": table})


def trajectory_section(data: TrajectoryStudy) -> Section:
    """The paper's trajectory learning (eqs. 18–22), model-based and Arimoto-style."""
    import matplotlib.pyplot as plt

    from ilc._plotting import plot_norm_curves
    from ilc.reporting.figures import plot_feedforward, plot_velocity_errors

    runs, needed, target, budget, seed = (data.runs, data.needed, data.target, data.budget,
                                          data.seed)
    rows = ["| operator | RMS velocity error per movement (rad/s) | reduction by movement 4 "
            f"| practice movements to reach {target:.3g} rad/s (budget {budget}) |",
            "|---|---|---|---|"]
    for op, res in runs.items():
        reach = "3 (the reference)" if op == "model" else (
            "not within budget" if needed[op] is None else str(needed[op]))
        rows.append(f"| {op} | {', '.join(f'{v:.3g}' for v in res.error_norms)} | "
                    f"{res.error_norms[0] / res.error_norms[3]:.3g}× | {reach} |")
    fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
    plot_norm_curves(ax, {op: res.error_norms for op, res in runs.items()}, relative=False,
                     x0=1)
    ax.set_xlabel("movement")
    ax.set_ylabel("RMS velocity error (rad/s)")
    ax.set_title("Trajectory learning on the arm (Table 1)")
    fig6, axes6 = plt.subplots(2, 1, figsize=(6, 4.4), sharex=True, layout="constrained")
    plot_feedforward(runs["model"], axes6)
    axes6[0].set_title("Figure 6: feedforward torques, model vs learned")
    fig7, axes7 = plt.subplots(2, 1, figsize=(6, 4.4), sharex=True, layout="constrained")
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


def positioning_section(data: PositioningStudy) -> Section:
    """Positioning at a visual target: predicted (eq. 15) against observed rates."""
    import matplotlib.pyplot as plt

    from ilc._plotting import plot_norm_curves
    from ilc.reporting.figures import plot_eigenvalues

    cases = data.cases
    rows = ["| case | eigenvalues of I − Ĵ⁻¹J | predicted rate | observed rate | first error (m) "
            "| last error (m) |", "|---|---|---|---|---|---|"]
    for name, r in cases.items():
        ev = ", ".join(f"{z.real:.3g}{z.imag:+.3g}j" if abs(z.imag) > 1e-12 else f"{z.real:.3g}"
                       for z in r.eigenvalues)
        rows.append(f"| {name} | {ev} | {r.predicted_rate:.4g} | {r.observed_rate:.4g} | "
                    f"{r.error_norms[0]:.3g} | {r.error_norms[-1]:.3g} |")
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6.4), layout="constrained")
    plot_eigenvalues({k: r.eigenvalues for k, r in cases.items()}, ax=ax1)
    ax1.set_title("eigenvalues of I − Ĵ⁻¹J")
    plot_norm_curves(ax2, {k: r.error_norms for k, r in cases.items()}, relative=False)
    ax2.set_xlabel("attempt (0: before learning)")
    ax2.set_ylabel("tip distance from target (m)")
    bad = cases["output form, camera 75° off"]
    text = (
        "A camera measures the tip; the model has wrong link lengths (+8 %, −6 %) and a wrong "
        "camera calibration (angle +3°, scale +4 %, offset a few cm).  Input-disturbance "
        "learning (eqs. 7–10) and output-disturbance learning (eqs. 16–17); the rate is "
        "predicted by the spectral radius of I − Ĵ⁻¹J at the fixed point (eq. 15, CasADi "
        "Jacobians) and observed as the ratio of successive errors.\n\n" + "\n".join(rows)
        + f"\n\n- Predicted and observed rates agree within {100 * data.rate_mismatch:.2g} %; "
        "with the camera model 75° off an "
        f"eigenvalue leaves the unit circle (rate {bad.predicted_rate:.3g}) and practice makes "
        f"performance worse: the error grows from {bad.error_norms[0]:.3g} m to "
        f"{bad.error_norms[-1]:.3g} m in 10 attempts."
    )
    return Section("Positioning at a visual target", text, {"positioning.png": fig},
                   {"cases": cases})


#: The glossary line under the noise table.
NOISE_GLOSSARY = (
    "*Columns*: ρ: spectral radius of the learning iteration; predicted RMS error: the "
    "stationary RMS of the true error from the lifted covariance (`ilc."
    "converged_error_covariance`); Monte Carlo RMS error: the same measured over independent "
    "noisy runs of the given number of trials; noise gain: predicted RMS over the noise's σ.")

#: Relative difference above which the report explains a prediction–Monte Carlo gap.
MC_AGREEMENT = 0.25


def _noise_disagreements(rows) -> list[str]:
    """A sentence for each law whose Monte Carlo RMS differs from the prediction.

    The prediction is the *stationary* covariance, reached as ``ρ^k → 0``; a run of
    ``k`` trials still carries the share ``ρ^k`` of its start and has not yet
    accumulated the share of the noise that the remaining trials add, so a slow law
    (ρ near 1) measures below its prediction.
    """
    out = []
    for r in rows:
        if not r["stable"] or not r["predicted_rms"] > 0:
            continue
        gap = r["monte_carlo_rms"] / r["predicted_rms"] - 1.0
        if abs(gap) <= MC_AGREEMENT:
            continue
        left = r["spectral_radius"] ** r["trials"]
        why = (f"after {r['trials']} trials a share ρ^k = {left:.2g} of the transient is left "
               "and the noise has not yet built up to its stationary level" if left > 1e-3
               else "the difference exceeds what the finite number of runs explains; treat the "
               "prediction for this law with care")
        out.append(f"- {r['law']}: Monte Carlo {100 * gap:+.0f} % from the prediction "
                   f"(ρ = {r['spectral_radius']:.3g}): {why}.")
    if not out:
        out.append(f"- Monte Carlo agrees with every prediction within "
                   f"{100 * MC_AGREEMENT:.0f} %.")
    return out


def _throw(k) -> str:
    return "not reached" if k is None else f"throw {k}"


def throwing_section(data: ThrowingStudy) -> Section:
    """Throwing a ball at a target with a gravity-only model (Figure 4)."""
    import matplotlib.pyplot as plt

    from ilc.reporting.figures import plot_throws
    from ilc.tasks.ball_throwing import PAPER_FIRST_THROW_ERROR, PAPER_THROWS_TO_HIT

    fixed, refined, robust = data.fixed, data.refined, data.robustness
    fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
    plot_throws({"fixed model": fixed, "model refined during practice": refined}, ax=ax)
    ax.set_title("Figure 4: throws at a target 5 m away")
    tilt = math.degrees(data.hole_tilt)
    rows = "\n".join(
        f"| {part} | {100 * e:+.0f} % | {_throw(single)} | {_throw(modular)} |"
        for part, e, single, modular in robust.rows())
    text = (
        "The last link as a catapult on a quintic from 225° to 45°, the throw's duration as "
        "the command; the model is gravity-only ballistics with the ball released from the "
        "link's end at 135°.  The true throw is physics: the 4 cm rubber ball sits in a "
        "3.5 cm hole at the link's end and leaves it when the rim can no longer give the "
        "force Newton's law asks at the hole (the link's normal and tangential "
        "accelerations from the arm's kinematics, and gravity); it flies with air drag.  "
        f"**Calibrated:** one physical quantity, the tilt of the hole's axis, {tilt:.2f}° "
        "from the link's leading normal towards its joint, chosen so that the first throw's "
        "ball leaves at 135°, where the model assumes it does (not fitted to a figure of the "
        "paper).  Output-offset learning (eqs. 16–17): aim lower when hitting high, the "
        "model deciding by how much.\n\n"
        f"- First throw: {100 * fixed.errors[0]:+.1f} cm above the target "
        f"(the paper: {100 * PAPER_FIRST_THROW_ERROR:+.0f} cm).\n"
        f"- With the fixed model the ball lands within its radius "
        f"({100 * fixed.hit_radius:.0f} cm) of the target on throw {fixed.first_hit} "
        f"(the paper: throw {PAPER_THROWS_TO_HIT}); refining the model during practice gets "
        f"there on throw {refined.first_hit}.  The physical release comes close to where "
        "the model puts it, so the model's slope is nearly the true one and learning is "
        "fast; the paper's slower learning needs a larger model error than this physics "
        "gives.\n\n"
        "Modular learning with the release measured: a motion model (command → release "
        "state) and a flight model (release → height) corrected apart, against the single "
        "output offset, with a relative model error in one part (motion: the ball's radius "
        "from the joint; flight: gravity).  Throws to a hit (budget 8):\n\n"
        "| part with the error | error | single offset | modular |\n|---|---|---|---|\n"
        f"{rows}"
    )
    return Section("Throwing at a target", text, {"figure4_throwing.png": fig},
                   {"fixed": fixed, "refined": refined, "robustness": robust})


def robustness_section(data: RobustnessStudy) -> Section:
    """Robust margins, the gain/bandwidth trade-off, parametric worst cases, noise."""
    import matplotlib.pyplot as plt

    from ilc.reporting.figures import plot_robustness_tradeoff

    rows, cutoffs, worst = data.tradeoff, data.cutoffs, data.worst
    starts, samples, noise = data.starts, data.samples, data.noise
    fig, ax = plt.subplots(figsize=(6, 3.8), layout="constrained")
    plot_robustness_tradeoff(rows, cutoffs, ax=ax)
    ax.set_xlabel("nominal convergence rate ρ (gain 1 → 0.25)")
    ax.set_title("Reducing or filtering the correction buys robustness")
    trade = ["| gain | Q bandwidth | robust margin γ* | nominal rate ρ | unlearned share of y_d |",
             "|---|---|---|---|---|"]
    for r in rows:
        band = "none" if r["cutoff_hz"] is None else f"{r['cutoff_hz']:g} Hz"
        trade.append(f"| {r['gain']:g} | {band} | {r['margin']:.3g} | {r['rate']:.3g} | "
                     f"{r['residual']:.3g} |")
    wc_rows = ["| law | worst ρ | at (J_load, stiffness) | grid's worst ρ | worst ‖T‖₂ | "
               "at (J_load, stiffness) |", "|---|---|---|---|---|---|"]
    for label, w in worst.items():
        r, m = w["spectral_radius"], w["monotone_bound"]
        wc_rows.append(f"| {label} | {r.value:.3g} | ({r.parameters[0]:.3g}, "
                       f"{r.parameters[1]:.3g}) | {r.sampled_value:.3g} | {m.value:.3g} | "
                       f"({m.parameters[0]:.3g}, {m.parameters[1]:.3g}) |")
    noise_rows = ["| law | ρ | predicted RMS error | Monte Carlo RMS error (trials) | noise gain |",
                  "|---|---|---|---|---|"]
    for r in data.noise_rows:
        if not r["stable"]:
            noise_rows.append(f"| {r['law']} | {r['spectral_radius']:.3g} | unstable | – | – |")
            continue
        noise_rows.append(f"| {r['law']} | {r['spectral_radius']:.4g} | "
                          f"{r['predicted_rms']:.3g} | {r['monte_carlo_rms']:.3g} "
                          f"({r['trials']}) | {r['noise_gain']:.3g} |")
    noise_rows += ["", NOISE_GLOSSARY, "", *_noise_disagreements(data.noise_rows)]
    gains = data.noise_gains
    most = max(gains, key=lambda law: gains[law])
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


def refinement_section(data: RefinementStudy) -> Section:
    """Learning the model during practice: counts with and without refinement."""
    rows = ["| task | model | tolerance | fixed model | refined during practice |",
            "|---|---|---|---|---|"]

    def count(v, unit):
        if v is None:
            return "not reached"
        return f"throw {v}" if unit == "throw" else f"{v} {unit}"

    for task, model, tol, fixed, refined_count, unit in data.rows:
        rows.append(f"| {task} | {model} | {tol} | {count(fixed, unit)} | "
                    f"{count(refined_count, unit)} |")
    refined, movements, moved = data.trajectory, data.movements, data.transfer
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
    text += (
        "\n\nTransfer to new tasks: after the practice on Table 1, the first attempt at "
        "trajectories never practised (noise-free RMS velocity error, rad/s), with the "
        "fixed model, the model refined during practice, and the fixed model plus a "
        "command-error model regressed on features of the desired state from the "
        "practised command:\n\n" + moved.table()
    )
    return Section("Learning the model during practice", text, {},
                   {"trajectory": refined, "transfer": moved})


#: The glossary line under every design table.
DESIGN_GLOSSARY = (
    "*status*: *certified* — the error norm provably shrinks every trial for any plant of "
    "the uncertainty set; *certified non-expansive* — it provably never grows (norm 1 within "
    "1e-6), though its slowest components may not reach zero; *convergent, not monotone* — "
    "it converges for every plant but may grow first; *rejected* — not certified for the "
    "set.  *trials*: simulated trials until ‖e_k‖/‖e_0‖ ≤ tolerance on the worst plant "
    "simulated (— if not within the budget).  *noise floor*: RMS of the converged error "
    "over the measurement noise's, predicted from the lifted covariance.")


def _design_table(result) -> str:
    rows = ["| law | status | trials | noise floor | reason |", "|---|---|---|---|---|"]
    for name, row in result.table.iterrows():
        trials = row["trials"]
        trials = "—" if trials is None or (isinstance(trials, float) and math.isnan(trials)) \
            else str(int(trials))
        floor = row["noise_floor"]
        floor = "—" if floor is None or (isinstance(floor, float) and math.isnan(floor)) \
            else f"{floor:.2g}×"
        rows.append(f"| {name} | {row['status']} | {trials} | {floor} | {row['reason']} |")
    return "\n".join(rows)


def design_section(data: DesignStudy) -> Section:
    """The answer first: which learning law to use on the study's plant, and why."""
    import matplotlib.pyplot as plt

    cases = {data.name: data.result, **data.cases}
    parts, figures = [], {}
    for i, (name, result) in enumerate(cases.items()):
        n_cert = int(result.table["status"].isin([CERTIFIED, NON_EXPANSIVE]).sum())
        if result.recommended is None:
            head = (f"**{name}**: no candidate is certified for {result.uncertainty} "
                    f"({len(result.table)} tried); the table says why each was rejected.")
        else:
            head = (f"**{name}**: use **{result.recommended}** — "
                    f"{result.table.loc[result.recommended, 'reason']}.  {n_cert} of "
                    f"{len(result.table)} candidates are certified for {result.uncertainty}.")
        parts += [head, "", _design_table(result), "", DESIGN_GLOSSARY, ""]
        fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
        result.plot(ax=ax)
        ax.set_title(f"Best candidates on the nominal plant ({name.split(',')[0]})")
        figures[f"design_{i}.png"] = fig
    text = (f"`ilc.design` searched P-, D-, PD-type, model-inverse, gradient and norm-optimal "
            f"laws (gains and Q bandwidths from their conditions) over trials of N = {data.N} "
            "samples, kept those certified for the whole uncertainty set and ranked them by "
            "worst-case trials to the tolerance, then by noise floor.\n\n" + "\n".join(parts))
    return Section("Which learning law, and why", text, figures, {"cases": cases})


def user_comparison_section(data: LinearStudy, name: str) -> Section:
    """Every operator on the user's plant: certificates and simulations."""
    from ilc.reporting.comparison import to_markdown
    from ilc.reporting.figures import plot_error_norm_panels

    table = data.table
    G = table.attrs["lifted"]
    fig = plot_error_norm_panels(table.attrs["error_norms"],
                                 tolerance=table.attrs.get("tolerance"))
    fig.suptitle(f"{name}: error norm per trial")
    text = (f"{name}, N = {G.N} samples at dt = {G.dt:g} s (delay r = {G.delay}); each law is "
            f"certified by `ilc.convergence` and simulated for {data.trials} trials.\n\n"
            + to_markdown(table))
    return Section(f"Operator comparison on {name}", text, {"error_norms.png": fig},
                   {"table": table})



def render_study(study: Study, executor=None) -> list[Section]:
    """Every section of the report, rendered from the study's data (the design first).

    With ``executor`` (e.g. :func:`~ilc._parallel.worker_pool`) the sections are
    rendered in its workers, and their figures come back as PNG bytes (what
    :func:`write_report` writes) rather than matplotlib figures.
    """
    plan = _render_plan(study)
    if executor is None:
        return [fn(*args) for fn, args in plan]
    futures = [executor.submit(_render_png, fn, args) for fn, args in plan]
    return [f.result() for f in futures]


def _render_plan(study: Study) -> list:
    """``[(section function, its arguments), ...]`` in the report's order."""
    first = [] if study.design is None else [(design_section, (study.design,))]
    linear = study.linear
    assert linear is not None, "every study compares the operators"
    if study.user is not None:
        return [*first, (user_comparison_section, (linear, study.user.name))]
    arm, trajectory, positioning = study.arm, study.trajectory, study.positioning
    throwing, robustness, refinement = study.throwing, study.robustness, study.refinement
    assert arm and trajectory and positioning and throwing and robustness and refinement, \
        "the default study has every section"
    return [*first, (linear_section, (linear,)), (arm_section, (arm,)),
            (trajectory_section, (trajectory,)), (positioning_section, (positioning,)),
            (throwing_section, (throwing,)), (robustness_section, (robustness,)),
            (refinement_section, (refinement,)),
            *([] if study.nonlinear is None else [(nonlinear_section, (study.nonlinear,))])]


def _render_png(fn, args) -> Section:
    """A section rendered in a worker, its figures as PNG bytes."""
    import matplotlib.pyplot as plt

    sec = fn(*args)
    figures = {}
    for name, fig in sec.figures.items():
        figures[name] = _png(fig)
        plt.close(fig)
    return Section(sec.title, sec.text, figures, sec.data)


def _png(figure) -> bytes:
    """A figure as the report's PNG."""
    buf = io.BytesIO()
    figure.savefig(buf, format="png", dpi=FIGURE_DPI, bbox_inches="tight")
    return buf.getvalue()


def nonlinear_section(data: NonlinearStudy) -> Section:
    """The swing-up learned by the nonlinear laws: trials to tolerance, time, local rate."""
    from ilc.nonlinear.examples import PENDULUM
    from ilc.reporting.comparison import to_markdown

    text = (
        f"A pendulum ({PENDULUM['mass']:g} kg, {PENDULUM['length']:g} m, viscous friction) "
        "under PD feedback swings 0 → 180° → 0 "
        f"in {data.duration:g} s at 500 Hz (forward Euler); the model's mass is 1 % and its "
        "friction 5 % off. "
        "Each law starts from the input learned offline on the model and runs 5 plant "
        "experiments; ‖e‖₂ in rad.  The local rate is the spectral radius of the linearised "
        "learning iteration at the last input (`ilc.convergence` with `operating_input`), "
        "and the local verdict that certificate's; a rate the certificate cannot compute "
        "(Arnoldi does not converge on the non-causal Gauss-Newton iteration) is left out"
        + (" (skipped in the quick report, as are the torque-bounded laws)" if data.quick
           else "") + ".\n\n" + to_markdown(data.table)
    )
    return Section("Nonlinear learning: the pendulum swing-up", text, {}, {"table": data.table})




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
                 stream=None, user: UserPlant | None = None, jobs: int = 1) -> Path:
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
    user : UserPlant, optional
        Run the study on the user's plant (``ilc report --plant``).
    jobs : int, default 1
        Processes that run the study's sections side by side
        (:func:`~ilc._parallel.worker_pool`); the report is the same for any number.

    Returns
    -------
    Path
        The report file.

    Raises
    ------
    ReportError
        If the directory is refused or cannot be written (see :func:`prepare_directory`).
    KeyboardInterrupt
        On Ctrl-C, from any step; the directory then holds whole files only and a rerun
        accepts it.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = prepare_directory(out, force=force)
    progress = _Progress(total=study_steps(quick, user is not None), stream=stream)
    pool = worker_pool(jobs)
    try:
        study = run_study(quick, seed, progress.step, user, executor=pool)
        sections = render_study(study, executor=pool)
    except BaseException:
        if pool is not None:  # Ctrl-C or a failed section: the other workers stop now
            pool.terminate()
        raise
    if pool is not None:
        pool.close()
    lines = ["# ilc report", "",
             f"Generated by `ilc report{' --quick' if quick else ''} --seed {seed}"
             + ("" if user is None else f" --plant {user.name}") + "`.", ""]
    try:
        for sec in sections:
            lines += [f"## {sec.title}", "", sec.text, ""]
            for name, fig in sec.figures.items():
                if isinstance(fig, bytes):  # rendered in a worker
                    write_atomic(out / name, fig)
                else:
                    write_atomic(out / name, figure=fig)
                    plt.close(fig)
                lines += [f"![{name}]({name})", ""]
        return write_atomic(out / "report.md", "\n".join(lines))
    except OSError as exc:
        raise _os_error(exc, out) from None
    finally:
        plt.close("all")
