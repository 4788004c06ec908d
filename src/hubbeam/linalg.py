"""Small linear-algebra helpers shared by the model, the analyses and the runner."""

from __future__ import annotations

import numpy as np
import scipy.sparse


def quadratic_form(X: np.ndarray, A: np.ndarray) -> np.ndarray:
    """xᵀ A x for each row x of `X`.

    Parameters
    ----------
    X : ndarray, shape (..., n)
    A : ndarray, shape (n, n)

    Returns
    -------
    ndarray, shape (...)
    """
    X = np.asarray(X)
    # one BLAS product, then a row-wise dot: ~10× faster than a three-operand einsum
    return np.einsum("...i,...i->...", X @ A, X)


def as_operator(A: np.ndarray, *, max_density: float = 0.2, min_size: int = 64):
    """`A` as a scipy.sparse CSR array when products with it are cheaper that way, else `A` itself.

    Products ``X @ A`` of a stack of states X (m, n) with the model's matrices cost m n² dense;
    the FEM and meshless matrices are banded (a few percent nonzero at n ≥ 100), so the sparse
    product costs m · nnz. Small or dense matrices (assumed modes) stay dense.

    Parameters
    ----------
    A : ndarray, shape (n, k)

    Returns
    -------
    ndarray or scipy.sparse.csr_array, shape (n, k)
    """
    A = np.asarray(A)
    if min(A.shape) < min_size or np.count_nonzero(A) > max_density * A.size:
        return A
    return scipy.sparse.csr_array(A)
