"""Eigenphysics projection (paper Sec. IV-3, equations 1 and 2), pure numpy.

Torques are stored time-major here: ``tau`` is (T x M) (T samples, M DOFs), so the paper's
M x M covariance ``(tau - mu)(tau - mu)^T`` (M x T convention; eq. 1 as printed is T x T) is
``D^T D / T`` with ``D = tau - mu``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SPLITS = ("gap", "log_gap", "count", "energy")


@dataclass
class EigenBasis:
    """Result of the eigen-analysis: ``mu`` (M,), ``eigvals`` (M, descending), ``eigvecs``
    (M x M, columns), ``keep`` = P (size of the mostly-actuated set) and how it was chosen."""

    mu: np.ndarray
    eigvals: np.ndarray
    eigvecs: np.ndarray
    keep: int
    rule: str

    @property
    def U(self) -> np.ndarray:
        """P x M: the mostly-actuated eigenvectors as rows."""
        return self.eigvecs[:, :self.keep].T

    @property
    def projector(self) -> np.ndarray:
        """M x M projector U^T U onto the mostly-actuated subspace."""
        U = self.U
        return U.T @ U


def choose_split(eigvals, split: str = "gap", count: int | None = None,
                 energy: float | None = None) -> int:
    """Number P of eigenvalues (descending) kept in the mostly-actuated set.

    ``gap``: at the largest gap between consecutive eigenvalues on a linear scale (default; zero
    eigenvalues of static DOFs do not attract the split). ``log_gap``: largest ratio, ignoring
    eigenvalues below 1e-12 x the largest (they are numerically zero). ``count``: ``count``.
    ``energy``: smallest P whose eigenvalues sum to >= ``energy`` of the total.
    """
    lam = np.clip(np.asarray(eigvals, dtype=float), 0.0, None)
    m = len(lam)
    if m == 0 or lam[0] <= 0:
        return 0
    if split == "count":
        if count is None or not 0 <= count <= m:
            raise ValueError(f"split 'count' needs 0 <= count <= {m}, got {count!r}")
        return int(count)
    if split == "energy":
        if energy is None or not 0 < energy <= 1:
            raise ValueError(f"split 'energy' needs 0 < energy <= 1, got {energy!r}")
        c = np.cumsum(lam) / lam.sum()
        return int(np.searchsorted(c, energy - 1e-12) + 1)
    if m == 1:
        return 1
    if split == "gap":
        return int(np.argmax(lam[:-1] - lam[1:]) + 1)
    if split == "log_gap":
        nz = lam[lam > 1e-12 * lam[0]]
        if len(nz) < 2:
            return len(nz)
        ll = np.log10(nz)
        return int(np.argmax(ll[:-1] - ll[1:]) + 1)
    raise ValueError(f"split must be one of {SPLITS}, got {split!r}")


def analyse(tau, split: str = "gap", count: int | None = None,
            energy: float | None = None) -> EigenBasis:
    """Eigen-analysis of a (T x M) torque trajectory (eq. 1) and the split."""
    tau = np.asarray(tau, dtype=float)
    mu = tau.mean(axis=0)
    d = tau - mu
    cov = d.T @ d / max(len(tau), 1)
    # The covariance is symmetric PSD: its SVD is its eigendecomposition (eq. 1).
    u, s, _ = np.linalg.svd(cov)
    keep = choose_split(s, split, count, energy)
    return EigenBasis(mu, s, u, keep, split)


def project(tau, basis: EigenBasis) -> np.ndarray:
    """Eq. 2, ``U^T U (tau - mu) + mu``, for (T x M) or (M,) torques."""
    tau = np.asarray(tau, dtype=float)
    return (tau - basis.mu) @ basis.projector.T + basis.mu
