"""``ConstrainedNormOptimal`` against an independent QP solver: cvxpy with Clarabel.

For each case of a random family — SISO and 2×2 MIMO stable plants; input, rate
and output bounds that saturate; weights from 1e-6 to 1 — one update of the law
(its default solver, on the stage-wise QP with the model's states) is compared
with the optimum that cvxpy and Clarabel (an interior-point conic solver,
nothing shared with the package's solvers) find for the same QP written from
the dense lifted matrices in the inputs alone:

    min  we ‖e − M Δ‖² + wd ‖Δ‖² + wu ‖u + Δ‖²
    s.t. lo ≤ u + Δ ≤ hi,   rlo ≤ D (u + Δ) ≤ rhi,   ylo ≤ y + M Δ ≤ yhi

(``M`` the model's lifted matrix, ``D`` the first difference, ``y = r − e``).
Both answers' costs are evaluated by the same dense formula.  The claims:

* the package's cost equals the reference's to ``COST_RTOL`` = 1e-6 relative;
* every bound of the package's input holds to ``BOUND_ATOL`` = 1e-7.

The family is what ``tests/test_constrained_reference.py`` runs (it asserts the
same claims); this script writes the table to
``analysis/results/constrained_reference.md`` (and ``.json``) and its summary
into ``docs/laws/constrained.md``, between its markers.

Usage, from the repository root::

    python analysis/constrained_reference.py
"""

from __future__ import annotations

import json
import pathlib
import platform
import sys
from pathlib import Path

import control as ct
import numpy as np

import ilc

sys.path.insert(0, str(Path(__file__).resolve().parent))
import generated_blocks

RESULTS = pathlib.Path(__file__).parent / "results"


DOCS = pathlib.Path(__file__).parents[1] / "docs" / "laws" / "constrained.md"


def docs_block(source, text=None):
    """The lines between the markers of ``analysis/<source>`` in ``docs/laws/constrained.md``."""
    return generated_blocks.block(DOCS, source, text)


def update_docs(source, lines):
    """Put ``lines`` between the markers of ``analysis/<source>`` in the docs page."""
    generated_blocks.replace_block(DOCS, source, lines)
COST_RTOL = 1e-6
BOUND_ATOL = 1e-7
SEED = 20240521


def _plant(rng, n, nu, ny):
    """A random stable discrete plant (poles in the disc of radius 0.9), delay 1."""
    poles = rng.uniform(-0.9, 0.9, n)
    V = rng.normal(size=(n, n)) + 3 * np.eye(n)
    A = V @ np.diag(poles) @ np.linalg.inv(V)
    return ct.ss(A, rng.normal(size=(n, nu)), rng.normal(size=(ny, n)), np.zeros((ny, nu)), 0.01)


def family(seed=SEED):
    """The cases: dicts of a plant, weights, bounds, the trial ``(u, e, r)`` and a label."""
    rng = np.random.default_rng(seed)
    weights = [1.0, 1e-2, 1e-4, 1e-6]
    cases = []
    for k in range(12):
        mimo = k >= 6
        nu = ny = 2 if mimo else 1
        N = 14 if mimo else 20
        plant = _plant(rng, int(rng.integers(2, 4)), nu, ny)
        G = ilc.LiftedSystem(plant, N)
        t = np.arange(N)
        r = np.vstack([np.sin(2 * np.pi * (t + 3 * i) / N) + 0.3 * rng.normal(size=N)
                       for i in range(ny)])
        kinds = ["input", "input+rate", "input+output", "input+rate+output"][k % 4]
        case = {
            "label": f"{'MIMO 2x2' if mimo else 'SISO'} #{k % 6 + 1}: {kinds}",
            "plant": plant, "N": N, "reference": r,
            "error_weight": 1.0 if k % 3 else 0.5,
            "change_weight": weights[k % 4],
            "input_weight": [0.0, 1e-6, 1e-3][k % 3],
        }
        # every second case starts from a nonzero input (a later trial)
        u0 = np.zeros((nu, N))
        if k % 2:
            u0 = 0.3 * np.cumsum(rng.normal(size=(nu, N)), axis=1) / np.sqrt(N)
        e0 = r - G.apply(u0)
        # the bounds cut the unconstrained update of the case's weights (they saturate)
        # and hold at u0 (so that u0 is feasible)
        free = ilc.NormOptimal(G, **{w: case[w] for w in ("error_weight", "change_weight",
                                                          "input_weight")}).update(G, u0, e0)
        top, bottom = max(u0.max(), 0.0), min(u0.min(), 0.0)
        case["input_bounds"] = (bottom - 0.35 * max(bottom - free.min(), 1e-3),
                                top + 0.35 * max(free.max() - top, 1e-3))
        if "rate" in kinds:
            rate = max(np.abs(np.diff(u0)).max(), 0.3 * np.abs(np.diff(free)).max())
            case["rate_bounds"] = (-rate, rate)
        if "output" in kinds:
            y0 = G.apply(u0)
            y_cut = G.apply(np.clip(free, *case["input_bounds"]))
            case["output_bounds"] = (min(y0.min(), -0.8 * np.abs(r).max()),
                                     max(y0.max(), 0.6 * float(np.abs(y_cut).max())))
        case["u"], case["e"] = u0, e0
        cases.append(case)
    return cases


def _law_kwargs(case):
    keys = ("error_weight", "change_weight", "input_weight", "input_bounds", "rate_bounds",
            "output_bounds")
    return {k: case[k] for k in keys if k in case}


def cost(case, M, u1):
    """The update's cost ``we‖e − MΔ‖² + wd‖Δ‖² + wu‖u1‖²`` of the input ``u1``."""
    d = (u1 - case["u"]).T.ravel()
    e_next = case["e"].T.ravel() - M @ d
    return float(case["error_weight"] * e_next @ e_next + case["change_weight"] * d @ d
                 + case["input_weight"] * u1.T.ravel() @ u1.T.ravel())


def violation(case, M, u1):
    """The largest amount by which ``u1`` breaks a bound of the case (0 when none)."""
    worst = 0.0
    lo, hi = case["input_bounds"]
    worst = max(worst, float(np.max(u1 - hi)), float(np.max(lo - u1)))
    if "rate_bounds" in case:
        lo, hi = case["rate_bounds"]
        du = np.diff(u1, axis=1)
        worst = max(worst, float(np.max(du - hi)), float(np.max(lo - du)))
    if "output_bounds" in case:
        lo, hi = case["output_bounds"]
        y = (case["reference"] - case["e"]).T.ravel() + M @ (u1 - case["u"]).T.ravel()
        worst = max(worst, float(np.max(y - hi)), float(np.max(lo - y)))
    return worst


def reference_solution(case, M):
    """The optimum by cvxpy with Clarabel, from the dense lifted matrix ``M``."""
    import cvxpy as cp

    u0 = case["u"]
    nu, N = u0.shape
    u0v, e0v = u0.T.ravel(), case["e"].T.ravel()
    d = cp.Variable(N * nu)
    u1 = u0v + d
    objective = (case["error_weight"] * cp.sum_squares(e0v - M @ d)
                 + case["change_weight"] * cp.sum_squares(d)
                 + case["input_weight"] * cp.sum_squares(u1))
    lo, hi = case["input_bounds"]
    cons = [u1 >= lo, u1 <= hi]
    if "rate_bounds" in case:
        lo, hi = case["rate_bounds"]
        Dm = np.kron(np.eye(N, k=1)[:-1] - np.eye(N)[:-1], np.eye(nu))  # u(t+1) − u(t)
        cons += [Dm @ u1 >= lo, Dm @ u1 <= hi]
    if "output_bounds" in case:
        lo, hi = case["output_bounds"]
        y = (case["reference"] - case["e"]).T.ravel() + M @ d
        cons += [y >= lo, y <= hi]
    prob = cp.Problem(cp.Minimize(objective), cons)
    prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12,
               max_iter=200)
    return (u0v + d.value).reshape(N, nu).T, prob.status


def solve(case, solver=None):
    """One update of the law (its default solver, or ``solver`` first): ``(u1, solved by)``."""
    G = ilc.LiftedSystem(case["plant"], case["N"])
    kw = _law_kwargs(case) | ({} if solver is None else {"solver": solver})
    ws = ilc.ConstrainedNormOptimal(G, **kw).start(G, reference=case["reference"])
    u1 = ws.update(case["u"], case["e"])
    return u1, ws.log[-1].solver


def run_case(case, others=("osqp", "qpoases")):
    """One row: the package's and the reference's costs, their agreement, the bounds.

    ``others``: solvers of the chain also compared with the reference (their
    relative cost differences as ``"<solver> difference"``).
    """
    G = ilc.LiftedSystem(case["plant"], case["N"])
    u1, solver = solve(case)
    M = G.matrix
    u_ref, status = reference_solution(case, M)
    J, J_ref = cost(case, M, u1), cost(case, M, u_ref)
    active = int(np.sum(np.isclose(u1, case["input_bounds"][0], atol=1e-6)
                        | np.isclose(u1, case["input_bounds"][1], atol=1e-6)))
    row = {"case": case["label"], "N": case["N"], "change_weight": case["change_weight"],
           "input_weight": case["input_weight"], "solver": solver,
            "cost": J, "reference_cost": J_ref, "reference_status": status,
            "relative_cost_difference": (J - J_ref) / J_ref,
            "violation": violation(case, M, u1), "reference_violation": violation(case, M, u_ref),
           "active_input_samples": active}
    agree = abs(J - J_ref) <= COST_RTOL * J_ref and row["violation"] <= BOUND_ATOL
    for other in others:
        u_o, used = solve(case, other)
        row[f"{other} difference"] = (cost(case, M, u_o) - J_ref) / J_ref
        row[f"{other} violation"] = violation(case, M, u_o)
        agree &= (used == other and abs(row[f"{other} difference"]) <= COST_RTOL
                  and row[f"{other} violation"] <= BOUND_ATOL)
    row["agree"] = bool(agree)
    return row


def run(seed=SEED, others=("osqp", "qpoases")):
    """Every case of the family (:func:`family`), as rows."""
    return [run_case(c, others) for c in family(seed)]


def write(rows):
    worst_cost = max(abs(r["relative_cost_difference"]) for r in rows)
    worst_bound = max(r["violation"] for r in rows)
    worst_other = max(abs(v) for r in rows for k, v in r.items() if k.endswith(" difference"))
    summary = (f"All cases agree: **{all(r['agree'] for r in rows)}**; largest relative cost "
               f"difference {worst_cost:.1e}; largest bound violation of the package's input "
               f"{worst_bound:.1e}; largest relative cost difference of OSQP and qpOASES "
               f"{worst_other:.1e} ({len(rows)} cases).")
    lines = [
        "# ConstrainedNormOptimal against cvxpy + Clarabel",
        "",
        f"`python analysis/constrained_reference.py` (python {platform.python_version()}): "
        f"{len(rows)} random cases, one update each; the package's default solver on the "
        "stage-wise QP against cvxpy with Clarabel on the dense lifted QP.  Claims: cost "
        f"within {COST_RTOL:g} (relative), every bound held to {BOUND_ATOL:g}.",
        "",
        summary,
        "",
        "| case | N | Wd | Wu | solver | cost | reference cost | relative difference "
        "| package violation | reference violation | saturated samples | OSQP difference "
        "| qpOASES difference | agree |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['N']} | {r['change_weight']:g} | {r['input_weight']:g} | "
            f"{r['solver']} | {r['cost']:.6g} | {r['reference_cost']:.6g} | "
            f"{r['relative_cost_difference']:.1e} | {r['violation']:.1e} | "
            f"{r['reference_violation']:.1e} | {r['active_input_samples']} | "
            f"{r['osqp difference']:.1e} | {r['qpoases difference']:.1e} | "
            f"{'yes' if r['agree'] else 'NO'} |")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "constrained_reference.md").write_text("\n".join(lines) + "\n")
    (RESULTS / "constrained_reference.json").write_text(json.dumps(rows, indent=2) + "\n")
    update_docs("constrained_reference.py", [summary])


def main() -> int:
    rows = run()
    write(rows)
    for r in rows:
        print(f"{r['case']:32s} {r['relative_cost_difference']:+.1e}  violation "
              f"{r['violation']:.1e}  {'ok' if r['agree'] else 'DISAGREES'}")
    return 0 if all(r["agree"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
