"""Benchmark: one NewtonILC update in O(N) memory, matrix-free and by default.

Run ``python analysis/bench_newton.py [N_small N_large]`` (default 10 000 and 100 000).
Each N and law runs in a fresh child process: it builds a nonlinear trial (a stable
first-order plant with a saturating nonlinearity, ``x⁺ = 0.5 x + 0.05 tanh(3x) +
0.1 u``, ``y = x``) and its model (coefficients 5 % off), runs one trial and one
Newton update, and reports its peak resident memory above what the imports take
(``ru_maxrss`` at the end minus at the start of the child): the trials, their
derivative functions, the trial runs and the update.  Two laws: the matrix-free
step (LSQR on ``jvp``/``vjp``, the output correction, no line search:
``NewtonILC(model, matrix_free=True, correction="output", globalization="none")``)
and the default (the input-correction fit, the sparse step in the states and the
projected line search).  The ratio of each law's two growths is the result: about
the ratio of the N's (10) for O(N) memory, its square (100) for a dense Jacobian.
Writes ``analysis/results/bench_newton.md``.
"""

from __future__ import annotations

import multiprocessing as mp
import platform
import resource
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

import ilc


def _trial(N, a, b):
    x, u = ca.SX.sym("x"), ca.SX.sym("u")
    f = ca.Function("f", [x, u], [a * x + b * ca.tanh(3 * x) + 0.1 * u])
    return ilc.NonlinearTrial(f, None, [0.0], N, 1e-3)


LAWS = {
    "matrix-free": {"matrix_free": True, "correction": "output", "globalization": "none",
                    "tol": 1e-10},
    "default": {},
}


def _child(N, name, queue):
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # the imports, N-independent
    plant, model = _trial(N, 0.5, 0.05), _trial(N, 0.5 * 1.05, 0.05 * 0.95)
    t = np.arange(N) * 1e-3
    reference = np.sin(2 * np.pi * t / (N * 1e-3)) * 0.5
    ws = ilc.NewtonILC(model, **LAWS[name]).start(plant, reference=reference)
    u = np.zeros(N)
    e = reference - plant(u)
    t0 = time.perf_counter()
    u1 = ws.update(u, e)
    seconds = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    e1 = reference - plant(u1)
    queue.put({"N": N, "law": name, "kib": max(after - base, 0), "peak_kib": after,
               "seconds": seconds,
               "iterations": ws.log[-1].iterations,
               "reduction": float(np.linalg.norm(e1) / np.linalg.norm(e))})


def run(N: int, name: str = "matrix-free") -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_child, args=(N, name, queue))
    proc.start()
    out = queue.get()
    proc.join()
    return out


def main(small: int = 10_000, large: int = 100_000) -> dict:
    result = {"N_ratio": large / small}
    lines = [
        "# NewtonILC memory (one update)", "",
        f"`python analysis/bench_newton.py {small} {large}` on {platform.machine()}, "
        f"Python {platform.python_version()}.", "",
        "| law | N | peak memory above the imports (KiB) | peak RSS (KiB) | s | iterations | "
        "‖e₁‖/‖e₀‖ |",
        "|---|---|---|---|---|---|---|",
    ]
    ratios = {}
    for name in LAWS:
        a, b = run(small, name), run(large, name)
        # a 1 MiB floor keeps a tiny growth from dividing
        ratios[name] = max(b["kib"], 1024) / max(a["kib"], 1024)
        result[name] = {"small": a, "large": b, "memory_ratio": ratios[name]}
        for row in (a, b):
            lines.append(f"| {name} | {row['N']} | {row['kib']} | {row['peak_kib']} | "
                         f"{row['seconds']:.2f} | {row['iterations']} | "
                         f"{row['reduction']:.2e} |")
    lines += ["", "Memory ratios " + ", ".join(f"{ratios[n]:.2f} ({n})" for n in LAWS)
              + f" for an N ratio of {large / small:g}: O(N) memory gives about the N ratio, "
              f"a dense Jacobian its square ({(large / small) ** 2:g})."]
    out = Path(__file__).parent / "results" / "bench_newton.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return result


if __name__ == "__main__":
    args = [int(v) for v in sys.argv[1:3]]
    main(*args)
