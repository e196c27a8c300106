"""Would several vectors per pass pay?  The servo's state recursion on ``b`` stacked
signals in one compiled loop, against ``b`` passes of the package's kernel.

The block methods of the certificates (block Lanczos, several transient-growth
vectors at once) would need every operator to take a stack of signals; this
measures what the plant pass, the innermost loop of each product, would gain.
Two batched designs: a generic loop over the stack, and one unrolled like the
package's kernel (state and coefficients in scalars, one copy per signal).

Usage, from the repository root::

    python analysis/bench_batched.py        # writes analysis/results/bench_batched.md
"""

from __future__ import annotations

import time
from pathlib import Path

import numba
import numpy as np

import ilc
from ilc.core.recursion import _state_plus_input
from ilc.reporting.examples import flexible_servo

__all__ = ["main"]

OUT = Path(__file__).resolve().parent / "results" / "bench_batched.md"


@numba.njit(cache=False)
def _generic(A, B, C, D, U, Y):  # pragma: no cover - compiled
    b, T = U.shape
    n = A.shape[0]
    X = np.zeros((n, b))
    Xn = np.empty((n, b))
    for t in range(T):
        for k in range(b):
            s = 0.0
            for j in range(n):
                s += C[0, j] * X[j, k]
            Y[k, t] = s + D[0, 0] * U[k, t]
        for i in range(n):
            for k in range(b):
                s = B[i, 0] * U[k, t]
                for j in range(n):
                    s += A[i, j] * X[j, k]
                Xn[i, k] = s
        for i in range(n):
            for k in range(b):
                X[i, k] = Xn[i, k]


def _unrolled(n: int, b: int):
    lines = ["def lti(A, B, C, D, U, Y):"]
    lines += [f"    a{i}_{j} = A[{i}, {j}]" for i in range(n) for j in range(n)]
    lines += [f"    b{i} = B[{i}, 0]" for i in range(n)]
    lines += [f"    c{j} = C[0, {j}]" for j in range(n)] + ["    d = D[0, 0]"]
    lines += [f"    s{i}_{k} = 0.0" for i in range(n) for k in range(b)]
    lines.append("    for t in range(U.shape[1]):")
    for k in range(b):
        lines.append(f"        u{k} = U[{k}, t]")
        lines.append(f"        Y[{k}, t] = " + _state_plus_input(
            [f"c{j} * s{j}_{k}" for j in range(n)], [f"d * u{k}"]))
        for i in range(n):
            lines.append(f"        n{i}_{k} = " + _state_plus_input(
                [f"a{i}_{j} * s{j}_{k}" for j in range(n)], [f"b{i} * u{k}"]))
    for k in range(b):
        lines += [f"        s{i}_{k} = n{i}_{k}" for i in range(n)]
    namespace: dict = {}
    exec("\n".join(lines), namespace)
    return numba.njit(namespace["lti"])


def _best(fn, repeats: int = 7) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main(N: int = 100_000) -> str:
    G = ilc.LiftedSystem(flexible_servo(0.001), N)
    A, B, C, D = (np.ascontiguousarray(m) for m in G.shifted)
    rec = G._shifted_recursion
    rng = np.random.default_rng(0)
    rows = ["| signals b | b passes of the kernel | generic batched loop | unrolled batched "
            "loop | gain of the unrolled loop |", "|---|---|---|---|---|"]
    for b in (2, 4, 8):
        U = rng.standard_normal((b, N))
        Y = np.empty((b, N))
        kernel = _unrolled(A.shape[0], b)
        ref = np.vstack([rec.run(U[k:k + 1]) for k in range(b)])
        for fn in (_generic, kernel):
            fn(A, B, C, D, U, Y)
            assert np.allclose(Y, ref, rtol=1e-12, atol=1e-12)
        single = _best(lambda U=U: [rec.run(row[None]) for row in U])
        generic = _best(lambda U=U, Y=Y: _generic(A, B, C, D, U, Y))
        unrolled = _best(lambda U=U, Y=Y, kernel=kernel: kernel(A, B, C, D, U, Y))
        rows.append(f"| {b} | {single * 1e3:.2f} ms | {generic * 1e3:.2f} ms | "
                    f"{unrolled * 1e3:.2f} ms | {single / unrolled:.2f}× |")
    text = "\n".join([
        "# Several vectors per pass", "",
        f"Command: `python analysis/bench_batched.py`.  The flexible servo (4 states), "
        f"N = {N:,}; best of 7; the batched outputs equal the single passes to 1e-12.", "",
        *rows, ""])
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    return text


if __name__ == "__main__":
    print(main())
