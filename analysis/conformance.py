"""Conformance of the convergence certificates with simulation.

For each (plant, law) of a curated family — integrator servo, PID closed loop with
an integrating controller, non-minimum-phase motor, lightly damped resonance,
MIMO plant with near-equal singular values, near-marginal laws — the verdict of
:func:`ilc.convergence` is checked against ``trials`` simulated learning trials
(:func:`ilc.simulate`, 200 by default) from the reference's first trial and from
the worst initial error direction (the top right singular vector of ``E``, for
plants with ``cond(G) ≤ WORST_START_COND``):

* "monotone": ``‖e_k − e_∞‖`` never rises (beyond ``ROUNDING`` relative to ``‖e_0 − e_∞‖``);
* "marginal: bounded, ...": ``‖e_k‖`` never rises (beyond rounding);
* "asymptotic with transient growth": the simulated peak of
  ``‖e_k − e_∞‖ / ‖e_0 − e_∞‖`` is at most the certified ``transient_growth``;
* "divergent": the error grows (its last norm exceeds the first, or the run diverged);
* "not certified": no claim (the reason is listed).

The table is printed and written to ``analysis/results/conformance.md``; the run
fails (exit status 1) on any disagreement.

Usage, from the repository root::

    python analysis/conformance.py              # the family at N = 150, 200 trials
    python analysis/conformance.py --N 60 --trials 200
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time
import warnings

import control as ct
import numpy as np

import ilc
from ilc.certificates.bounds import ASYMPTOTIC, DIVERGENT, MARGINAL, MONOTONE

#: Relative rounding allowed when an error norm "never rises".
ROUNDING = 1e-9


#: The worst-direction start ``u_0 = −G⁻¹ v`` is simulated only while ``cond(G)`` is at
#: most this (beyond, ``u_0`` would be dominated by round-off).
WORST_START_COND = 1e8


def family(N: int = 150) -> list[tuple[str, str, object, object]]:
    """The curated ``(plant name, law name, lifted plant, law)`` family at trial length ``N``."""
    dt = 1e-2
    cases = []

    def add(pname, plant, laws):
        G = ilc.LiftedSystem(plant, N)
        for lname, law in laws(G).items():
            cases.append((pname, lname, G, law))

    integ = ct.c2d(ct.tf([10.0], [1.0, 10.0, 0.0]), dt)  # k wn / (s (s + wn))
    integ_model = ct.c2d(ct.tf([12.0], [1.0, 10.0, 0.0]), dt)
    add("integrator servo", integ, lambda G: {
        "model inverse (20 % gain error, 0.8)": ilc.UpdateLaw(ilc.ModelInverse(integ_model, 0.8)),
        "P-type 0.5/h_r": ilc.UpdateLaw(ilc.PType(0.5 / G.markov[0, 0, 0])),
        "norm-optimal": ilc.NormOptimal(integ, change_weight=1e-3),
    })

    motor = ct.c2d(ct.tf([1.0], [0.05, 1.0, 0.0]), 1e-3)
    motor_model = ct.c2d(ct.tf([1.2], [0.05, 1.0, 0.0]), 1e-3)
    pi = ct.c2d(ct.tf([2.0, 10.0], [1.0, 0.0]), 1e-3, method="tustin")
    loop, loop_model = ct.feedback(motor, pi), ct.feedback(motor_model, pi)
    add("PID loop (integrating controller)", loop, lambda G: {
        "model inverse (20 % gain error, 0.8)": ilc.UpdateLaw(ilc.ModelInverse(loop_model, 0.8)),
        "gradient": ilc.UpdateLaw(ilc.Gradient(loop, 1.0 / np.linalg.norm(G.matrix, 2) ** 2)),
    })

    nmp = ilc.reporting.examples.flexible_servo(1e-3, output="load")
    add("non-minimum-phase motor", nmp, lambda G: {
        "norm-optimal Wd = 1e-4": ilc.NormOptimal(nmp, change_weight=1e-4),
        "regularised inverse λ = 1e-6": ilc.UpdateLaw(ilc.ModelInverse(nmp, regularization=1e-6)),
    })

    wn = 30.0
    res = ct.c2d(ct.tf([wn**2], [1.0, 2 * 0.01 * wn, wn**2]), dt)
    add("lightly damped resonance", res, lambda G: {
        "P-type 0.5/h_r": ilc.UpdateLaw(ilc.PType(0.5 / G.markov[0, 0, 0])),
        "model inverse (exact, 0.5)": ilc.UpdateLaw(ilc.ModelInverse(res, 0.5)),
        "model inverse 10 % error + Q": ilc.UpdateLaw(ilc.ModelInverse(1.1 * res, 1.0),
                                                      Q=ilc.ZeroPhaseLowPass(3.0)),
    })

    A = np.diag([0.6, 0.59, 0.3])
    B = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])
    C = np.array([[1.0, 0.01, 0.0], [0.0, 1.0, 0.1]])
    mimo = ct.ss(A, B, C, np.zeros((2, 2)), dt)  # h_1 = C B with near-equal singular values
    add("MIMO, near-equal singular values", mimo, lambda G: {
        "model inverse (exact, 0.7)": ilc.UpdateLaw(ilc.ModelInverse(mimo, 0.7)),
        "P-type 0.5 h_r⁻¹": ilc.UpdateLaw(ilc.PType(0.5 * np.linalg.inv(G.markov[0]))),
    })

    plant = ct.c2d(ct.tf([4.0], [1.0, 3.0, 4.0]), dt)
    add("near-marginal laws", plant, lambda G: {
        "P-type 1.999/h_r": ilc.UpdateLaw(ilc.PType(1.999 / G.markov[0, 0, 0])),
        "P-type 2.001/h_r": ilc.UpdateLaw(ilc.PType(2.001 / G.markov[0, 0, 0])),
        "model inverse gain 1.999": ilc.UpdateLaw(ilc.ModelInverse(plant, 1.999)),
        "model inverse gain 2.001": ilc.UpdateLaw(ilc.ModelInverse(plant, 2.001)),
        "P-type 0": ilc.UpdateLaw(ilc.PType(0.0)),
    })
    return cases


def _runs(G, law, rep, reference, trials):
    """Error-norm sequences: from ``u_0 = 0`` and from the worst initial error direction."""
    runs = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ilc.DivergenceWarning)
        res = ilc.simulate(G, law, reference, trials)
        runs.append(res)
        E = rep._details.get("E")
        square = isinstance(E, np.ndarray) and E.shape[0] == G.matrix.shape[1]
        if square and np.linalg.cond(G.matrix) <= WORST_START_COND:
            v = np.linalg.svd(E)[2][0]  # e_0 − e_∞ = v with y_d = 0 (e_∞ = 0)
            u0 = -np.linalg.solve(G.matrix, v).reshape(G.N, G.n_inputs).T
            runs.append(ilc.simulate(G, law, np.zeros((G.n_outputs, G.N)), trials,
                                     initial_input=u0))
    return runs


def check(G, law, trials: int = 200) -> dict:
    """One row: the certificate, the simulated behaviour and whether they agree."""
    reference = np.tile(ilc.smooth_step(G.N, G.dt), (G.n_outputs, 1))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ilc.IllConditionedWarning)
        rep = ilc.convergence(G, law, reference, method="dense")
        runs = _runs(G, law, rep, reference, trials)
    peak, rises, grows = 0.0, 0.0, False
    for i, res in enumerate(runs):
        errs = res.errors.reshape(res.errors.shape[0], -1)
        e_inf = rep.converged_error if i == 0 else None  # y_d = 0 in the second run: e_∞ = 0
        e_inf = np.zeros(errs.shape[1]) if e_inf is None else np.ravel(e_inf)
        dev = np.linalg.norm(errs - e_inf, axis=1)
        if rep.verdict == MARGINAL:
            dev = res.error_norms
        scale = max(dev[0], 1e-300)
        peak = max(peak, float(np.max(dev) / scale))
        rises = max(rises, float(np.max(np.diff(dev), initial=0.0) / scale))
        grows = grows or bool(res.diverged or res.error_norms[-1] > res.error_norms[0])
    if rep.verdict in (MONOTONE, MARGINAL):
        agree, claim = rises <= ROUNDING, "never rises"
    elif rep.verdict == ASYMPTOTIC:
        agree, claim = peak <= rep.transient_growth * (1 + 1e-9), "peak ≤ growth bound"
    elif rep.verdict == DIVERGENT:
        agree, claim = grows, "grows"
    else:
        agree, claim = True, "no claim: " + rep.reason
    return {"verdict": rep.verdict, "rho": rep.spectral_radius,
            "error_bound": rep.error_monotone_bound, "growth_bound": rep.transient_growth,
            "simulated_peak": peak, "largest_rise": rises, "claim": claim,
            "runs": len(runs), "trials": trials, "agree": bool(agree)}


def run(N: int = 150, trials: int = 200) -> list[dict]:
    """Every case of :func:`family`: a list of rows (with ``plant`` and ``law``)."""
    rows = []
    for pname, lname, G, law in family(N):
        rows.append({"plant": pname, "law": lname, **check(G, law, trials)})
    return rows


def _fmt(v):
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "**NO**"
    if isinstance(v, float):
        return "∞" if np.isinf(v) else f"{v:.4g}"
    return str(v)


def to_markdown(rows, N, trials, seconds) -> str:
    cols = ["plant", "law", "verdict", "rho", "error_bound", "growth_bound", "simulated_peak",
            "largest_rise", "claim", "agree"]
    bad = sum(not r["agree"] for r in rows)
    lines = [
        "# Conformance of the certificates with simulation",
        "",
        f"`python analysis/conformance.py --N {N} --trials {trials}`: {len(rows)} cases, "
        f"{trials} simulated trials each (from the reference and, where the dense `E` "
        f"exists, from its worst direction); **{bad} disagreements**; {seconds:.0f} s; "
        f"ilc on numpy {np.__version__}, python-control {ct.__version__}.",
        "",
        "Claims: monotone / marginal ⇒ the error norm never rises (beyond "
        f"{ROUNDING:g} relative); asymptotic ⇒ the simulated peak of ‖e_k − e_∞‖/‖e_0 − e_∞‖ "
        "≤ the certified transient growth; divergent ⇒ the error grows; not certified ⇒ "
        "no claim.",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "|".join("---" for _ in cols) + "|",
    ]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--N", type=int, default=150)
    p.add_argument("--trials", type=int, default=200)
    p.add_argument("--out", default=str(pathlib.Path(__file__).parent / "results"
                                        / "conformance.md"))
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    rows = run(args.N, args.trials)
    text = to_markdown(rows, args.N, args.trials, time.perf_counter() - t0)
    print(text)
    pathlib.Path(args.out).write_text(text)
    return 0 if all(r["agree"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
