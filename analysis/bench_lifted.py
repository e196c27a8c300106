"""Benchmark: matrix-free ``G.apply`` against building the dense lifted matrix and a matvec.

Run ``python analysis/bench_lifted.py [N]`` (default N = 4000).  Prints the times,
their ratio and the agreement of the two results.  Times are best of several
repeats with ``time.perf_counter``; the ratio is what to compare across machines.
"""

from __future__ import annotations

import platform
import sys
import time

import numpy as np

import ilc
from ilc.reporting.examples import flexible_servo


def best_of(fn, repeats=5):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main(N: int = 4000) -> dict:
    plant = flexible_servo(1e-3)
    u = np.random.default_rng(0).standard_normal(N)

    G = ilc.LiftedSystem(plant, N)

    def matrix_free():
        return G.apply(u)

    def dense():
        G.__dict__.pop("matrix", None)  # build the dense matrix anew every repeat
        return G.matrix @ u

    t_fast, y_fast = best_of(matrix_free)
    t_dense, y_dense = best_of(dense, repeats=3)
    err = float(np.abs(y_fast - y_dense).max() / np.abs(y_dense).max())
    machine = platform.processor() or platform.machine()
    print(f"machine: {machine}, python {platform.python_version()}")
    print(f"N = {N}: G.apply {t_fast * 1e3:.2f} ms, dense build + matvec {t_dense * 1e3:.1f} ms, "
          f"ratio {t_dense / t_fast:.0f}x, max relative difference {err:.1e}")
    return {"N": N, "apply": t_fast, "dense": t_dense, "ratio": t_dense / t_fast, "error": err}


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4000)
