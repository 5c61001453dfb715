"""Numerical analysis of a batched closed loop: poles, damping, per-joint margins, bandwidth.

Why not ``control.margin`` on every loop: on this machine (python-control 0.10.2, no slycot) it
goes through a transfer function, which was silently wrong on the 48-state loops of a 16-DOF
robot with a delay, and its FRD fallback missed zero-frequency crossings (the ones that decide
whether a torso pitch holds against gravity). Here everything comes from the state-space model:

- one eigendecomposition ``A = V diag(lam) V^-1`` per pose gives the poles, the damping ratios,
  the modal participation of each joint, and the residues ``R[a, k]`` of every joint's
  complementary sensitivity ``T_a(x) = sum_k R[a, k] / (x - lam_k)`` (x = e^{jwh}, or jw for
  a continuous loop). With the loop of joint a broken (the others closed), its loop gain is
  ``L_a = T_a / (1 - T_a)`` (Sherman-Morrison on the rank-one loop), so one decomposition
  serves all joints;
- ``|L| = 1`` where ``Re T = 1/2`` and ``L`` is real negative where ``T`` is real outside
  ``[0, 1]``: both are sign changes of smooth functions on the unit circle (the closed loop is
  stable, so T has no pole there), found on a dense grid refined around every pole and then
  bisected to machine precision;
- gain margin: the closed loop with gain k in joint a's loop loses stability only where
  ``k L = -1``; the nearest such k below and above 1 bound the stable interval, the margin is
  the nearer one in dB (a gain-*reduction* margin for a loop that holds an inverted pendulum);
- phase margin: smallest ``180 - |angle L|`` over the gain crossovers.

If V is ill-conditioned (defective poles), T is evaluated by direct solves instead.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .linearize import ClosedLoop

#: Modal participation (|dq_j| relative to the mode's largest joint motion) above which a mode
#: counts for joint j's damping ratio.
PARTICIPATION = 0.5
#: |s| [rad/s] below which a pole is a rigid-body/integrator mode without a damping ratio.
INTEGRATOR_TOL = 1e-6


@dataclass
class LoopMetrics:
    """Metrics of one gain set at every pose (P poses, na actuated joints).

    Attributes:
        active: (na,) model indices of the actuated joints.
        rho: (P,) closed-loop spectral radius (largest pole magnitude of the tick map).
        rho_joint: (P,) model index of the joint that dominates the largest pole.
        min_damping: (P,) minimum damping ratio over modes dominated by an actuated joint.
        min_damping_joint: (P,) model index of the joint of that mode.
        damping: (P, na) per joint: minimum damping ratio of the modes it takes part in.
        gm_db: (P, na) gain margin [dB] (NaN where the closed loop is unstable).
        gm_direction: (P, na) +1 if the nearest critical gain is above 1, -1 below, 0 none.
        pm_deg: (P, na) phase margin [deg] (inf: no gain crossover; NaN where unstable).
        bandwidth_hz: (P, na) -3 dB bandwidth of the joint's complementary sensitivity.
    """

    active: np.ndarray
    rho: np.ndarray
    rho_joint: np.ndarray
    min_damping: np.ndarray
    min_damping_joint: np.ndarray
    damping: np.ndarray
    gm_db: np.ndarray
    gm_direction: np.ndarray
    pm_deg: np.ndarray
    bandwidth_hz: np.ndarray


def discrete_damping(z: np.ndarray, dt: float) -> np.ndarray:
    """Damping ratio ``-Re(s)/|s|`` of discrete poles ``z`` (``s = ln z / dt``); 1 for z = 0
    (a deadbeat/delay pole), NaN for an integrator (|s| ~ 0)."""
    z = np.asarray(z, dtype=complex)
    out = np.ones(z.shape)
    nz = np.abs(z) > 1e-300
    s = np.log(z[nz]) / dt
    a = np.abs(s)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(a > INTEGRATOR_TOL, -s.real / np.where(a > 0, a, 1.0), np.nan)
    out[nz] = zeta
    return out


def continuous_damping(s: np.ndarray) -> np.ndarray:
    """Damping ratio ``-Re(s)/|s|`` of continuous poles (NaN for |s| ~ 0)."""
    s = np.asarray(s, dtype=complex)
    a = np.abs(s)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(a > INTEGRATOR_TOL, -s.real / np.where(a > 0, a, 1.0), np.nan)


class _Evaluator:
    """T_a(w) for one pose: from residues, or by direct solves when V is ill-conditioned."""

    def __init__(self, A, E, C, lam, V, discrete, dt):
        self.discrete, self.dt = discrete, dt
        self.lam = lam
        self.A, self.E, self.C = A, E, C
        self.R = None
        try:
            VinvE = np.linalg.solve(V, E.astype(complex))           # (Ns, na)
            CV = C @ V                                               # (na, Ns)
            R = CV * VinvE.T                                         # R[a, k]
            # Verify the modal form against a direct solve at a few frequencies: defective or
            # nearly defective poles make V ill-conditioned and the residues meaningless.
            wt = np.array([0.0, 0.37, 1.3, 2.9]) / dt if discrete else np.array([0.0, 1.0, 10.0, 100.0])
            self.R = R
            err = np.abs(self._modal(np.arange(C.shape[0])[:, None], wt[None, :]) - self._direct_grid(wt))
            ref = np.abs(self._direct_grid(wt))
            if not np.all(err <= 1e-6 * (1.0 + ref)):
                self.R = None
        except np.linalg.LinAlgError:
            self.R = None

    def x(self, w):
        """Complex frequency variable at angular frequency ``w`` [rad/s]."""
        return np.exp(1j * w * self.dt) if self.discrete else 1j * w

    def _modal(self, a, w):
        # a, w broadcast together; T = sum_k R[a,k] / (x - lam_k)
        xv = self.x(np.asarray(w, dtype=float))
        d = xv[..., None] - self.lam
        return np.sum(self.R[a] / d, axis=-1)

    def _direct_grid(self, w):
        """(na, F) by solving (x I - A) Y = E per frequency."""
        w = np.asarray(w, dtype=float)
        ns = self.A.shape[0]
        out = np.empty((self.C.shape[0], w.size), dtype=complex)
        for s0 in range(0, w.size, 256):
            xv = self.x(w[s0:s0 + 256])
            Mx = xv[:, None, None] * np.eye(ns) - self.A
            Y = np.linalg.solve(Mx, np.broadcast_to(self.E, (xv.size,) + self.E.shape))
            out[:, s0:s0 + 256] = np.einsum("as,fsa->af", self.C, Y)
        return out

    def grid(self, w):
        """T for all joints on frequency grid ``w``: (na, F)."""
        if self.R is not None:
            xv = self.x(np.asarray(w, dtype=float))
            return self.R @ (1.0 / (xv[None, :] - self.lam[:, None]))
        return self._direct_grid(w)

    def at(self, a, w):
        """T of joint(s) ``a`` at frequencies ``w`` (1-D arrays of equal length)."""
        a = np.asarray(a, dtype=int)
        w = np.asarray(w, dtype=float)
        if self.R is not None:
            return self._modal(a, w)
        out = np.empty(a.size, dtype=complex)
        ns = self.A.shape[0]
        for i, (ai, wi) in enumerate(zip(a, w)):
            y = np.linalg.solve(self.x(wi) * np.eye(ns) - self.A, self.E[:, ai])
            out[i] = self.C[ai] @ y
        return out


def _frequency_grid(s_poles, w_hi, n_base=600):
    """Log grid from 1e-3 rad/s to ``w_hi`` plus points around every pole's damped frequency
    (spaced by its decay rate, where T changes fastest), with 0 and ``w_hi`` exactly."""
    base = np.geomspace(1e-3, w_hi, n_base)
    s = s_poles[np.isfinite(s_poles)]
    sig = np.abs(s.real)
    wd = np.abs(s.imag)
    keep = (wd < w_hi) & (sig < 10 * w_hi)
    offs = np.array([-3, -1.5, -0.7, -0.3, -0.1, 0.0, 0.1, 0.3, 0.7, 1.5, 3])
    loc = (wd[keep, None] + np.maximum(sig[keep], 1e-6)[:, None] * offs[None, :]).ravel()
    w = np.concatenate([[0.0], base, loc, [w_hi]])
    w = w[(w >= 0) & (w <= w_hi)]
    return np.unique(w)


def _bisect(ev, a, lo, hi, f, iters=48):
    """Refine sign changes of ``f(T)`` for joints ``a`` in brackets [lo, hi] (vectorized)."""
    flo = f(ev.at(a, lo))
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = f(ev.at(a, mid))
        left = np.sign(fm) == np.sign(flo)
        lo = np.where(left, mid, lo)
        flo = np.where(left, fm, flo)
        hi = np.where(left, hi, mid)
    w = 0.5 * (lo + hi)
    return w, ev.at(a, w)


def _pose_margins(ev, na, w_hi):
    """Gain margin [dB], its direction, phase margin [deg] and bandwidth [Hz] per joint."""
    s_poles = np.log(ev.lam + 0j) / ev.dt if ev.discrete else ev.lam
    with np.errstate(divide="ignore", invalid="ignore"):
        w = _frequency_grid(s_poles, w_hi)
        T = ev.grid(w)                                                  # (na, F)
    gm = np.full(na, np.inf)
    gdir = np.zeros(na, dtype=int)
    pm = np.full(na, np.inf)
    bw = np.full(na, np.nan)

    # Phase crossovers (L real negative <=> T real, outside [0, 1]): interior sign changes of
    # Im T, refined; plus both ends of the band, where T is real by symmetry.
    im = T.imag[:, 1:-1]
    ja, jf = np.nonzero(im[:, :-1] * im[:, 1:] < 0)
    cand_a = [np.arange(na), np.arange(na)]
    cand_t = [T[:, 0].real, T[:, -1].real] if ev.discrete else [T[:, 0].real]
    if not ev.discrete:
        cand_a = cand_a[:1]
    if ja.size:
        _, Tc = _bisect(ev, ja, w[1:-1][jf], w[1:-1][jf + 1], lambda t: t.imag)
        cand_a.append(ja)
        cand_t.append(Tc.real)
    ca = np.concatenate(cand_a)
    ct = np.concatenate(cand_t)
    crit = (ct < 0) | (ct > 1)
    ca, ct = ca[crit], ct[crit]
    with np.errstate(divide="ignore"):
        k = np.abs(1 - ct) / np.abs(ct)                 # critical gain multiplier 1/|L|
    k_hi = np.full(na, np.inf)
    k_lo = np.zeros(na)
    up = k >= 1
    np.minimum.at(k_hi, ca[up], k[up])
    np.maximum.at(k_lo, ca[~up], k[~up])
    with np.errstate(divide="ignore"):
        gm_up = 20 * np.log10(k_hi)
        gm_dn = -20 * np.log10(k_lo)
    gm = np.minimum(gm_up, gm_dn)
    gdir = np.where(np.isinf(gm), 0, np.where(gm_up <= gm_dn, 1, -1))

    # Gain crossovers (|L| = 1 <=> Re T = 1/2), refined; phase margin = 180 - |angle L|.
    g = T.real - 0.5
    ja, jf = np.nonzero(g[:, :-1] * g[:, 1:] < 0)
    if ja.size:
        _, Tc = _bisect(ev, ja, w[jf], w[jf + 1], lambda t: t.real - 0.5)
        L = Tc / (1 - Tc)
        pmc = 180.0 - np.abs(np.degrees(np.angle(L)))
        np.minimum.at(pm, ja, pmc)

    # Bandwidth: first frequency where |T| falls 3 dB below its value at w = 0.
    mag = np.abs(T)
    dc = mag[:, :1]
    below = mag < dc / np.sqrt(2)
    has = below.any(axis=1) & (dc[:, 0] > 1e-12)
    first = np.argmax(below, axis=1)
    for a in np.nonzero(has)[0]:
        i = first[a]
        if i == 0:
            bw[a] = 0.0
            continue
        m0, m1 = mag[a, i - 1], mag[a, i]
        target = dc[a, 0] / np.sqrt(2)
        frac = (m0 - target) / (m0 - m1) if m0 != m1 else 0.0
        bw[a] = (w[i - 1] + frac * (w[i] - w[i - 1])) / (2 * np.pi)
    bw[~has & (dc[:, 0] > 1e-12)] = w_hi / (2 * np.pi)
    return gm, gdir, pm, bw


def analyze(cl: ClosedLoop) -> LoopMetrics:
    """Poles, damping, per-joint margins and bandwidth of a batched closed loop."""
    A = cl.A
    P = A.shape[0]
    n = cl.n
    active = np.asarray(cl.active, dtype=int)
    na = active.size
    lam, V = np.linalg.eig(A)                                            # (P, Ns), (P, Ns, Ns)
    if cl.discrete:
        zpoles = lam
        zeta = discrete_damping(lam, cl.dt)
        w_hi = np.pi / cl.dt
    else:
        zpoles = np.exp(lam * cl.dt)
        zeta = continuous_damping(lam)
        w_hi = None
    mag = np.abs(zpoles)
    rho = mag.max(axis=1)
    # Participation of each joint in each mode, from the position part of the eigenvector.
    pos = np.abs(V[:, :n, :])                                            # (P, n, Ns)
    pmax = pos.max(axis=1, keepdims=True)
    part = pos / np.where(pmax > 0, pmax, 1.0)
    dom = pos.argmax(axis=1)                                             # (P, Ns)
    idx = np.argmax(mag, axis=1)
    rho_joint = dom[np.arange(P), idx]

    is_active = np.zeros(n, dtype=bool)
    is_active[active] = True
    valid = np.isfinite(zeta)
    zeta_act = np.where(valid & is_active[dom], zeta, np.inf)
    kmin = np.argmin(zeta_act, axis=1)
    min_damping = zeta_act[np.arange(P), kmin]
    min_damping_joint = dom[np.arange(P), kmin]
    min_damping = np.where(np.isinf(min_damping), np.nan, min_damping)

    damping = np.full((P, na), np.nan)
    gm = np.full((P, na), np.nan)
    gdir = np.zeros((P, na), dtype=int)
    pm = np.full((P, na), np.nan)
    bw = np.full((P, na), np.nan)
    for p in range(P):
        zp = np.where(valid[p][None, :] & (part[p][active] >= PARTICIPATION), zeta[p][None, :], np.inf)
        dp = zp.min(axis=1)
        damping[p] = np.where(np.isinf(dp), np.nan, dp)
        if na == 0:
            continue
        ev = _Evaluator(A[p], cl.E[p], cl.C[p], lam[p], V[p], cl.discrete, cl.dt)
        if cl.discrete:
            whi = w_hi
        else:
            whi = 10.0 * max(float(np.abs(lam[p]).max()), 1.0)
        g, d, m, b = _pose_margins(ev, na, whi)
        if rho[p] >= 1.0:
            # Margins describe how far a *stable* loop is from instability; here it is unstable.
            g[:] = np.nan
            m[:] = np.nan
            d[:] = 0
        gm[p], gdir[p], pm[p], bw[p] = g, d, m, b
    return LoopMetrics(active=active, rho=rho, rho_joint=rho_joint, min_damping=min_damping,
                       min_damping_joint=min_damping_joint, damping=damping, gm_db=gm,
                       gm_direction=gdir, pm_deg=pm, bandwidth_hz=bw)
