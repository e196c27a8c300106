"""Benchmark: the banded sparse QP of ``ConstrainedNormOptimal`` against the dense Toeplitz QP.

Run ``python analysis/bench_constrained.py [N ...]`` (default N = 1000 4000 10000;
``--limit SECONDS`` caps each case's time, default 300, and ``--memory MIB`` its
peak memory, default 6000).  Each case — one
constrained update (input, rate and output bounds, several of them active) from
building the QP to its solution by OSQP — runs in its own process, so its peak
resident memory (``VmHWM``, minus the process's memory before the QP is built)
is its own.  The sparse QP has the model's states as variables (banded, O(N)
nonzeros); the dense baseline has the inputs alone, with the Hessian
``ĜᵀWĜ + R`` and the output rows ``Ĝ`` as dense ``N × N`` blocks.  A dense case
that passes a limit is stopped: its time and memory are then lower bounds
(``>``), and so are the ratios.  When both finish, the two solutions are compared.
Results go to ``analysis/results/bench_constrained.md`` and ``.json``; the
ratios are what to compare across machines.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).parent / "results"
PLANT = ([[0.9, 0.2], [0.0, 0.7]], [[0.0], [1.0]], [[1.0, 0.0]], 0.0, 0.05)


def _peak_kib(pid="self") -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    return 0  # pragma: no cover


def _rss_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0  # pragma: no cover


def case(formulation: str, N: int, out: str) -> None:
    """One constrained update, in this process; writes its time, memory and solution."""
    import control as ct

    import ilc
    from ilc.core.laws.constrained import _ConstrainedBound

    G = ilc.LiftedSystem(ct.ss(*PLANT), N)
    r = 0.9 * ilc.smooth_step(N, PLANT[-1], fraction=0.05)
    law = ilc.ConstrainedNormOptimal(G, change_weight=1e-4, input_bounds=(-0.05, 0.14),
                                     rate_bounds=(-0.02, 0.02), output_bounds=(None, 0.85))
    u, e = np.zeros((1, N)), r[None].copy()
    base = _rss_kib()
    t0 = time.perf_counter()
    bound = _ConstrainedBound(law, G, condensed=formulation == "dense")
    bound.set_reference(r[None])
    t1 = time.perf_counter()
    u1 = bound.update(u, e)
    t2 = time.perf_counter()
    np.save(out, u1)
    print(json.dumps({"build": t1 - t0, "solve": t2 - t1, "time": t2 - t0,
                      "memory_mib": (_peak_kib() - base) / 1024, "variables": bound.nw,
                      "nonzeros": int(bound.H.nnz + bound.Acon.nnz),
                      "status": bound._solver.stats()["return_status"]}))


def run(formulation: str, N: int, limit: float, tmp: Path, memory: float = 6000.0) -> dict:
    out = tmp / f"{formulation}_{N}.npy"
    proc = subprocess.Popen([sys.executable, __file__, "--case", formulation, str(N), str(out)],
                            stdout=subprocess.PIPE, text=True)
    t0 = time.perf_counter()
    peak = 0
    while proc.poll() is None:
        with contextlib.suppress(FileNotFoundError, ProcessLookupError):
            peak = max(peak, _peak_kib(proc.pid))
        elapsed = time.perf_counter() - t0
        if elapsed > limit or peak / 1024 > memory:
            proc.kill()
            proc.wait()
            return {"time": elapsed, "finished": False, "memory_mib": peak / 1024}
        time.sleep(0.05)
    res = json.loads(proc.stdout.read().strip().splitlines()[-1])
    res["finished"] = True
    res["u"] = np.load(out)
    return res


def main(sizes=(1000, 4000, 10_000), limit: float = 300.0, memory: float = 6000.0) -> list[dict]:
    tmp = RESULTS / "tmp_bench_constrained"
    tmp.mkdir(parents=True, exist_ok=True)
    rows = []
    for N in sizes:
        sparse = run("sparse", N, limit, tmp, memory)
        dense = run("dense", N, limit, tmp, memory)
        row = {"N": N, "sparse_time": sparse["time"], "sparse_memory_mib": sparse["memory_mib"],
               "sparse_nonzeros": sparse.get("nonzeros"), "dense_time": dense["time"],
               "dense_memory_mib": dense["memory_mib"], "dense_finished": dense["finished"],
               "time_ratio": dense["time"] / sparse["time"],
               "memory_ratio": dense["memory_mib"] / max(sparse["memory_mib"], 1e-3),
               "status": sparse.get("status")}
        if dense["finished"]:
            row["max_difference"] = float(np.abs(dense["u"] - sparse["u"]).max())
            row["dense_nonzeros"] = dense["nonzeros"]
        rows.append(row)
        mark = "" if dense["finished"] else ">"
        print(f"N = {N}: sparse {sparse['time']:.2f} s, {sparse['memory_mib']:.0f} MiB; dense "
              f"{mark}{dense['time']:.1f} s, {mark}{dense['memory_mib']:.0f} MiB; ratios "
              f"time {mark}{row['time_ratio']:.0f}x, memory {mark}{row['memory_ratio']:.0f}x",
              flush=True)
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    write(rows, limit, memory)
    return rows


def write(rows, limit, memory):
    machine = platform.processor() or platform.machine()
    lines = [
        "# Constrained norm-optimal update: banded sparse QP vs dense Toeplitz QP",
        "",
        f"`python analysis/bench_constrained.py` on {machine}, {os.cpu_count()} CPUs, python "
        f"{platform.python_version()}; OSQP (then the qrqp active-set refinement) through "
        "CasADi, one update (QP build + solve) with input, rate and output bounds, each case "
        "in its own process.  Memory is the peak "
        "resident memory of the case above its memory before the QP was built.  `>`: the dense "
        f"case was stopped at the {limit:g} s or {memory:g} MiB limit (lower bounds).",
        "",
        "| N | sparse time (s) | sparse memory (MiB) | dense time (s) | dense memory (MiB) "
        "| time ratio | memory ratio | max difference |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mark = "" if r["dense_finished"] else ">"
        diff = f"{r['max_difference']:.1e}" if "max_difference" in r else "—"
        lines.append(
            f"| {r['N']} | {r['sparse_time']:.2f} | {r['sparse_memory_mib']:.0f} | "
            f"{mark}{r['dense_time']:.1f} | {mark}{r['dense_memory_mib']:.0f} | "
            f"{mark}{r['time_ratio']:.0f} | {mark}{r['memory_ratio']:.0f} | {diff} |")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_constrained.md").write_text("\n".join(lines) + "\n")
    (RESULTS / "bench_constrained.json").write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["--case"]:
        case(args[1], int(args[2]), args[3])
    else:
        opts = {"--limit": 300.0, "--memory": 6000.0}
        for flag in opts:
            if flag in args:
                i = args.index(flag)
                opts[flag] = float(args[i + 1])
                del args[i: i + 2]
        main(tuple(int(a) for a in args) or (1000, 4000, 10_000), opts["--limit"],
             opts["--memory"])
