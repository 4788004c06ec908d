"""Small linear-algebra helpers shared by the model, the analyses and the runner."""

from __future__ import annotations

import numpy as np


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
