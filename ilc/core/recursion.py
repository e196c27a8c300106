"""The O(N) state recursions that every plant and operator pass runs on.

:class:`BlockedRecursion` applies a discrete LTI system to a long signal in
blocks of samples: inside a block a small dense Toeplitz product, between
blocks the state carry.  :func:`block_toeplitz` builds the lifted block
lower-triangular Toeplitz matrix from Markov parameters (the dense reference).
"""

from __future__ import annotations

import numpy as np

from ilc._validate import check_dense

__all__ = [
    "BlockedRecursion",
    "block_toeplitz",
]

_BLOCK = 64  # samples per block of the blocked state recursion



def block_toeplitz(markov: np.ndarray, shape) -> np.ndarray:
    """Dense block lower-triangular Toeplitz matrix of ``markov`` (N, ny, nu)."""
    N, ny, nu = markov.shape
    check_dense(shape)
    M = np.zeros((N, ny, N, nu))
    for k in range(N):  # k-th block sub-diagonal holds h_{r+k}
        idx = np.arange(N - k)
        M[idx + k, :, idx, :] = markov[k]
    return M.reshape(N * ny, N * nu)



class BlockedRecursion:
    """Run ``x(t+1) = A x + B u, y = C x + D u`` in O(N) with vectorised blocks.

    Inside a block of ``b`` samples ``Y_k = O x_k + T U_k`` and
    ``x_{k+1} = A^b x_k + W U_k``; only the state carry over the ``N/b`` blocks
    is sequential, everything else is one matrix product over all blocks.
    (Nesting the carry, itself an LTI recursion with ``A^b``, would cut the
    sequential steps further but costs accuracy for non-normal ``A``: powers
    ``A^{b j}`` lose digits that the step-by-step carry keeps.)
    """

    def __init__(self, A, B, C, D, block: int = _BLOCK):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.b = block
        n, nu, ny = A.shape[0], B.shape[1], C.shape[0]
        b = block
        # O = [C; CA; ...; CA^{b-1}]  (b*ny, n);   W = [A^{b-1}B, ..., AB, B]  (n, b*nu)
        O = np.empty((b, ny, n))
        P = np.eye(n)
        for i in range(b):
            O[i] = C @ P
            P = A @ P
        self.Ab = P
        self.O = O.reshape(b * ny, n)
        W = np.empty((n, b, nu))
        X = B
        for i in range(b - 1, -1, -1):
            W[:, i, :] = X
            X = A @ X
        self.W = W.reshape(n, b * nu)
        h = np.empty((b, ny, nu))
        h[0] = D
        X = B
        for j in range(1, b):
            h[j] = C @ X
            X = A @ X
        self.T = block_toeplitz(h, (b * ny, b * nu))

    def run(self, u: np.ndarray, x0=None, *, final_state: bool = False):
        """Outputs ``y(0..T-1)`` (ny, T) for inputs ``u`` (nu, T) from ``x0`` (default 0).

        With ``final_state=True`` it returns ``(y, x(T))``.
        """
        nu, T = u.shape
        ny, n, b = self.C.shape[0], self.A.shape[0], self.b
        K = -(-T // b)
        U = np.zeros((nu, K * b))
        U[:, :T] = u
        # blocks as columns: (b*nu, K), time-major inside each block
        Ub = U.reshape(nu, K, b).transpose(2, 0, 1).reshape(b * nu, K)
        V = self.W @ Ub  # (n, K): input contribution to the next block's state
        x = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
        dot, starts = self.Ab.dot, []
        for v in V.T:  # the only sequential part: K = T/b small steps
            starts.append(x)
            x = dot(x) + v
        X = np.array(starts).T.reshape(n, K)
        Yb = self.O @ X + self.T @ Ub  # (b*ny, K)
        Y = Yb.reshape(b, ny, K).transpose(1, 2, 0).reshape(ny, K * b)
        if not final_state:
            return Y[:, :T]
        if K:
            x = X[:, K - 1]
            for t in range((K - 1) * b, T):  # the last (partial) block, sample by sample
                x = self.A @ x + self.B @ u[:, t]
        return Y[:, :T], x
