"""Benchmark: gILC's two pendulum swing-up tutorials, learned by the package's nonlinear laws.

gILC (generic iterative learning control for nonlinear systems, KU Leuven,
github.com/meco-group/gilc; CasADi and IPOPT) teaches its use on a pendulum
swung up and held upright *without feedback*: the torque is the learned input.
Its first tutorial learns the motion unconstrained, its second with the torque
bounded, ``|u| ≤ 2 N m``.  Both start, as gILC does, from the input that is
optimal for the model (its control step with a zero correction), and run five
trials.  The setting is re-implemented from its description in
:func:`ilc.nonlinear.open_loop_swing_up`: the pendulum ``(I + m l²) θ̈ = u − b θ̇ −
m g l sin θ`` (I = 0.006 kg m², m = 0.5 kg, l = 0.3 m, b = 0.1 N m s) by forward
Euler at 500 Hz; the model's mass 0.495 kg and friction 0.105 N m s; the reference
a trapezoidal velocity profile 0 → π (held for 1 s) → 0 over 2000 samples.

gILC's error norms per trial are quoted in :data:`GILC` (gILC's tutorials plot
them; about 7 s per trial there).  For each law the benchmark records the
error norm of each of the five trials, the time per update, the largest input
and, for Newton learning, the predicted errors and step lengths, and it times
the bounded Newton step against the unbounded one, the bounded optimal law and
(one update, unless ``--skip-baseline``) the matrix-free bounded solver of
earlier versions, all in the same run; the machine's load is written beside the
times.

Run ``python analysis/bench_gilc.py [--skip-baseline]`` (``--render`` rewrites the
Markdown from the stored JSON).  Writes
``analysis/results/bench_gilc.md`` and ``analysis/results/bench_gilc.json``;
``tests/test_gilc.py`` checks the file's claims and that the table is this
script's rendering of the JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import ilc
from ilc.nonlinear import open_loop_swing_up, pendulum_swing_up

#: gILC's error norms ‖e‖₂ (rad) of its tutorials over trials 1–5, its time per trial (s),
#: and the final error of the bounded tutorial.
GILC = {
    "unbounded": {"error_norms": [159.7, 24.5, 3.01, 0.140, 0.0041], "seconds_per_trial": 7.0},
    "bounded": {"final_error": 0.0378, "bound": 2.0},
}

#: The relative agreement claimed with gILC's quoted norms (they are given to three
#: significant digits, the last to two: its rounding alone is up to 1.2 %).
RTOL_GILC = 0.02

#: The target of the bounded Newton step: seconds per trial at N = 2000.
BOUNDED_TARGET_SECONDS = 2.0

UPDATES = 4  # five trials: the model-optimal input, then four learned ones
OUT = Path(__file__).parent / "results"


def _laws(model, bound):
    """name -> (law, tutorial, start, target)."""
    b = (-bound, bound)
    return {
        "OptimalNonlinearILC(model)  [default: input correction]":
            (ilc.OptimalNonlinearILC(model), "unbounded", "model-optimal", "plant"),
        "OptimalNonlinearILC(model, correction='output')":
            (ilc.OptimalNonlinearILC(model, correction="output"), "unbounded", "model-optimal",
             "plant"),
        "NewtonILC(model)  [default: input correction, projection]":
            (ilc.NewtonILC(model), "unbounded", "model-optimal", "plant"),
        "NewtonILC(model, correction='output')":
            (ilc.NewtonILC(model, correction="output"), "unbounded", "model-optimal", "plant"),
        "NewtonILC(model, globalization='line search')":
            (ilc.NewtonILC(model, globalization="line search"), "unbounded", "model-optimal",
             "plant"),
        "NewtonILC, unglobalised (correction='output', globalization='none')":
            (ilc.NewtonILC(model, correction="output", globalization="none"), "unbounded",
             "model-optimal", "plant"),
        "NewtonILC(model), from zero, on the model":
            (ilc.NewtonILC(model), "unbounded", "zero", "model"),
        "NewtonILC, unglobalised, from zero, on the model":
            (ilc.NewtonILC(model, correction="output", globalization="none"), "unbounded",
             "zero", "model"),
        f"OptimalNonlinearILC(model, input_bounds=±{bound:g})":
            (ilc.OptimalNonlinearILC(model, input_bounds=b), "bounded", "model-optimal", "plant"),
        f"NewtonILC(model, input_bounds=±{bound:g})":
            (ilc.NewtonILC(model, input_bounds=b), "bounded", "model-optimal", "plant"),
    }


def _run(law, setting, start, target, updates=UPDATES):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ilc.DivergenceWarning)
        res = ilc.simulate(setting.plant if target == "plant" else setting.model, law,
                           setting.reference, updates, initial_input=start)
    rec = res.log
    row = {
        "error_norms": [float(v) for v in res.error_norms],
        "seconds_per_update": [float(r.seconds) for r in rec],
        "mean_seconds": float(np.mean([r.seconds for r in rec])) if rec else None,
        "max_input": float(np.abs(res.inputs).max()),
        "diverged": bool(res.diverged),
    }
    if isinstance(law, ilc.NewtonILC):
        row["predicted_errors"] = [float(r.predicted_error) for r in rec]
        row["step_lengths"] = [float(r.step_length) for r in rec]
    return row


def _load():
    return [round(v, 2) for v in os.getloadavg()] if hasattr(os, "getloadavg") else None


def run(skip_baseline: bool = False) -> dict:
    """Run every case; the result as a JSON-ready dict."""
    load_before = _load()
    setting = open_loop_swing_up()
    model, bound = setting.model, GILC["bounded"]["bound"]
    t0 = time.perf_counter()
    offline = {
        "unbounded": ilc.simulate(model, ilc.OptimalNonlinearILC(model), setting.reference,
                                  1).inputs[-1],
        "bounded": ilc.simulate(model, ilc.OptimalNonlinearILC(model, input_bounds=(-bound, bound)),
                                setting.reference, 1).inputs[-1],
    }
    offline_seconds = time.perf_counter() - t0
    rows = {}
    for name, (law, tutorial, start, target) in _laws(model, bound).items():
        u0 = None if start == "zero" else offline[tutorial]
        rows[name] = {"tutorial": tutorial, "start": start, "target": target,
                      **_run(law, setting, u0, target)}
        print(f"{name}: {np.array2string(np.array(rows[name]['error_norms']), precision=4)}",
              flush=True)
    # the bounded Newton step at N = 2000 on the swing-up under PD feedback, beside the unbounded
    pd = pendulum_swing_up()
    u_pd = ilc.simulate(pd.model, ilc.OptimalNonlinearILC(pd.model), pd.reference,
                        1).inputs[-1]
    pd_rows = {
        "unbounded": _run(ilc.NewtonILC(pd.model), pd, u_pd, "plant"),
        "bounded": _run(ilc.NewtonILC(pd.model, input_bounds=(-bound, bound)), pd,
                        np.clip(u_pd, -bound, bound), "plant"),
    }
    baseline = None
    if not skip_baseline:  # one update of the earlier bounded solver (LSMR inside lsq_linear)
        old = ilc.NewtonILC(model, input_bounds=(-bound, bound), matrix_free=True,
                            correction="output", globalization="none")
        baseline = _run(old, setting, offline["bounded"], "plant", updates=1)
    return {
        "machine": {"platform": platform.machine(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "load_before": load_before, "load_after": _load()},
        "N": setting.N, "dt": setting.dt, "bound": bound, "updates": UPDATES,
        "offline_seconds": offline_seconds, "gilc": GILC, "rtol_gilc": RTOL_GILC,
        "rows": rows, "pd_swing_up": {"N": pd.N, **pd_rows}, "old_bounded": baseline,
        "bounded_target_seconds": BOUNDED_TARGET_SECONDS,
    }


def _fmt(v, digits=3):
    return "—" if v is None else f"{v:.{digits}g}"


def deviation_from_gilc(result) -> float:
    """The largest relative deviation of the default optimal law's norms from gILC's."""
    ours = np.array(result["rows"][_default_optimal(result)]["error_norms"])
    theirs = np.array(result["gilc"]["unbounded"]["error_norms"])
    return float(np.max(np.abs(ours - theirs) / theirs))


def _default_optimal(result):
    return next(n for n in result["rows"] if n.startswith("OptimalNonlinearILC(model)"))


def _row(result, prefix, tutorial="unbounded", target="plant"):
    return next(r for n, r in result["rows"].items() if n.startswith(prefix)
                and r["tutorial"] == tutorial and r["target"] == target)


def render(result) -> str:
    """The Markdown of a result (``tests/test_gilc.py`` checks the file is this)."""
    g = result["gilc"]
    m = result["machine"]
    lines = [
        "# gILC's pendulum swing-up tutorials", "",
        f"`python analysis/bench_gilc.py` on {m['platform']}, Python {m['python']}, "
        f"{m['cpus']} CPUs, load average {m['load_before']} before and {m['load_after']} "
        "after (the machine is shared: the times are indicative, their ratios within one run "
        "less affected).",
        "",
        f"The open-loop swing-up (`ilc.nonlinear.open_loop_swing_up()`: N = {result['N']} "
        f"samples of {1e3 * result['dt']:g} ms), five trials per law, the first with the "
        "model-optimal input (unconstrained, or within the bound for the bounded tutorial) "
        "unless \"from zero\".  ‖e‖₂ in rad per trial; s per update (both NLPs, or the "
        "estimate and the step).  gILC's numbers are those of its own tutorials.", "",
        "| law | tutorial | trial 1 | 2 | 3 | 4 | 5 | s / update | max \\|u\\| |",
        "|---|---|---|---|---|---|---|---|---|",
        "| **gILC** | unconstrained | "
        + " | ".join(f"{v:g}" for v in g["unbounded"]["error_norms"])
        + f" | ≈ {g['unbounded']['seconds_per_trial']:g} | |",
        f"| **gILC** | \\|u\\| ≤ {g['bounded']['bound']:g} | | | | | "
        f"{g['bounded']['final_error']:g} | | |",
    ]
    for name, row in result["rows"].items():
        where = ("unconstrained" if row["tutorial"] == "unbounded"
                 else f"\\|u\\| ≤ {result['bound']:g}")
        if row["start"] == "zero":
            where += ", from zero on the model" if row["target"] == "model" else ", from zero"
        norms = row["error_norms"] + [None] * (5 - len(row["error_norms"]))
        lines.append(f"| `{name}` | {where} | " + " | ".join(_fmt(v, 4) for v in norms)
                     + f" | {_fmt(row['mean_seconds'])} | {row['max_input']:.4g} |")
    dev = deviation_from_gilc(result)
    opt = result["rows"][_default_optimal(result)]
    newton = _row(result, "NewtonILC(model)  [default")
    zero = _row(result, "NewtonILC(model), from zero", target="model")
    nb = _row(result, f"NewtonILC(model, input_bounds=±{result['bound']:g})", tutorial="bounded")
    ob = _row(result, f"OptimalNonlinearILC(model, input_bounds=±{result['bound']:g})",
              tutorial="bounded")
    pd = result["pd_swing_up"]
    ratio_pd = pd["bounded"]["mean_seconds"] / pd["unbounded"]["mean_seconds"]
    z = np.array(zero["error_norms"])
    falls = "falls on every trial" if np.all(np.diff(z) < 0) else "does not fall on every trial"
    unglobalised = _row(result, "NewtonILC, unglobalised, from zero", target="model")
    grows = unglobalised["error_norms"][1] / z[0]
    lines += [
        "",
        f"- The default `OptimalNonlinearILC(model)` is within {100 * dev:.2g} % of gILC's "
        f"norms on every trial (claimed: {100 * result['rtol_gilc']:g} %), at "
        f"{opt['mean_seconds']:.2g} s per update against gILC's ≈ "
        f"{g['unbounded']['seconds_per_trial']:g} s; bounded, it ends at "
        f"{ob['error_norms'][-1]:.3g} rad (gILC: {g['bounded']['final_error']:g}).",
        f"- The default `NewtonILC(model)` learns the unconstrained tutorial to "
        f"{newton['error_norms'][-1]:.2g} rad in four updates; from zero on the model its "
        f"error {falls}, to {z[-1]:.2g} rad (without the correction and the globalisation it "
        f"grows {grows:.3g}-fold at the first update).",
        f"- Bounded Newton learning: {nb['mean_seconds']:.2g} s per update at N = "
        f"{result['N']} ({nb['mean_seconds'] / newton['mean_seconds']:.2g} × the unbounded "
        f"Newton update, {nb['mean_seconds'] / ob['mean_seconds']:.2g} × the bounded optimal "
        f"law's), and {pd['bounded']['mean_seconds']:.2g} s on the swing-up under PD feedback "
        f"at N = {pd['N']} ({ratio_pd:.2g} × its unbounded update; there the error falls "
        f"from {pd['bounded']['error_norms'][0]:.3g} to {pd['bounded']['error_norms'][-1]:.3g} "
        f"rad, unbounded to {pd['unbounded']['error_norms'][-1]:.3g}); the target is "
        f"{result['bounded_target_seconds']:g} s.  The largest input of every bounded trial "
        f"is {max(nb['max_input'], ob['max_input']):.6g} N m.",
    ]
    old = result.get("old_bounded")
    if old is not None:
        lines.append(f"- The matrix-free bounded solver of earlier versions (LSMR inside "
                     f"`scipy.optimize.lsq_linear`, `matrix_free=True`) takes "
                     f"{old['mean_seconds']:.3g} s for one update here: "
                     f"{old['mean_seconds'] / nb['mean_seconds']:.0f} × the default's.")
    return "\n".join(lines) + "\n"


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-baseline", action="store_true",
                        help="skip the one update of the earlier matrix-free bounded solver")
    parser.add_argument("--render", action="store_true",
                        help="only rewrite the Markdown from the stored JSON")
    args = parser.parse_args(argv)
    OUT.mkdir(exist_ok=True)
    if args.render:
        result = json.loads((OUT / "bench_gilc.json").read_text())
    else:
        result = run(skip_baseline=args.skip_baseline)
        (OUT / "bench_gilc.json").write_text(json.dumps(result, indent=1) + "\n")
    text = render(result)
    (OUT / "bench_gilc.md").write_text(text)
    print(text)
    return result


if __name__ == "__main__":
    main(sys.argv[1:])
