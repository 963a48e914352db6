"""Invariant subspaces of A found by the slices: a slice's Krylov-Schur basis
reordered so that the eigenvalues of its disc come first (SchurBasis), and
the orthonormal basis of any subset of them (SchurBasis.subspace), which the
certificate (certificate.py) deflates.

In the scaled frame the slice works on T = (A - sigma)^-1 (translations
projected out); T V = V R with R real quasi-triangular (to the solver's
residual) makes range(V) invariant under A as well, with eigenvalues
lambda = sigma + 1 / theta for the theta on R's diagonal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla


def _schur_eigenvalues(T: np.ndarray) -> np.ndarray:
    """Eigenvalue at each diagonal position of a real quasi-triangular T."""
    n = T.shape[0]
    ev = np.diag(T).astype(complex)
    i = 0
    while i < n - 1:
        if T[i + 1, i] != 0.0:
            a, b, c, d = T[i, i], T[i, i + 1], T[i + 1, i], T[i + 1, i + 1]
            tr, det = 0.5 * (a + d), a * d - b * c
            disc = complex(tr * tr - det)
            r = np.sqrt(disc)
            ev[i], ev[i + 1] = tr + r, tr - r
            i += 2
        else:
            i += 1
    return ev


def _never_split(select: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The selection with both members of every 2 x 2 block of R chosen when one is."""
    select = select.astype(np.int32)
    i = 0
    while i < R.shape[0] - 1:
        if R[i + 1, i] != 0.0:
            if select[i] or select[i + 1]:
                select[i] = select[i + 1] = 1
            i += 2
        else:
            i += 1
    return select


def _reorder(R: np.ndarray, Z: np.ndarray, select: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """The real Schur form (R, Z) reordered with the selected positions first (LAPACK trsen)."""
    Rs, Zs, _, _, p, _, _, info = sla.lapack.dtrsen(_never_split(select, R), R, Z, job="N")
    if info != 0:
        raise np.linalg.LinAlgError(f"Schur reordering failed (trsen info {info})")
    return Rs, Zs, int(p)


@dataclass(frozen=True, eq=False)
class SchurBasis:
    """Orthonormal Schur vectors (n x p) of the eigenvalues `lam` of one
    slice's disc, with T V = V R (R: p x p real quasi-triangular, the
    theta = 1 / (lambda - sigma) on its diagonal in the order of lam)."""

    sigma: float
    vectors: np.ndarray
    R: np.ndarray
    lam: np.ndarray

    @classmethod
    def of_disc(cls, V: np.ndarray, H: np.ndarray, sigma: float, radius: float) -> SchurBasis:
        """From a Krylov-Schur basis V (n x m) and its Rayleigh quotient H
        (m x m): the invariant subspace of the eigenvalues within `radius` of sigma."""
        R, Z = sla.schur(H, output="real", check_finite=False)
        theta = _schur_eigenvalues(R)
        with np.errstate(divide="ignore"):
            lam = sigma + 1.0 / theta
        Rs, Zs, p = _reorder(R, Z, np.abs(lam - sigma) < radius)
        Rp = np.ascontiguousarray(Rs[:p, :p])
        return cls(float(sigma), V @ Zs[:, :p], Rp, sigma + 1.0 / _schur_eigenvalues(Rp))

    def subspace(self, index: np.ndarray) -> tuple[np.ndarray, int]:
        """Orthonormal basis of the invariant subspace of lam[index], and the
        number of eigenvalues it spans (more than len(index) when an index
        takes one member of a conjugate pair only: R's 2 x 2 blocks do not split)."""
        select = np.zeros(self.lam.size, bool)
        select[np.asarray(index, int)] = True
        if select.all():
            return self.vectors, int(self.lam.size)
        _, Zs, q = _reorder(self.R, np.eye(self.R.shape[0]), select)
        return self.vectors @ Zs[:, :q], q
