"""The rate limiter's inner loop (and the driver's clamp-band test, the emulator's
no-clamp test and sensor sample) in C, compiled on first use through cffi (optional).

:meth:`JointLimiter.step_lists <secact.plugins.hw_robot.limiter.JointLimiter.step_lists>` runs
this when it is available and its own Python loop otherwise; both do the same IEEE double
operations in the same order with the same comparisons (compiled with ``-ffp-contract=off``, so
no fused multiply-add changes a rounding), so their results are bit for bit the same
(``tests/test_driver_hotpath.py`` checks both against the numpy formulation). At 16 joints the
Python loop costs ~5 us per tick, the C one ~1.5 us with its argument conversions.

The module is built once per machine and Python version into ``$XDG_CACHE_HOME/secact/hw_robot``
(default ``~/.cache``), atomically (several processes may start at once). Without cffi or a C
compiler, or with ``SECACT_NO_COMPILE=1`` in the environment, :func:`kernel` returns ``None``:
pure-Python installs work unchanged.
"""
from __future__ import annotations

import logging

from secact.cbuild import CompiledKernel

log = logging.getLogger("secact.hw_robot.limiter")

CDEF = """
int secact_limiter_step(int n, const double *qt, const double *qdt, const double *vmax,
                        const double *q, const double *v, const double *c,
                        double dt, double dt2, double *q_out, double *v_out);
int secact_inside_band(int n, const double *q, const double *qd, const double *tau,
                       const double *band);
int secact_emu_inside(int n, const double *q, const double *qd, const double *tau,
                      const double *lo3, const double *hi3, const double *prev,
                      const double *step, double *out);
int secact_emu_sense(int n, const double *q, const double *qd, const double *res,
                     const double *noise, int row, const double *lo, const double *hi,
                     double *raw, double *out);
"""

# One joint per iteration, as JointLimiter.step_lists's Python loop (see there for the why);
# c holds 6 constants per joint: 2/amax, amax, amax*dt, -amax*dt, lower, upper.
# Returns bit 0: every output inside [lower, upper]; bit 1: some output is more than 1e-9 from
# its target (among the joints before the first one outside).
SOURCE = r"""
#include <math.h>

int secact_limiter_step(int n, const double *qt, const double *qdt, const double *vmax,
                        const double *q, const double *v, const double *c,
                        double dt, double dt2, double *q_out, double *v_out)
{
    int inside = 1, rate = 0;
    for (int i = 0; i < n; i++, c += 6) {
        double qi = q[i], vi = v[i], t = qt[i], td = qdt[i], vm = vmax[i];
        double e = t - qi;
        double vb = (sqrt((e >= 0.0 ? e : -e) * c[0] + dt2) - dt) * c[1];
        double lo = td - vb, hi = vb + td;
        double x = e / dt;
        x = x > lo ? x : lo;
        x = x < hi ? x : hi;
        double d = qi - c[4];
        if (d >= 0.0) {
            lo = -((sqrt(d * c[0] + dt2) - dt) * c[1]);
            x = x > lo ? x : lo;
        }
        d = c[5] - qi;
        if (d >= 0.0) {
            hi = (sqrt(d * c[0] + dt2) - dt) * c[1];
            x = x < hi ? x : hi;
        }
        lo = -vm;
        x = x > lo ? x : lo;
        x = (x < vm ? x : vm) - vi;
        x = x > c[3] ? x : c[3];
        double vn = vi + (x < c[2] ? x : c[2]);
        double qf = qi + vn * dt;
        if (!(c[4] <= qf && qf <= c[5])) {
            inside = 0;
        } else if (!rate) {
            double d = qf - t;
            rate = d > 1e-9 || d < -1e-9;
        }
        q_out[i] = qf;
        v_out[i] = vn;
    }
    return inside | (rate << 1);
}

/* 1 if lo <= x <= hi for every value of q, qd and tau (band: 6 per joint, the (lo, hi) of
   each); NaN fails every comparison. */
int secact_inside_band(int n, const double *q, const double *qd, const double *tau,
                       const double *band)
{
    for (int i = 0; i < n; i++, band += 6) {
        if (!(band[0] <= q[i] && q[i] <= band[1] && band[2] <= qd[i] && qd[i] <= band[3]
              && band[4] <= tau[i] && tau[i] <= band[5]))
            return 0;
    }
    return 1;
}

/* The emulator's common case (RobotEmulator._clamp): 1, with q, qd and tau copied into out
   (3 n values), if every value lies strictly inside its bounds (lo3, hi3: 3 n each) and each q
   strictly inside (prev - step, prev + step); else 0, having written nothing. Strictly
   inside, a clip returns the value itself, whichever operand a max or min picks on a tie. */
int secact_emu_inside(int n, const double *q, const double *qd, const double *tau,
                      const double *lo3, const double *hi3, const double *prev,
                      const double *step, double *out)
{
    for (int i = 0; i < n; i++) {
        double x = q[i];
        if (!(lo3[i] < x && x < hi3[i] && prev[i] - step[i] < x && x < prev[i] + step[i]))
            return 0;
    }
    for (int i = 0; i < n; i++) {
        if (!(lo3[n + i] < qd[i] && qd[i] < hi3[n + i]))
            return 0;
        if (!(lo3[2 * n + i] < tau[i] && tau[i] < hi3[2 * n + i]))
            return 0;
    }
    for (int i = 0; i < n; i++) {
        out[i] = q[i];
        out[n + i] = qd[i];
        out[2 * n + i] = tau[i];
    }
    return 1;
}

/* The emulator's sensor sample (RobotEmulator.tick): raw rows (3 x n, the third the torque
   sensor's reading, kept) counts = rint(q / res) and qd; out = raw + noise row `row` (blocks of
   3 x n), its first row times res. Returns 1 if some q lies below lo or above hi (a joint
   stop, RobotEmulator._joint_stops), else 0 (NaN is neither). */
int secact_emu_sense(int n, const double *q, const double *qd, const double *res,
                     const double *noise, int row, const double *lo, const double *hi,
                     double *raw, double *out)
{
    const double *z = noise + (long)row * 3 * n;
    int outside = 0;
    for (int i = 0; i < n; i++) {
        double c = rint(q[i] / res[i]);
        raw[i] = c;
        raw[n + i] = qd[i];
        out[i] = (c + z[i]) * res[i];
        out[n + i] = qd[i] + z[n + i];
        out[2 * n + i] = raw[2 * n + i] + z[2 * n + i];
        if (q[i] < lo[i] || q[i] > hi[i])
            outside = 1;
    }
    return outside;
}
"""

_KERNEL = CompiledKernel(CDEF, SOURCE, folder="hw_robot", prefix="_secact_limiter_", log=log,
                         fallback="the Python loop", libraries=("m",))


def kernel() -> tuple | None:
    """``(ffi, lib)`` of the compiled loop, or ``None`` when it cannot be had here (the reason
    is logged once at debug level); built on the first call, then cached."""
    return _KERNEL.get()