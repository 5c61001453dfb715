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
  stable, so T has no pole there), found on a dense grid refined around every pole, then
  bisected (all poses and joints at once) and finished with a secant step;
- gain margin: the closed loop with gain k in joint a's loop loses stability only where
  ``k L = -1``; the nearest such k below and above 1 bound the stable interval, the margin is
  the nearer one in dB (a gain-*reduction* margin for a loop that holds an inverted pendulum);
- phase margin: smallest ``180 - |angle L|`` over the gain crossovers.

The modal sum is verified against direct solves per pose; where it fails (defective poles),
T is evaluated by direct solves instead. Crossovers where T is mostly the resonance of a
passive joint's mode do not count (see :func:`analyze` and docs/stability.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .linearize import ClosedLoop

#: Modal participation (|dq_j| relative to the mode's largest joint motion) above which a mode
#: counts for joint j's damping ratio.
PARTICIPATION = 0.5
#: Share of T from passive-dominated modes above which a crossover is that mode's, not the loop's.
PASSIVE_SHARE = 0.5
#: Numerical slack on the spectral radius: an undamped passive joint sits at |z| = 1 to rounding.
RHO_TOL = 1e-9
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
    """T_a(w) of every pose and joint, exactly: from the modal residues where their sum is
    verified against direct solves, else by direct solves.

    With passive joints it also splits T into the part of the modes dominated by an actuated
    joint and the rest (``passive_share``), so that crossings caused by a passive joint's own
    resonance can be told apart (see :func:`analyze`). Passive modes are often defective (a
    free passive joint is a double integrator), which makes V ill-conditioned; the actuated
    modes' residues then come from matched left and right eigenvectors,
    ``R = (C v)(w^H E) / (w^H v)``, which stay accurate for well-separated modes.
    """

    #: cond(V) above which residues come from left/right eigenvector pairs.
    COND_MAX = 1e8

    def __init__(self, A, E, C, lam, V, discrete, dt, n, active_mask):
        import scipy.linalg

        self.discrete, self.dt = discrete, dt
        self.A, self.E, self.C = A, E, C
        P, ns, na = E.shape
        active_mask = np.asarray(active_mask, dtype=bool)
        self.split = not active_mask.all()
        self.lam = np.asarray(lam, dtype=complex)
        try:
            VinvE = np.linalg.solve(V, E.astype(complex))                  # (P, Ns, na)
            self.R = (C @ V) * np.swapaxes(VinvE, 1, 2)                     # R[p, a, k]
        except np.linalg.LinAlgError:
            self.R = np.full((P, na, ns), np.nan, dtype=complex)
        self.modal = np.all(np.isfinite(self.R), axis=(1, 2))
        # Verify the modal sums against direct solves at a few frequencies, off w = 0 where a
        # marginal (rho = 1) loop has a pole.
        wt = np.array([0.011, 0.37, 1.3, 2.9]) / dt if discrete else np.array([0.011, 1.0, 10.0, 100.0])
        xt = self.x(wt)
        idx = np.nonzero(self.modal)[0]
        if idx.size:
            try:
                Y = np.linalg.solve(xt[None, :, None, None] * np.eye(ns) - A[idx, None],
                                    np.broadcast_to(E[idx, None], (idx.size, xt.size, ns, na)))
                ref = np.einsum("pas,pfsa->paf", C[idx], Y)
                mod = self.R[idx] @ (1.0 / (xt[None, None, :] - self.lam[idx, :, None]))
                self.modal[idx] &= np.all(np.abs(mod - ref) <= 1e-6 * (1.0 + np.abs(ref)), axis=(1, 2))
            except np.linalg.LinAlgError:  # a pole exactly at a test frequency: keep the residues
                pass
        if not self.split:
            return
        # Residues of the actuated modes only (others zero, their poles parked far away so
        # that a dropped pole at x = 0 cannot make 0 / 0).
        far = 1e6 if discrete else -1e6
        self.R_act = np.zeros_like(self.R)
        self.lam_act = np.full_like(self.lam, far)
        self.act_ok = np.zeros(P, dtype=bool)
        cond = np.linalg.cond(V)
        for p in range(P):
            lam_p, Vp, Rp = self.lam[p], V[p], self.R[p]
            if not (self.modal[p] and cond[p] < self.COND_MAX):
                lam_p, VL, VR = scipy.linalg.eig(A[p], left=True, right=True)
                wv = np.sum(VL.conj() * VR, axis=0)
                good = np.abs(wv) > 1e-8 * np.linalg.norm(VL, axis=0) * np.linalg.norm(VR, axis=0)
                with np.errstate(divide="ignore", invalid="ignore"):
                    Rp = (C[p] @ VR) * ((VL.conj().T @ E[p]) / wv[:, None]).T
                Rp[:, ~good] = np.nan
                Vp = VR
            keep = active_mask[np.abs(Vp[:n]).argmax(axis=0)]
            if np.all(np.isfinite(Rp[:, keep])):
                self.act_ok[p] = True
                self.R_act[p][:, keep] = Rp[:, keep]
                self.lam_act[p][keep] = lam_p[keep]

    def passive_share(self, p, a, w, T):
        """Fraction ``|T_pas| / (|T_pas| + |T_act|)`` of T at (pose, joint, frequency) that
        comes from modes dominated by a passive joint (0 without passive joints, and where the
        split is not available)."""
        if not self.split:
            return np.zeros(len(p))
        p, a, w = (np.asarray(v) for v in (p, a, w))
        out = np.zeros(p.size)
        ok = self.act_ok[p]
        if ok.any():
            with np.errstate(invalid="ignore", divide="ignore"):
                Ta = np.sum(self.R_act[p[ok], a[ok]] / (self.x(w[ok])[:, None] - self.lam_act[p[ok]]), axis=1)
                Tp = np.abs(T[ok] - Ta)
                out[ok] = np.nan_to_num(Tp / (Tp + np.abs(Ta)), nan=1.0)
        return out

    def x(self, w):
        """Complex frequency variable at angular frequency ``w`` [rad/s]."""
        return np.exp(1j * w * self.dt) if self.discrete else 1j * w

    def _direct(self, p, w):
        """(na, F) for pose p by solving (x I - A) Y = E per frequency."""
        w = np.asarray(w, dtype=float)
        A, E, C = self.A[p], self.E[p], self.C[p]
        ns = A.shape[0]
        out = np.empty((C.shape[0], w.size), dtype=complex)
        for s0 in range(0, w.size, 256):
            xv = self.x(w[s0:s0 + 256])
            try:
                Y = np.linalg.solve(xv[:, None, None] * np.eye(ns) - A, np.broadcast_to(E, (xv.size,) + E.shape))
                out[:, s0:s0 + 256] = np.einsum("as,fsa->af", C, Y)
            except np.linalg.LinAlgError:  # a pole on the grid (marginal loop): NaN there only
                for i, xi in enumerate(xv):
                    try:
                        out[:, s0 + i] = np.einsum("as,sa->a", C, np.linalg.solve(xi * np.eye(ns) - A, E))
                    except np.linalg.LinAlgError:
                        out[:, s0 + i] = np.nan
        return out

    def grid(self, p, w):
        """T of every joint of pose ``p`` on frequency grid ``w``: (na, F)."""
        if self.modal[p]:
            return self.R[p] @ (1.0 / (self.x(np.asarray(w, dtype=float))[None, :] - self.lam[p][:, None]))
        return self._direct(p, w)

    def at(self, p, a, w):
        """T at (pose, joint, frequency) triples (1-D arrays of equal length)."""
        p, a, w = (np.asarray(v) for v in (p, a, w))
        out = np.empty(p.size, dtype=complex)
        m = self.modal[p]
        if m.any():
            d = self.x(w[m])[:, None] - self.lam[p[m]]
            out[m] = np.sum(self.R[p[m], a[m]] / d, axis=1)
        for i in np.nonzero(~m)[0]:
            A = self.A[p[i]]
            try:
                y = np.linalg.solve(self.x(w[i]) * np.eye(A.shape[0]) - A, self.E[p[i]][:, a[i]])
                out[i] = self.C[p[i]][a[i]] @ y
            except np.linalg.LinAlgError:
                out[i] = np.nan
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


def _bisect(ev, p, a, lo, hi, f, iters=30):
    """Refine sign changes of ``f(T)`` at (pose, joint) pairs in brackets [lo, hi], all at once;
    bisection, then one secant step inside the final bracket."""
    if ev.modal[p].all():
        # Gather each bracket's residues and poles once, not in every iteration.
        Rb, Lb = ev.R[p, a], ev.lam[p]

        def at(w):
            return np.sum(Rb / (ev.x(w)[:, None] - Lb), axis=1)
    else:
        def at(w):
            return ev.at(p, a, w)
    flo = f(at(lo))
    fhi = f(at(hi))
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = f(at(mid))
        left = np.sign(fm) == np.sign(flo)
        lo, flo = np.where(left, mid, lo), np.where(left, fm, flo)
        hi, fhi = np.where(left, hi, mid), np.where(left, fhi, fm)
    den = flo - fhi
    frac = np.where(den != 0, flo / np.where(den != 0, den, 1.0), 0.5)
    w = lo + np.clip(frac, 0.0, 1.0) * (hi - lo)
    return w, at(w)


def _bandwidth(w, T):
    """First frequency [Hz] where |T| falls 3 dB below its value at w = 0 (Nyquist/top of grid
    if it never does; NaN for a joint without a loop)."""
    mag = np.abs(T)
    # At w = 0 exactly, a free passive joint's integrator pole makes T infinite: start above it.
    mag = np.where(np.isfinite(mag[:, :1]), mag, np.concatenate([mag[:, 1:2], mag[:, 1:]], axis=1))
    dc = mag[:, 0]
    target = dc / np.sqrt(2)
    below = mag < target[:, None]
    bw = np.full(T.shape[0], np.nan)
    live = dc > 1e-12
    has = below.any(axis=1) & live
    bw[live & ~has] = w[-1] / (2 * np.pi)
    i = np.argmax(below, axis=1)
    for a in np.nonzero(has)[0]:
        k = i[a]
        if k == 0:
            bw[a] = 0.0
            continue
        m0, m1 = mag[a, k - 1], mag[a, k]
        frac = (m0 - target[a]) / (m0 - m1) if m0 != m1 else 0.0
        bw[a] = (w[k - 1] + frac * (w[k] - w[k - 1])) / (2 * np.pi)
    return bw


def _margins(ev, na, w_hi):
    """Gain margin [dB], its direction, phase margin [deg] and bandwidth [Hz]: (P, na) each."""
    P = ev.lam.shape[0]
    bw = np.full((P, na), np.nan)
    ph_p, ph_a, ph_lo, ph_hi = [], [], [], []       # brackets of Im T = 0 (phase crossovers)
    g_p, g_a, g_lo, g_hi = [], [], [], []           # brackets of Re T = 1/2 (gain crossovers)
    end_p, end_a, end_t, end_w = [], [], [], []     # T at w = 0 (and Nyquist): real by symmetry
    for p in range(P):
        with np.errstate(divide="ignore", invalid="ignore"):
            s_poles = np.log(ev.lam[p] + 0j) / ev.dt if ev.discrete else ev.lam[p]
            w = _frequency_grid(s_poles, w_hi[p])
            T = ev.grid(p, w)                                           # (na, F)
        bw[p] = _bandwidth(w, T)
        im = T.imag[:, 1:-1]
        wi = w[1:-1]
        ja, jf = np.nonzero(im[:, :-1] * im[:, 1:] < 0)
        ph_p.append(np.full(ja.size, p)); ph_a.append(ja); ph_lo.append(wi[jf]); ph_hi.append(wi[jf + 1])
        g = T.real - 0.5
        ja, jf = np.nonzero(g[:, :-1] * g[:, 1:] < 0)
        g_p.append(np.full(ja.size, p)); g_a.append(ja); g_lo.append(w[jf]); g_hi.append(w[jf + 1])
        ends = [0, -1] if ev.discrete else [0]
        for e in ends:
            end_p.append(np.full(na, p)); end_a.append(np.arange(na)); end_t.append(T[:, e].real)
            end_w.append(np.full(na, w[e]))
    cat = np.concatenate
    # Phase crossovers: L = T / (1 - T) is real negative where T is real outside [0, 1]; the
    # closed loop with gain k in this joint's loop loses stability exactly at k = 1 / |L| there.
    cp, ca, ct, cw = cat(end_p), cat(end_a), cat(end_t), cat(end_w)
    bp = cat(ph_p).astype(int)
    if bp.size:
        wc, Tc = _bisect(ev, bp, cat(ph_a), cat(ph_lo), cat(ph_hi), lambda t: t.imag)
        cp, ca, ct, cw = cat([cp, bp]), cat([ca, cat(ph_a)]), cat([ct, Tc.real]), cat([cw, wc])
    crit = ((ct < 0) | (ct > 1)) & (ev.passive_share(cp, ca, cw, ct + 0j) <= PASSIVE_SHARE)
    cp, ca, ct = cp[crit], ca[crit], ct[crit]
    flat = cp * na + ca
    with np.errstate(divide="ignore"):
        k = np.abs(1 - ct) / np.abs(ct)
    k_hi = np.full(P * na, np.inf)
    k_lo = np.zeros(P * na)
    up = k >= 1
    np.minimum.at(k_hi, flat[up], k[up])
    np.maximum.at(k_lo, flat[~up], k[~up])
    with np.errstate(divide="ignore"):
        gm_up = 20 * np.log10(k_hi)
        gm_dn = -20 * np.log10(k_lo)
    gm = np.minimum(gm_up, gm_dn)
    gdir = np.where(np.isinf(gm), 0, np.where(gm_up <= gm_dn, 1, -1))
    # Gain crossovers (|L| = 1 <=> Re T = 1/2): phase margin = 180 - |angle L|.
    pm = np.full(P * na, np.inf)
    bp = cat(g_p).astype(int)
    if bp.size:
        ga = cat(g_a)
        wc, Tc = _bisect(ev, bp, ga, cat(g_lo), cat(g_hi), lambda t: t.real - 0.5)
        L = Tc / (1 - Tc)
        own = ev.passive_share(bp, ga, wc, Tc) <= PASSIVE_SHARE
        np.minimum.at(pm, (bp * na + ga)[own], 180.0 - np.abs(np.degrees(np.angle(L[own]))))
    return gm.reshape(P, na), gdir.reshape(P, na), pm.reshape(P, na), bw


def analyze(cl: ClosedLoop) -> LoopMetrics:
    """Poles, damping, per-joint margins and bandwidth of a batched closed loop."""
    A = cl.A
    P = A.shape[0]
    n = cl.n
    active = np.asarray(cl.active, dtype=int)
    na = active.size
    lam, V = np.linalg.eig(A)                                            # (P, Ns), (P, Ns, Ns)
    if cl.discrete:
        zeta = discrete_damping(lam, cl.dt)
        mag = np.abs(lam)
        w_hi = np.full(P, np.pi / cl.dt)
    else:
        zeta = continuous_damping(lam)
        mag = np.exp(lam.real * cl.dt)
        # The continuous loop has no Nyquist limit: go well past its fastest pole.
        w_hi = 10.0 * np.maximum(np.abs(lam).max(axis=1), 1.0)
    rho = mag.max(axis=1)
    # Participation of each joint in each mode, from the position part of the eigenvector.
    pos = np.abs(V[:, :n, :])                                            # (P, n, Ns)
    pmax = pos.max(axis=1, keepdims=True)
    part = pos / np.where(pmax > 0, pmax, 1.0)
    dom = pos.argmax(axis=1)                                             # (P, Ns)
    rows = np.arange(P)
    rho_joint = dom[rows, np.argmax(mag, axis=1)]

    is_active = np.zeros(n, dtype=bool)
    is_active[active] = True
    valid = np.isfinite(zeta)
    zeta_act = np.where(valid & is_active[dom], zeta, np.inf)
    kmin = np.argmin(zeta_act, axis=1)
    min_damping = zeta_act[rows, kmin]
    min_damping_joint = dom[rows, kmin]
    min_damping = np.where(np.isinf(min_damping), np.nan, min_damping)
    zj = np.where(valid[:, None, :] & (part[:, active, :] >= PARTICIPATION), zeta[:, None, :], np.inf).min(axis=2)
    damping = np.where(np.isinf(zj), np.nan, zj)

    if na:
        # Crossings where T is mostly the resonance of a passive-dominated mode do not count
        # for the margins: such modes need no damping (a frictionless passive link is the
        # point of SIL) and the spectral radius judges their stability. Counted, an undamped
        # passive mode would put L through -1 at its frequency and every neighbouring joint's
        # margins at zero, although a simulation has no unmodelled phase lag to act on it.
        ev = _Evaluator(A, cl.E, cl.C, lam, V, cl.discrete, cl.dt, n, is_active)
        gm, gdir, pm, bw = _margins(ev, na, w_hi)
    else:
        gm = pm = bw = np.full((P, 0), np.nan)
        gdir = np.zeros((P, 0), dtype=int)
    # Margins say how far a *stable* loop is from instability; at an unstable pose they are void.
    unstable = rho > 1.0 + RHO_TOL
    gm[unstable] = np.nan
    pm[unstable] = np.nan
    gdir[unstable] = 0
    return LoopMetrics(active=active, rho=rho, rho_joint=rho_joint, min_damping=min_damping,
                       min_damping_joint=min_damping_joint, damping=damping, gm_db=gm,
                       gm_direction=gdir, pm_deg=pm, bandwidth_hz=bw)
