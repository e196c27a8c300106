"""Benchmark: the designs of the O(N) state recursion, side by side, and their accuracy.

Every plant and operator pass of ``ilc`` runs an LTI state recursion
``x(t+1) = A x + B u, y = C x + D u`` over a trial.  This script times, on the
same input and in the same run:

* ``ilc``'s pass (``G.apply``): a compiled sample-by-sample loop (numba),
  unrolled for small systems;
* a generic compiled loop (numba, the loop a C programmer would write) — the
  *compiled reference loop*;
* the numpy fallback of ``ilc`` without numba (blocks of 64 samples);
* a scipy-only design: real Schur form ``A = Z S Zᵀ``, one ``scipy.signal.lfilter``
  per 1 × 1 or 2 × 2 diagonal block of ``S`` (bottom up), the coupling terms added
  as inputs of the blocks above;
* ``scipy.signal.lfilter`` on the transfer function (SISO only) — fast, but its
  polynomial coefficients lose digits;

on the flexible servo (SISO, 4 states, N = 10⁶) and a 4 × 4 plant (8 states,
N = 10⁵), and the accuracy of each against the dense lifted matrix on a
non-normal ``A`` (SISO and 4 × 4).

Run ``python analysis/bench_recursion.py`` (it prints the table); ``analysis/benchmarks.py``
calls :func:`main` and puts the table and the ratios into ``analysis/results/benchmarks.md``.
"""

from __future__ import annotations

import sys
import time

import control as ct
import numpy as np
import scipy.linalg as sla
import scipy.signal as sig

import ilc
from ilc.core.recursion import BlockedRecursion, _lti_loop
from ilc.reporting.examples import flexible_servo

__all__ = ["main", "reference_loop", "schur_lfilter"]


def _reference_kernel():
    import numba

    # the generic loop over rows and columns (also ilc's compiled loop for large systems)
    return numba.njit(cache=True)(_lti_loop)


_REFERENCE = []


def reference_loop(A, B, C, D, u):
    """The compiled reference loop: a generic numba state recursion from a zero state."""
    if not _REFERENCE:
        _REFERENCE.append(_reference_kernel())
    A, B, C, D, u = (np.ascontiguousarray(m, dtype=float) for m in (A, B, C, D, u))
    y, xf = np.empty((C.shape[0], u.shape[1])), np.empty(A.shape[0])
    _REFERENCE[0](A, B, C, D, u, np.zeros(A.shape[0]), y, xf, False)
    return y


def schur_lfilter(A, B, C, D, u):
    """The scipy-only design: real Schur form, ``lfilter`` per diagonal block, bottom up."""
    S, Z = sla.schur(A, output="real")
    Bz, Cz = Z.T @ B, C @ Z
    n, N = A.shape[0], u.shape[1]
    z = np.zeros((n, N))
    i1 = n
    while i1 > 0:
        i0 = i1 - 2 if i1 >= 2 and S[i1 - 1, i1 - 2] != 0 else i1 - 1
        w = Bz[i0:i1] @ u + S[i0:i1, i1:] @ z[i1:]  # z_{t+1} = S_bb z_t + w_t
        if i1 - i0 == 1:
            z[i0] = sig.lfilter([0.0, 1.0], [1.0, -S[i0, i0]], w[0])
        else:
            (a, b), (c, d) = S[i0:i1, i0:i1]
            den = [1.0, -(a + d), a * d - b * c]  # det(qI - S_bb); adj(qI - S_bb) below
            z[i0] = sig.lfilter([0, 1, -d], den, w[0]) + sig.lfilter([0, 0, b], den, w[1])
            z[i0 + 1] = sig.lfilter([0, 0, c], den, w[0]) + sig.lfilter([0, 1, -a], den, w[1])
        i1 = i0
    return Cz @ z + D @ u


def _interleaved(fns: dict, repeats: int) -> dict:
    """Best time and last result of each function, timed in turn (round robin), so that
    every design sees the same conditions of a shared machine."""
    best = dict.fromkeys(fns, (np.inf, None))
    for _ in range(max(1, repeats)):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            out = fn()
            t = time.perf_counter() - t0
            best[k] = (min(best[k][0], t), out)
    return best


def _mimo_plant(rng, n=8, m=4, dt=1e-3):
    poles = np.exp(dt * np.concatenate([-rng.uniform(5, 50, n // 2) + 1j * rng.uniform(20, 200,
                                                                                  n // 2)]))
    A = sla.block_diag(*[np.array([[p.real, p.imag], [-p.imag, p.real]]) for p in poles])
    V = np.eye(n) + 0.3 * rng.normal(size=(n, n))
    A = V @ A @ np.linalg.inv(V)
    return ct.ss(A, rng.normal(size=(n, m)) * dt, rng.normal(size=(m, n)), np.zeros((m, m)), dt)


def _non_normal(m, n=6, spread=30.0):
    """A stable, strongly non-normal ``A`` (upper triangular, large off-diagonal) with m I/O."""
    rng = np.random.default_rng(3)
    A = np.diag(np.linspace(0.5, 0.95, n)) + np.triu(spread * rng.uniform(0.5, 1, (n, n)), 1)
    return A, rng.normal(size=(n, m)), rng.normal(size=(m, n)), np.zeros((m, m))


def _designs(A, B, C, D, siso):
    rec = BlockedRecursion(A, B, C, D)
    out = {"ilc (compiled, unrolled)": lambda u: rec.run_compiled(u),
           "compiled reference loop": lambda u: reference_loop(A, B, C, D, u),
           "ilc numpy fallback (blocks of 64)": lambda u: rec.run_blocked(u),
           "scipy: Schur + lfilter per block": lambda u: schur_lfilter(A, B, C, D, u)}
    if siso:
        num, den = sig.ss2tf(A, B, C, D)
        out["scipy: lfilter on the transfer function"] = lambda u: sig.lfilter(num[0], den,
                                                                               u[0])[None]
    return out


def main(repeats: int = 5, N_siso: int = 10**6, N_mimo: int = 10**5) -> dict:
    """Time the designs and check their accuracy; returns the rows and the two target ratios."""
    rng = np.random.default_rng(0)
    servo = flexible_servo(1e-3)
    mimo = _mimo_plant(rng)
    rows = {}
    ratio_rows = []
    for label, plant, N in (("SISO servo", servo, N_siso), ("4 × 4", mimo, N_mimo)):
        m = plant.ninputs
        A, B, C, D = (np.asarray(x, dtype=float) for x in (plant.A, plant.B, plant.C, plant.D))
        u = rng.standard_normal((m, N))
        designs = _designs(A, B, C, D, m == 1)
        for fn in designs.values():
            fn(u[:, :50])  # compile outside the timings
        G = ilc.LiftedSystem(ct.ss(A, B, C, D, 1e-3), N, delay=0)
        G.apply(u)
        y = np.atleast_2d(G.apply(u))
        times = _interleaved({"G.apply": lambda G=G, u=u: G.apply(u),
                              **{name: lambda fn=fn, u=u: fn(u) for name, fn in designs.items()}},
                             4 * repeats)
        t_apply = times.pop("G.apply")[0]
        for name, (t, out) in times.items():
            err = float(np.abs(out - y).max() / np.abs(y).max())
            rows.setdefault(name, {})[label] = {"time": t, "agreement": err}
        rows.setdefault("ilc G.apply (validation included)", {})[label] = {"time": t_apply,
                                                                          "agreement": 0.0}
        if m == 1:
            t_l = times["scipy: lfilter on the transfer function"][0]
            ratio_rows.append({
                "what": f"G.apply, N = {N:,} SISO servo, against scipy.signal.lfilter",
                "fast": t_apply, "baseline": t_l, "ratio": t_apply / t_l, "op": "≤",
                "target": 2, "agreement": rows["ilc numpy fallback (blocks of 64)"][label][
                    "agreement"],
                "note": "compiled state recursion vs lfilter on the same transfer function; "
                        "agreement with the numpy blocked path"})
        else:
            t_r = times["compiled reference loop"][0]
            ratio_rows.append({
                "what": f"G.apply, N = {N:,} 4 × 4 MIMO (8 states), against a compiled loop",
                "fast": t_apply, "baseline": t_r, "ratio": t_apply / t_r, "op": "≤",
                "target": 2, "agreement": rows["compiled reference loop"][label]["agreement"],
                "note": "compiled state recursion vs a generic numba loop"})
    accuracy = {}
    for label, m in (("SISO", 1), ("4 × 4", 4)):
        A, B, C, D = _non_normal(m)
        Nn = 400
        G = ilc.LiftedSystem(ct.ss(A, B, C, D, 1.0), Nn, delay=0)
        u = np.random.default_rng(1).standard_normal((m, Nn))
        dense = (G.matrix @ ilc.lift(u)).reshape(Nn, m).T
        for name, fn in _designs(A, B, C, D, m == 1).items():
            accuracy.setdefault(name, {})[label] = float(np.abs(fn(u) - dense).max()
                                                         / np.abs(dense).max())
    kappa = float(np.linalg.cond(np.linalg.eig(_non_normal(1)[0])[1]))
    return {"rows": rows, "ratios": ratio_rows, "accuracy": accuracy, "N_siso": N_siso,
            "N_mimo": N_mimo, "eigvec_condition": kappa}


def table(res: dict) -> str:
    """The designs as a markdown table (times and relative deviation from the dense matrix)."""
    labels = ("SISO servo", "4 × 4")
    lines = [f"| design | SISO servo, N = {res['N_siso']:,} | 4 × 4, N = {res['N_mimo']:,} | "
             f"non-normal SISO vs dense | non-normal 4 × 4 vs dense |",
             "|---|---|---|---|---|"]
    for name, per in res["rows"].items():
        cells = [f"{per[lb]['time'] * 1e3:.1f} ms" if lb in per else "—" for lb in labels]
        acc = res["accuracy"].get(name, {})
        cells += [f"{acc[lb]:.1e}" if lb in acc else "—" for lb in ("SISO", "4 × 4")]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    r = main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
    print(table(r))
    for row in r["ratios"]:
        print(f"{row['what']}: {row['ratio']:.2f}× (target {row['op']} {row['target']}×)")
