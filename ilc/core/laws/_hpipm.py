"""HPIPM's OCP QP solver, called directly in the library that CasADi ships.

HPIPM (Frison & Diehl, 2020) solves the optimal-control QP

    min  Σ_k ½ [u_k; x_k]ᵀ [R_k S_k; S_kᵀ Q_k] [u_k; x_k] + r_kᵀ u_k + q_kᵀ x_k
    s.t. x_{k+1} = A_k x_k + B_k u_k,   lbu_k ≤ u_k ≤ ubu_k,   lg_k ≤ C_k x_k + D_k u_k ≤ ug_k

by an interior-point method whose Newton steps are Riccati recursions: O(N) time
and memory per iteration.  CasADi's ``conic("hpipm")`` front end derives the
stage blocks from a sparse matrix at a cost that grows with N² (40 s at
N = 10⁴ in ``analysis/bench_constrained.py``), so the stage blocks are given
here to the library's C interface (``ctypes``), stage by stage.  Missing
bounds are masked (HPIPM's ``*_mask``), not replaced by a large number.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os

import numpy as np

__all__ = ["HPIPM_STATUS", "HpipmOCP", "hpipm_available", "hpipm_library"]

#: HPIPM's return flags.
HPIPM_STATUS = {0: "solved", 1: "maximum number of iterations reached",
                2: "minimum step length reached", 3: "NaN in the computations",
                4: "inconsistent equality constraints"}

_MODES = {"speed_abs": 0, "speed": 1, "balance": 2, "robust": 3}
_P = ctypes.c_void_p
_I = ctypes.c_int
_SIZE = ctypes.c_size_t

#: (name, restype, argtypes) of every function used; all must be present.
_SIGNATURES = [
    ("d_ocp_qp_dim_strsize", _SIZE, []),
    ("d_ocp_qp_dim_memsize", _SIZE, [_I]),
    ("d_ocp_qp_dim_create", None, [_I, _P, _P]),
    *((f"d_ocp_qp_dim_set_{n}", None, [_I, _I, _P]) for n in ("nx", "nu", "nbx", "nbu", "ng")),
    ("d_ocp_qp_strsize", _SIZE, []),
    ("d_ocp_qp_memsize", _SIZE, [_P]),
    ("d_ocp_qp_create", None, [_P, _P, _P]),
    *((f"d_ocp_qp_set_{n}", None, [_I, _P, _P])
      for n in ("A", "B", "Q", "S", "R", "q", "r", "C", "D", "lbu", "ubu", "lg", "ug",
                "lbu_mask", "ubu_mask", "lg_mask", "ug_mask", "idxbu")),
    ("d_ocp_qp_sol_strsize", _SIZE, []),
    ("d_ocp_qp_sol_memsize", _SIZE, [_P]),
    ("d_ocp_qp_sol_create", None, [_P, _P, _P]),
    ("d_ocp_qp_sol_get_u", None, [_I, _P, _P]),
    ("d_ocp_qp_ipm_arg_strsize", _SIZE, []),
    ("d_ocp_qp_ipm_arg_memsize", _SIZE, [_P]),
    ("d_ocp_qp_ipm_arg_create", None, [_P, _P, _P]),
    ("d_ocp_qp_ipm_arg_set_default", None, [_I, _P]),
    *((f"d_ocp_qp_ipm_arg_set_{n}", None, [_P, _P])
      for n in ("iter_max", "tol_stat", "tol_eq", "tol_ineq", "tol_comp", "reg_prim")),
    ("d_ocp_qp_ipm_ws_strsize", _SIZE, []),
    ("d_ocp_qp_ipm_ws_memsize", _SIZE, [_P, _P]),
    ("d_ocp_qp_ipm_ws_create", None, [_P, _P, _P, _P]),
    ("d_ocp_qp_ipm_solve", None, [_P, _P, _P, _P]),
    *((f"d_ocp_qp_ipm_get_{n}", None, [_P, _P])
      for n in ("status", "iter", "max_res_stat", "max_res_eq", "max_res_ineq",
                "max_res_comp")),
]


@functools.cache
def hpipm_library():
    """The HPIPM library shipped with CasADi, its functions typed; ``None`` if absent."""
    try:
        import casadi
    except ImportError:  # pragma: no cover - casadi is a dependency
        return None
    folder = os.path.dirname(casadi.__file__)
    for pattern in ("libhpipm.so", "libhpipm.dylib", "libhpipm.dll", "hpipm.dll", "libhpipm.so.*"):
        for path in sorted(glob.glob(os.path.join(folder, pattern))):
            try:
                lib = ctypes.CDLL(path)
                for name, restype, argtypes in _SIGNATURES:
                    f = getattr(lib, name)
                    f.restype, f.argtypes = restype, argtypes
            except (OSError, AttributeError):
                continue
            return lib
    return None


class _Memory:
    """A zeroed, 64-byte aligned buffer (kept alive with the object that uses it)."""

    def __init__(self, size):
        self._buf = np.zeros(int(size) + 128, np.uint8)
        addr = self._buf.ctypes.data
        self.ptr = addr + (-addr) % 64


class _Stacked:
    """Per-stage blocks ``(K, rows, cols)`` in column-major order, addressed by stage."""

    def __init__(self, blocks):
        blocks = np.asarray(blocks, dtype=float)
        if blocks.ndim == 2:  # vectors
            blocks = blocks[:, :, None]
        self.rows, self.cols = blocks.shape[1], blocks.shape[2]
        self._data = np.ascontiguousarray(np.swapaxes(blocks, 1, 2))  # each block column-major
        self._base = self._data.ctypes.data
        self._step = self.rows * self.cols * 8
        self.stages = blocks.shape[0]

    def at(self, k):
        return self._base + k * self._step


class HpipmOCP:
    """One OCP QP in HPIPM: dimensions and matrices set once, vectors per solve.

    The stage blocks come stacked over the stages ``k = 0 .. K-1`` (stage ``K``
    is empty: no state, input or row), each stage using either the whole block
    or none of it (a dimension of the stage is 0 or the block's).

    Parameters
    ----------
    nx, nu, ng : sequence of int
        Per stage ``k = 0 .. K`` (``K + 1`` entries; ``nx[0]`` may be 0).
    A, B : numpy.ndarray
        ``(K, nX, nX)`` and ``(K, nX, nU)``: ``x_{k+1} = A_k x_k + B_k u_k``.
    Q, S, R, C, D : numpy.ndarray
        ``(K, nX, nX)``, ``(K, nU, nX)``, ``(K, nU, nU)``, ``(K, nG, nX)``, ``(K, nG, nU)``.
    mode : str
        HPIPM's preset (``"robust"``, ``"balance"``, ``"speed"``, ``"speed_abs"``).
    iter_max : int
        Interior-point iterations.
    tol : float
        Tolerance on the stationarity, equality, inequality and complementarity
        residuals (HPIPM's ``tol_*``).
    """

    def __init__(self, nx, nu, ng, A, B, Q, S, R, C, D, *, mode="robust", iter_max=100,
                 tol=1e-10):
        lib = hpipm_library()
        if lib is None:  # pragma: no cover - checked by the caller
            raise RuntimeError("HPIPM is not available in this CasADi installation")
        self._lib = lib
        K = len(nx) - 1
        self.K, self.nx, self.nu, self.ng = K, list(nx), list(nu), list(ng)
        blocks = {n: _Stacked(m) for n, m in zip("ABQSRCD", (A, B, Q, S, R, C, D),
                                                 strict=True)}
        nX, nU, nG = blocks["Q"].rows, blocks["R"].rows, blocks["C"].rows
        for k in range(K + 1):
            if nx[k] not in (0, nX) or nu[k] not in (0, nU) or ng[k] not in (0, nG):
                raise ValueError("HpipmOCP: a stage's dimensions must be 0 or the blocks'")
        self._dim_mem = _Memory(lib.d_ocp_qp_dim_strsize() + lib.d_ocp_qp_dim_memsize(K))
        dim = self._dim_mem.ptr
        lib.d_ocp_qp_dim_create(K, dim, dim + _align(lib.d_ocp_qp_dim_strsize()))
        for k in range(K + 1):
            lib.d_ocp_qp_dim_set_nx(k, int(nx[k]), dim)
            lib.d_ocp_qp_dim_set_nu(k, int(nu[k]), dim)
            lib.d_ocp_qp_dim_set_nbu(k, int(nu[k]), dim)
            lib.d_ocp_qp_dim_set_nbx(k, 0, dim)
            lib.d_ocp_qp_dim_set_ng(k, int(ng[k]), dim)
        self._dim = dim
        self._qp_mem, self._qp = self._create("d_ocp_qp", dim)
        self._sol_mem, self._sol = self._create("d_ocp_qp_sol", dim)
        self._arg_mem, self._arg = self._create("d_ocp_qp_ipm_arg", dim)
        lib.d_ocp_qp_ipm_arg_set_default(_MODES[mode], self._arg)
        self._set_arg("iter_max", ctypes.c_int(iter_max))
        for name in ("tol_stat", "tol_eq", "tol_ineq", "tol_comp"):
            self._set_arg(name, ctypes.c_double(tol))
        ws_size = lib.d_ocp_qp_ipm_ws_strsize() + lib.d_ocp_qp_ipm_ws_memsize(dim, self._arg)
        self._ws_mem = _Memory(ws_size)
        self._ws = self._ws_mem.ptr
        lib.d_ocp_qp_ipm_ws_create(dim, self._arg, self._ws,
                                   self._ws + _align(lib.d_ocp_qp_ipm_ws_strsize()))
        qp = self._qp
        idx = np.arange(nU, dtype=np.intc)
        setters = {n: getattr(lib, f"d_ocp_qp_set_{n}") for n in "ABQSRCD"}
        for k in range(K + 1):
            has = {"A": k < K and nx[k + 1] and nx[k], "B": k < K and nx[k + 1] and nu[k],
                   "Q": nx[k], "R": nu[k], "S": nu[k] and nx[k], "C": ng[k] and nx[k],
                   "D": ng[k] and nu[k]}
            for n, used in has.items():
                if used:
                    setters[n](k, blocks[n].at(k), qp)
            if nu[k]:
                lib.d_ocp_qp_set_idxbu(k, idx.ctypes.data, qp)

    def _create(self, kind, dim):
        lib = self._lib
        strsize = getattr(lib, f"{kind}_strsize")()
        memsize = getattr(lib, f"{kind}_memsize")(dim)
        mem = _Memory(strsize + memsize)
        getattr(lib, f"{kind}_create")(dim, mem.ptr, mem.ptr + _align(strsize))
        return mem, mem.ptr

    def _set_arg(self, name, value):
        getattr(self._lib, f"d_ocp_qp_ipm_arg_set_{name}")(ctypes.addressof(value), self._arg)

    def _vectors(self, names, arrays):
        """Set the stage vectors ``(K, n)`` (stage ``k`` from row ``k``) of each name."""
        lib, qp = self._lib, self._qp
        for name, arr in zip(names, arrays, strict=True):
            v = _Stacked(arr)
            dims = {"q": self.nx, "r": self.nu, "lbu": self.nu, "ubu": self.nu,
                    "lbu_mask": self.nu, "ubu_mask": self.nu}.get(name, self.ng)
            setter = getattr(lib, f"d_ocp_qp_set_{name}")
            for k in range(self.K + 1):
                if dims[k]:
                    setter(k, v.at(k), qp)

    def set_masks(self, lbu, ubu, lg, ug):
        """Which bounds exist (1.0) and which do not (0.0): ``(K, n)`` arrays; set once."""
        self._vectors(("lbu_mask", "ubu_mask", "lg_mask", "ug_mask"), (lbu, ubu, lg, ug))

    def solve(self, q, r, lbu, ubu, lg, ug):
        """Solve with the stage vectors: ``(K, n)`` arrays, stage ``k`` from row ``k``, finite.

        A masked bound's value is not used (give 0).

        Returns
        -------
        u : numpy.ndarray
            ``(K + 1, nu)``: the stage inputs (zero where a stage has none).
        info : dict
            ``status`` (HPIPM's flag), ``message``, ``iterations`` and the
            residuals ``res_stat``, ``res_eq``, ``res_ineq``, ``res_comp``.
        """
        lib = self._lib
        self._vectors(("q", "r", "lbu", "ubu", "lg", "ug"), (q, r, lbu, ubu, lg, ug))
        lib.d_ocp_qp_ipm_solve(self._qp, self._sol, self._arg, self._ws)
        status, it = ctypes.c_int(-1), ctypes.c_int(-1)
        lib.d_ocp_qp_ipm_get_status(self._ws, ctypes.addressof(status))
        lib.d_ocp_qp_ipm_get_iter(self._ws, ctypes.addressof(it))
        info = {"status": status.value, "iterations": it.value,
                "message": HPIPM_STATUS.get(status.value, f"return flag {status.value}")}
        for name in ("stat", "eq", "ineq", "comp"):
            v = ctypes.c_double(np.nan)
            getattr(lib, f"d_ocp_qp_ipm_get_max_res_{name}")(self._ws, ctypes.addressof(v))
            info[f"res_{name}"] = v.value
        nU = max(self.nu)
        out = np.zeros((self.K + 1, nU))
        get_u = lib.d_ocp_qp_sol_get_u
        base, step = out.ctypes.data, nU * 8
        for k in range(self.K + 1):
            if self.nu[k]:
                get_u(k, self._sol, base + k * step)
        return out, info


def _align(n):
    return int(n) + (-int(n)) % 64


@functools.cache
def hpipm_available() -> bool:
    """Whether the library loads and solves a problem whose answer is known.

    The functions are found by name, so a library whose arguments differ from the
    ones typed here would return wrong numbers without an error: a two-stage QP,
    ``min (u₀ − 1)² + x₁²`` with ``x₁ = 2 u₀`` (optimum ``u₀ = 0.2``) and, bounded by
    ``u₀ ≤ 0.1``, ``u₀ = 0.1``, is solved once, and the library is used only if both
    answers are right.
    """
    if hpipm_library() is None:
        return False
    z = np.zeros
    try:
        ocp = HpipmOCP([0, 1], [1, 0], [0, 0], A=z((1, 1, 1)), B=np.full((1, 1, 1), 2.0),
                       Q=np.array([z((1, 1)), 2 * np.ones((1, 1))]), S=z((1, 1, 1)),
                       R=2 * np.ones((1, 1, 1)), C=z((1, 0, 1)), D=z((1, 0, 1)))
        answers = []
        for hi, mask in ((0.0, 0.0), (0.1, 1.0)):
            ocp.set_masks(z((2, 1)), np.array([[mask], [0.0]]), z((2, 0)), z((2, 0)))
            u, info = ocp.solve(z((2, 1)), np.array([[-2.0], [0.0]]), z((2, 1)),
                                np.array([[hi], [0.0]]), z((2, 0)), z((2, 0)))
            answers.append(info["status"] == 0 and abs(u[0, 0] - (hi or 0.2)) < 1e-8)
    except (OSError, ValueError, ctypes.ArgumentError):  # pragma: no cover - a foreign build
        return False
    return all(answers)
