"""The open-loop matrix of a stage whose axes are coupled by matrices (MIMO, in signal order)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from nestdesign.errors import AnalysisError

__all__ = ["coupled_open_loop"]


def coupled_open_loop(chains: Sequence[list], controllers: Sequence[NDArray], stage: str) -> NDArray:
    """``L = P_k ... P_1 C`` of a coupled stage as an ``(n_f, n, n)`` matrix.

    Scalar blocks between matrices act per axis (a diagonal segment); each matrix block couples
    the axes; the controllers are diagonal and come first in signal order.

    Parameters
    ----------
    chains : sequence of list
        Per axis (in matrix-index order), the plant chain in signal order: complex arrays on the
        grid for scalar blocks, ``("matrix", M)`` for (merged) matrix blocks; every axis has the
        same matrices.
    controllers : sequence of ndarray
        Per axis, the controller response on the grid (hold and delay included).
    stage : str
        The stage's loop name (``dws``, ``aocs``), for messages.

    Returns
    -------
    ndarray of complex, shape (n_f, n, n)

    Raises
    ------
    AnalysisError
        A matrix whose size is not the number of axes.
    """
    n = len(controllers)
    nf = np.asarray(controllers[0]).size
    L = np.zeros((nf, n, n), complex)  # the controllers (diagonal)
    for k, c in enumerate(controllers):
        L[:, k, k] = c
    # walk the chains segment by segment: scalar blocks between matrices are diagonal
    seg = [np.ones(nf, complex) for _ in range(n)]
    pos = [0] * n

    def flush() -> None:
        nonlocal L
        D = np.zeros((nf, n, n), complex)
        for k in range(n):
            D[:, k, k] = seg[k]
            seg[k] = np.ones(nf, complex)
        L = D @ L

    while True:
        done = True
        for k in range(n):
            while pos[k] < len(chains[k]) and not isinstance(chains[k][pos[k]], tuple):
                seg[k] = seg[k] * chains[k][pos[k]]
                pos[k] += 1
            if pos[k] < len(chains[k]):
                done = False
        flush()
        if done:
            break
        M = chains[0][pos[0]][1]
        if M.shape != (n, n):
            raise AnalysisError(f"a matrix of stage {stage!r} is {M.shape}; the stage has {n} axes")
        L = M[None, :, :] @ L
        pos = [p + 1 for p in pos]
    return L
