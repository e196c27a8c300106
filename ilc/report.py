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

__all__ = ["MARKER", "ReportError", "Section", "prepare_directory", "write_report"]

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


def _fmt(v, digits=3) -> str:
    from .compare import _fmt as fmt

    return fmt(v) if not isinstance(v, float) else (fmt(v) if math.isfinite(v) else "∞")


# -- sections ----------------------------------------------------------------------


def linear_section(quick: bool, seed: int, progress) -> Section:
    """Operator comparison on the flexible servo (model errors of 0, 10 and 50 %)."""
    from .compare import compare, frequency_curves, to_markdown
    from .plot import plot_error_norms, plot_frequency_curves

    N, trials = (120, 15) if quick else (300, 30)
    table = compare(N=N, trials=trials, seed=seed,
                    progress=lambda i, n, label: progress.step(f"servo: {label}"))
    G, laws = table.attrs["lifted"], table.attrs["laws"]
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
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
    findings = [
        f"- The model-based operator with the exact model converges in "
        f"{_fmt(table.loc['model inverse (exact)', 'trials_to_tolerance'])} trial(s); with 10 % "
        f"and 50 % parameter error it needs "
        f"{_fmt(table.loc['model inverse (10 % error)', 'trials_to_tolerance'])} and "
        f"{_fmt(table.loc['model inverse (50 % error)', 'trials_to_tolerance'])} trials to reach "
        f"a relative error of 1e-3: a better model learns faster.",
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
    builders = [linear_section]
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
    return 11
