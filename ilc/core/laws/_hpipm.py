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

__all__ = ["HPIPM_STATUS", "HpipmOCP", "hpipm_library"]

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


def _f(a):
    """A contiguous column-major float64 copy and its address."""
    a = np.asfortranarray(a, dtype=float)
    return a, a.ctypes.data


class HpipmOCP:
    """One OCP QP in HPIPM: dimensions and matrices set once, vectors per solve.

    Parameters
    ----------
    nx, nu, ng : sequence of int
        Per stage ``k = 0 .. K`` (``K + 1`` entries; ``nx[0]`` may be 0).
    A, B : sequence of numpy.ndarray
        ``A[k]`` ``(nx[k+1], nx[k])``, ``B[k]`` ``(nx[k+1], nu[k])``, ``k < K``.
    Q, S, R, C, D : sequence of numpy.ndarray
        Per stage: ``(nx, nx)``, ``(nu, nx)``, ``(nu, nu)``, ``(ng, nx)``, ``(ng, nu)``.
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
        for k in range(K + 1):
            if k < K:
                if nx[k + 1] and nx[k]:
                    lib.d_ocp_qp_set_A(k, _f(A[k])[1], qp)
                if nx[k + 1] and nu[k]:
                    lib.d_ocp_qp_set_B(k, _f(B[k])[1], qp)
            if nx[k]:
                lib.d_ocp_qp_set_Q(k, _f(Q[k])[1], qp)
            if nu[k]:
                lib.d_ocp_qp_set_R(k, _f(R[k])[1], qp)
                lib.d_ocp_qp_set_idxbu(k, np.arange(nu[k], dtype=np.intc).ctypes.data, qp)
                if nx[k]:
                    lib.d_ocp_qp_set_S(k, _f(S[k])[1], qp)
            if ng[k]:
                if nx[k]:
                    lib.d_ocp_qp_set_C(k, _f(C[k])[1], qp)
                if nu[k]:
                    lib.d_ocp_qp_set_D(k, _f(D[k])[1], qp)

    def _create(self, kind, dim):
        lib = self._lib
        strsize = getattr(lib, f"{kind}_strsize")()
        memsize = getattr(lib, f"{kind}_memsize")(dim)
        mem = _Memory(strsize + memsize)
        getattr(lib, f"{kind}_create")(dim, mem.ptr, mem.ptr + _align(strsize))
        return mem, mem.ptr

    def _set_arg(self, name, value):
        getattr(self._lib, f"d_ocp_qp_ipm_arg_set_{name}")(ctypes.addressof(value), self._arg)

    def set_masks(self, lbu, ubu, lg, ug):
        """Which bounds exist (1.0) and which do not (0.0), per stage; set once."""
        lib, qp = self._lib, self._qp
        for k in range(self.K + 1):
            if self.nu[k]:
                lib.d_ocp_qp_set_lbu_mask(k, _f(lbu[k])[1], qp)
                lib.d_ocp_qp_set_ubu_mask(k, _f(ubu[k])[1], qp)
            if self.ng[k]:
                lib.d_ocp_qp_set_lg_mask(k, _f(lg[k])[1], qp)
                lib.d_ocp_qp_set_ug_mask(k, _f(ug[k])[1], qp)

    def solve(self, q, r, lbu, ubu, lg, ug):
        """Solve with the stage vectors given per stage (contiguous float64, finite).

        A masked bound's value is not used (give 0).

        Returns
        -------
        u : numpy.ndarray
            ``(K + 1, nu)``: the stage inputs (zero where a stage has none).
        info : dict
            ``status`` (HPIPM's flag), ``message``, ``iterations`` and the
            residuals ``res_stat``, ``res_eq``, ``res_ineq``, ``res_comp``.
        """
        lib, qp = self._lib, self._qp
        set_q, set_r = lib.d_ocp_qp_set_q, lib.d_ocp_qp_set_r
        set_lbu, set_ubu = lib.d_ocp_qp_set_lbu, lib.d_ocp_qp_set_ubu
        set_lg, set_ug = lib.d_ocp_qp_set_lg, lib.d_ocp_qp_set_ug
        for k in range(self.K + 1):
            if self.nx[k]:
                set_q(k, _ptr(q[k]), qp)
            if self.nu[k]:
                set_r(k, _ptr(r[k]), qp)
                set_lbu(k, _ptr(lbu[k]), qp)
                set_ubu(k, _ptr(ubu[k]), qp)
            if self.ng[k]:
                set_lg(k, _ptr(lg[k]), qp)
                set_ug(k, _ptr(ug[k]), qp)
        lib.d_ocp_qp_ipm_solve(qp, self._sol, self._arg, self._ws)
        status, it = ctypes.c_int(-1), ctypes.c_int(-1)
        lib.d_ocp_qp_ipm_get_status(self._ws, ctypes.addressof(status))
        lib.d_ocp_qp_ipm_get_iter(self._ws, ctypes.addressof(it))
        info = {"status": status.value, "iterations": it.value,
                "message": HPIPM_STATUS.get(status.value, f"return flag {status.value}")}
        for name in ("stat", "eq", "ineq", "comp"):
            v = ctypes.c_double(np.nan)
            getattr(lib, f"d_ocp_qp_ipm_get_max_res_{name}")(self._ws, ctypes.addressof(v))
            info[f"res_{name}"] = v.value
        nu = self.nu[0]
        out = np.zeros((self.K + 1, nu))
        get_u = lib.d_ocp_qp_sol_get_u
        base, step = out.ctypes.data, nu * 8
        for k in range(self.K + 1):
            if self.nu[k]:
                if self.nu[k] != nu:  # pragma: no cover - the stage QP has one input size
                    raise ValueError("HpipmOCP.solve: the stages must have one input size")
                get_u(k, self._sol, base + k * step)
        return out, info


def _ptr(v):
    if not (v.flags.c_contiguous and v.dtype == np.float64):
        raise ValueError("HpipmOCP: stage vectors must be contiguous float64 arrays")
    return v.ctypes.data


def _align(n):
    return int(n) + (-int(n)) % 64
