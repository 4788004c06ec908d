"""The compiled (numba) generalized-α/Newton loop of the exact model under prescribed motion.

`PrescribedExactProblem` iterates in Python on dense matrices (~150 µs per Newton iteration for
16 elements, most of it call overhead). This loop does the same iterations compiled: the
element sweep of `ancf_kernel`, the residual

    R = M (q̈ − θ̇² q) + MJ (2θ̇ q̇ + θ̈ q) + θ̈ j₀ − θ̇² m₀ + f_int(q)

and the Newton matrix (1 − c_q θ̇²) M + (2 c_v θ̇ + c_q θ̈) MJ + c_q K_t(q) assembled directly
into band storage (the coordinates in the order of the problem's `MatrixStructure`, where
M, MJ and the element couplings form a narrow band), its banded LU from `affine_kernel`, and
the scheme's predictor, Newton test and correction from `newton_kernel`.
"""

from __future__ import annotations

import numba
import numpy as np

from ..integrators.affine_kernel import band_lu, band_product, band_solve_into
from ..integrators.newton_kernel import (NOT_CONVERGED, OK, SINGULAR, count_step, correct_and_save, newton_update,
                                         start_step)
from .ancf_kernel import element_forces

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def prescribed_exact_steps(k0, k1, N, stride, Z, P, corr, D, Tb, S_band, m0, j0, elem, Ba, Bb, ES_wa, EI_wb,
                           kl, ku, group, n_groups, rtol, atol, max_iter, near, out, row, perm, counts):
    """Steps k0 … k1 − 1 of generalized-α with Newton iterations for `PrescribedExactProblem`.

    Parameters
    ----------
    k0, k1, N, stride, Z, P, corr
        As in `hubbeam.analyses.torque_kernel.torque_steps`; Z (4, n) holds q in the working order.
    D : ndarray, shape (N + 1, 2)
        θ̇, θ̈ at t_k.
    Tb : ndarray, shape (2, n, kl + ku + 1)
        M and MJ in band storage for products.
    S_band : ndarray, shape (2, n, 2 kl + ku + 1)
        M and MJ in `band_lu` storage.
    m0, j0 : ndarray, shape (n,)
    elem : ndarray of int, shape (n_elements, 8)
        Working index of each element coordinate, −1 where it is clamped.
    Ba, Bb, ES_wa, EI_wb
        The cable's point operators and weighted rigidities (`ancf_kernel.element_forces`).
    kl, ku : int
        Band of M, MJ and K_t in the working order.
    group, n_groups, rtol, atol, max_iter, near, out, row, perm, counts
        As in `torque_steps`.

    Returns
    -------
    k, row, status
    """
    n = Z.shape[1]
    c_q, c_v = corr[0], corr[1]
    kv = kl + ku
    n_el = elem.shape[0]
    Zs = np.empty((3, n))
    x, dx, acc_n = np.empty(n), np.empty(n), np.empty(n)
    q, v, R = np.empty(n), np.empty(n), np.empty(n)
    Ue = np.empty((n_el, 8))
    bp = np.zeros(kv + n + kl)
    lu = np.empty((n, S_band.shape[2]))
    piv = np.empty(n, dtype=np.int32)
    scale = np.empty(n_groups)
    tmp = np.empty(n)
    for k in range(k0, k1):
        thd, thdd = D[k, 0], D[k, 1]
        start_step(P, Z, Zs, x, acc_n)
        prev = np.inf
        status = NOT_CONVERGED
        it = 0
        while it < max_iter:
            it += 1
            for i in range(n):
                q[i] = Zs[0, i] + c_q * x[i]
                v[i] = Zs[1, i] + c_v * x[i]
            for e in range(n_el):
                for a in range(8):
                    g = elem[e, a]
                    Ue[e, a] = q[g] if g >= 0 else 0.0
            fe, Ke = element_forces(Ue, Ba, Bb, ES_wa, EI_wb, True)
            # R = M (q̈ − θ̇² q) + MJ (2θ̇ q̇ + θ̈ q) + θ̈ j₀ − θ̇² m₀ + f_int(q)
            for i in range(n):
                R[i] = thdd * j0[i] - thd * thd * m0[i]
                tmp[i] = x[i] - thd * thd * q[i]
            band_product(Tb, 0, kl, ku, tmp, 1.0, R)
            for i in range(n):
                tmp[i] = 2.0 * thd * v[i] + thdd * q[i]
            band_product(Tb, 1, kl, ku, tmp, 1.0, R)
            # Newton matrix (1 − c_q θ̇²) M + (2 c_v θ̇ + c_q θ̈) MJ + c_q K_t, into band storage
            sm, sj = 1.0 - c_q * thd * thd, 2.0 * c_v * thd + c_q * thdd
            for j in range(n):
                for i in range(S_band.shape[2]):
                    lu[j, i] = sm * S_band[0, j, i] + sj * S_band[1, j, i]
            for e in range(n_el):
                for a in range(8):
                    ia = elem[e, a]
                    if ia < 0:
                        continue
                    R[ia] += fe[e, a]
                    for b in range(8):
                        jb = elem[e, b]
                        if jb >= 0:
                            lu[jb, kv + ia - jb] += c_q * Ke[e, a, b]
            if band_lu(lu, kl, ku, piv) != 0:
                status = SINGULAR
                break
            band_solve_into(lu, kl, ku, piv, R, bp, dx)
            status, err = newton_update(dx, x, acc_n, group, scale, rtol, atol, prev, it)
            if status != NOT_CONVERGED:
                break
            prev = err
        count_step(counts, it, near)
        if status != OK:
            return k, row, status
        row = correct_and_save(Z, Zs, corr, x, k, N, stride, out, row, perm)
    return k1, row, OK
