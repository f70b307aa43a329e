"""Eigenvalues of a small symmetric matrix in numba, without LAPACK's driver.

The singularity measure of the compiled MJCF path (:func:`._compiled_dynamics.singularity`)
needs the eigenvalues of a Gram matrix of a few to ~20 rows, once per state. LAPACK's
``dsyevd`` through ``np.linalg.eigvalsh`` costs more in its wrapper (copies to Fortran
order, a workspace query, allocations) than in the arithmetic at that size. Here: Householder
reduction to tridiagonal form (``tred2`` without the eigenvectors) and the implicit QL
iteration with Wilkinson shifts (``tqli``), both in place on preallocated buffers
(Numerical Recipes, 3rd ed., 11.3-11.4; the same backward-stable algorithms as LAPACK's
``dsytrd`` / ``dsterf``: every eigenvalue within a few ``eps * ||A||`` of the exact one).
"""

from __future__ import annotations

import math

from ...kernels.numba_jit import jit

#: Deflation threshold of the QL iteration (machine epsilon) and its iteration limit per
#: eigenvalue (LAPACK's ``dsterf`` allows 30).
EPS = 2.220446049250313e-16
MAX_QL_ITER = 60


@jit()
def tridiagonalize(a, d, e):  # pragma: no cover - compiled
    """Reduce the symmetric a (k, k) (its lower triangle read, a destroyed) to the
    tridiagonal d (k,) (diagonal) and e (k,) (e[i]: the element (i, i - 1); e[0] = 0),
    by Householder reflections from the last row up."""
    n = a.shape[0]
    for i in range(n - 1, 0, -1):
        m = i - 1
        if m > 0:
            scale = 0.0
            for k in range(m + 1):
                scale += abs(a[i, k])
            if scale == 0.0:
                e[i] = a[i, m]
                continue
            h = 0.0
            inv = 1.0 / scale
            for k in range(m + 1):
                a[i, k] *= inv
                h += a[i, k] * a[i, k]
            f = a[i, m]
            g = -math.sqrt(h) if f >= 0.0 else math.sqrt(h)
            e[i] = scale * g
            h -= f * g
            a[i, m] = f - g
            f = 0.0
            inv_h = 1.0 / h
            for j in range(m + 1):
                g = 0.0
                for k in range(j + 1):
                    g += a[j, k] * a[i, k]
                for k in range(j + 1, m + 1):
                    g += a[k, j] * a[i, k]
                e[j] = g * inv_h
                f += e[j] * a[i, j]
            hh = f / (h + h)
            for j in range(m + 1):
                f = a[i, j]
                g = e[j] - hh * f
                e[j] = g
                for k in range(j + 1):
                    a[j, k] -= f * e[k] + g * a[i, k]
        else:
            e[i] = a[i, m]
    for i in range(n):
        d[i] = a[i, i]
    e[0] = 0.0


@jit()
def tridiagonal_eigenvalues(d, e):  # pragma: no cover - compiled
    """Eigenvalues of the symmetric tridiagonal (d, e) of :func:`tridiagonalize` into d
    (k,), unordered, by the implicit QL iteration with Wilkinson shifts; e destroyed.
    False if an eigenvalue did not converge in MAX_QL_ITER iterations."""
    n = d.shape[0]
    for i in range(1, n):
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    for lo in range(n):
        it = 0
        while True:
            m = lo
            while m < n - 1:
                if abs(e[m]) <= EPS * (abs(d[m]) + abs(d[m + 1])):
                    break
                m += 1
            if m == lo:
                break
            if it == MAX_QL_ITER:
                return False
            it += 1
            g = (d[lo + 1] - d[lo]) / (2.0 * e[lo])
            r = math.sqrt(g * g + 1.0)
            g = d[m] - d[lo] + e[lo] / (g + (r if g >= 0.0 else -r))
            s, c, p = 1.0, 1.0, 0.0
            i = m - 1
            underflow = False
            while i >= lo:
                f = s * e[i]
                b = c * e[i]
                r = math.sqrt(f * f + g * g)
                e[i + 1] = r
                if r == 0.0:  # recover from underflow: deflate here
                    d[i + 1] -= p
                    e[m] = 0.0
                    underflow = True
                    break
                inv = 1.0 / r
                s = f * inv
                c = g * inv
                g = d[i + 1] - p
                r = (d[i] - g) * s + 2.0 * c * b
                p = s * r
                d[i + 1] = g + p
                g = c * r - b
                i -= 1
            if underflow:
                continue
            d[lo] -= p
            e[lo] = g
            e[m] = 0.0
    return True


@jit()
def sort_ascending(d):  # pragma: no cover - compiled
    """Sort d (k,) in place, ascending (insertion sort: k is small)."""
    for i in range(1, d.shape[0]):
        x = d[i]
        j = i - 1
        while j >= 0 and d[j] > x:
            d[j + 1] = d[j]
            j -= 1
        d[j + 1] = x


@jit()
def symmetric_eigenvalues(a, d, e):  # pragma: no cover - compiled
    """Eigenvalues of the symmetric a (k, k) (lower triangle read, a destroyed) into d (k,),
    ascending; e (k,) is scratch. False if the QL iteration did not converge."""
    tridiagonalize(a, d, e)
    ok = tridiagonal_eigenvalues(d, e)
    sort_ascending(d)
    return ok
