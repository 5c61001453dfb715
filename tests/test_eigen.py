"""Eigenphysics projection on synthetic torques with a known rank."""
from __future__ import annotations

import numpy as np
import pytest

from secact.plugins.eigen import analyse, choose_split, project


def _synthetic(rank=3, m=10, t=2000, seed=0, noise=1e-4):
    """T x M torques: ``rank`` strong independent directions, tiny noise elsewhere, a mean."""
    rng = np.random.default_rng(seed)
    basis = np.linalg.qr(rng.normal(size=(m, m)))[0]
    # Comparable amplitudes: the largest linear gap is the one to the noise floor.
    amps = np.array([3.0, 2.8, 2.6, 2.4][:rank])
    z = rng.normal(size=(t, rank)) * amps
    tau = z @ basis[:, :rank].T + noise * rng.normal(size=(t, m)) + rng.normal(size=m) * 4
    return tau, basis[:, :rank]


def test_split_found_at_known_rank():
    tau, _ = _synthetic(rank=3)
    b = analyse(tau)
    assert b.keep == 3
    assert b.eigvals.shape == (10,) and np.all(np.diff(b.eigvals) <= 1e-12)


def test_projection_idempotent_and_preserves_mean():
    tau, _ = _synthetic(rank=3)
    b = analyse(tau)
    p1 = project(tau, b)
    p2 = project(p1, b)
    assert np.allclose(p1, p2, atol=1e-10)
    assert np.allclose(p1.mean(axis=0), tau.mean(axis=0), atol=1e-10)
    P = b.projector
    assert np.allclose(P @ P, P, atol=1e-12) and np.allclose(P, P.T)


def test_projection_keeps_signal_subspace_and_drops_noise():
    tau, sig = _synthetic(rank=3)
    b = analyse(tau)
    # The kept subspace is the signal subspace.
    assert np.allclose(b.projector @ sig, sig, atol=1e-3)
    resid = tau - project(tau, b)
    assert np.abs(resid).max() < 1e-3


def test_zero_variance_dofs_do_not_move_the_linear_split():
    """Static DOFs give exactly zero eigenvalues; the linear gap ignores them, the log gap is
    drawn to them (why linear is the default)."""
    tau, _ = _synthetic(rank=2, m=8, noise=0.0)
    tau = np.hstack([tau, np.full((len(tau), 4), 1.5)])  # four static DOFs
    assert choose_split(analyse(tau).eigvals, "gap") == 2
    b = analyse(tau)
    assert np.all(b.eigvals[2:] < 1e-9 * b.eigvals[0])
    # Static DOFs keep their (constant) torque: the mean is added back.
    assert np.allclose(project(tau, b)[:, -4:], 1.5)


def test_count_and_energy_overrides():
    tau, _ = _synthetic(rank=3)
    assert analyse(tau, "count", count=1).keep == 1
    lam = analyse(tau).eigvals
    k = choose_split(lam, "energy", energy=0.99)
    assert np.cumsum(lam)[k - 1] / lam.sum() >= 0.99 and 1 <= k <= 3
    with pytest.raises(ValueError):
        choose_split(lam, "count")
