"""Benchmark: one matrix-free NewtonILC update in O(N) memory.

Run ``python analysis/bench_newton.py [N_small N_large]`` (default 10 000 and 100 000).
Each N runs in a fresh child process: it builds a nonlinear trial (a stable
first-order plant with a saturating nonlinearity, ``x⁺ = 0.5 x + 0.05 tanh(3x) +
0.1 u``, ``y = x``) and its model (coefficients 5 % off), runs one trial and one
Newton update (LSQR on ``jvp``/``vjp``), and reports its peak resident memory
above what the imports take (``ru_maxrss`` at the end minus at the start of the
child): the trials, their derivative functions, the trial runs and the update.  The ratio of the two
growths is the result: about the ratio of the N's (10) for O(N) memory, its
square (100) for a dense Jacobian.  Writes
``analysis/results/bench_newton.md``.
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


def _child(N, queue):
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # the imports, N-independent
    plant, model = _trial(N, 0.5, 0.05), _trial(N, 0.5 * 1.05, 0.05 * 0.95)
    t = np.arange(N) * 1e-3
    reference = np.sin(2 * np.pi * t / (N * 1e-3)) * 0.5
    law = ilc.NewtonILC(model, tol=1e-10)
    u = np.zeros(N)
    e = reference - plant(u)
    t0 = time.perf_counter()
    u1 = law.update(plant, u, e)
    seconds = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    e1 = reference - plant(u1)
    queue.put({"N": N, "kib": max(after - base, 0), "peak_kib": after, "seconds": seconds,
               "iterations": law.records[-1].iterations,
               "reduction": float(np.linalg.norm(e1) / np.linalg.norm(e))})


def run(N: int) -> dict:
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_child, args=(N, queue))
    proc.start()
    out = queue.get()
    proc.join()
    return out


def main(small: int = 10_000, large: int = 100_000) -> dict:
    a, b = run(small), run(large)
    # a 1 MiB floor keeps a tiny growth from dividing
    ratio = max(b["kib"], 1024) / max(a["kib"], 1024)
    result = {"small": a, "large": b, "memory_ratio": ratio, "N_ratio": large / small}
    lines = [
        "# NewtonILC memory (one matrix-free update)", "",
        f"`python analysis/bench_newton.py {small} {large}` on {platform.machine()}, "
        f"Python {platform.python_version()}.", "",
        "| N | peak memory above the imports (KiB) | peak RSS (KiB) | s | LSQR iterations | "
        "‖e₁‖/‖e₀‖ |",
        "|---|---|---|---|---|---|",
    ]
    for row in (a, b):
        lines.append(f"| {row['N']} | {row['kib']} | {row['peak_kib']} | {row['seconds']:.2f} "
                     f"| {row['iterations']} | {row['reduction']:.2e} |")
    lines += ["", f"Memory ratio {ratio:.2f} for an N ratio of {large / small:g}: "
              f"O(N) memory gives about the N ratio, a dense Jacobian its square "
              f"({(large / small) ** 2:g})."]
    out = Path(__file__).parent / "results" / "bench_newton.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return result


if __name__ == "__main__":
    args = [int(v) for v in sys.argv[1:3]]
    main(*args)
