"""The simulator backends' per-step joint-law arithmetic in C, compiled on first use through
cffi (optional).

At the graph rate each numpy call on a 16-joint vector costs about a microsecond, and the
hardware model's joint law (saturation test, linearised Coulomb friction, the torque outputs)
takes some twenty of them per step. These loops do the same IEEE double operations in the same
order as the numpy formulation in :mod:`secact.simulator_base` and the backends (compiled with
``-ffp-contract=off``, so no fused multiply-add changes a rounding), so their results are bit
for bit the same; the ``tanh`` stays numpy's (its own implementation may round differently from
the C library's), computed into an array the kernel reads. ``tests/test_sim_kernels.py`` checks
every function against the numpy formulation. When a joint saturates, a kernel writes nothing
and says so: the backend then takes its numpy path, which also records what saturated.

The module is built once per machine and Python version into ``$XDG_CACHE_HOME/secact/simulator``
(default ``~/.cache``), atomically (several processes may start at once). Without cffi or a C
compiler, or with ``SECACT_NO_COMPILE=1`` in the environment, :func:`kernel` returns ``None``
and the backends use numpy alone: pure-Python installs work unchanged.
"""
from __future__ import annotations

import logging

from secact.cbuild import CompiledKernel

log = logging.getLogger("secact.simulator")

CDEF = """
int secact_law_mujoco(int n, const double *P, const double *KV, const double *qt,
                      const double *qdt, const double *ff, const double *gext, const double *q,
                      const double *qd, const double *lim, const double *th, const double *fcv,
                      const double *fc, const double *damp_in, double *bias, int bias_stride,
                      double *qfrc, double *damp_out);
int secact_law_exudyn(int n, const double *kp, const double *kd, const double *qt,
                      const double *qdt, const double *ff, const double *gext, const double *q,
                      const double *qd, const double *lim, const double *th, const double *fcv,
                      const double *fc, const double *d_in, double *F_out, double *D_out);
void secact_tau_applied(int n, const double *qt, const double *qdt, const double *q,
                        const double *qd, const double *kp, const double *kd, const double *ff,
                        const double *th, const double *nfc, const double *fv, double *out);
void secact_newton_jacobian(int n, double *J, double cM, double bh2, double gh,
                            const double *P, const double *D);
int secact_within(int n, const double *q, const double *qd, double lq, double lqd);
"""

# lim == NULL: no saturation test; th == NULL: no Coulomb friction (fcv, fc, damp_in/d_in,
# damp_out unused). Every expression is written as numpy evaluates it (see the callers).
SOURCE = r"""
#include <math.h>

/* MuJoCo's fast path (MujocoSimulator._apply_fast): Fpd = P qt + KV qdt into the actuators'
   bias column 0, F = ff + gext (+ linearised Coulomb) into qfrc_applied, the damping with the
   Coulomb slope into damp_out. Returns 1, having written nothing, when a joint saturates:
   |((Fpd + ff) - P q) - KV qd| > lim. */
int secact_law_mujoco(int n, const double *P, const double *KV, const double *qt,
                      const double *qdt, const double *ff, const double *gext, const double *q,
                      const double *qd, const double *lim, const double *th, const double *fcv,
                      const double *fc, const double *damp_in, double *bias, int bias_stride,
                      double *qfrc, double *damp_out)
{
    if (lim) {
        for (int i = 0; i < n; i++) {
            double fpd = P[i] * qt[i] + KV[i] * qdt[i];
            double pred = ((fpd + ff[i]) - P[i] * q[i]) - KV[i] * qd[i];
            if (fabs(pred) > lim[i])
                return 1;
        }
    }
    for (int i = 0; i < n; i++) {
        double F = ff[i] + gext[i];
        bias[i * bias_stride] = P[i] * qt[i] + KV[i] * qdt[i];
        if (th) {
            double t = th[i];
            double s = (1.0 - t * t) * fcv[i];
            F = F + s * qd[i];
            F = F - t * fc[i];
            damp_out[i] = damp_in[i] + s;
        }
        qfrc[i] = F;
    }
    return 0;
}

/* exudyn's joint law (ExudynSimulator._update_forces, identity mapping):
   F = ((ff + kp qt) + kd qdt) (+ linearised Coulomb) + gext, D = d_in (+ Coulomb slope).
   Returns 1, having written nothing, when a joint saturates:
   |(ff + (qt - q) kp) + (qdt - qd) kd| > lim. */
int secact_law_exudyn(int n, const double *kp, const double *kd, const double *qt,
                      const double *qdt, const double *ff, const double *gext, const double *q,
                      const double *qd, const double *lim, const double *th, const double *fcv,
                      const double *fc, const double *d_in, double *F_out, double *D_out)
{
    if (lim) {
        for (int i = 0; i < n; i++) {
            double pred = (ff[i] + (qt[i] - q[i]) * kp[i]) + (qdt[i] - qd[i]) * kd[i];
            if (fabs(pred) > lim[i])
                return 1;
        }
    }
    for (int i = 0; i < n; i++) {
        double F = (ff[i] + kp[i] * qt[i]) + kd[i] * qdt[i];
        if (th) {
            double t = th[i];
            double s = (1.0 - t * t) * fcv[i];
            F = F + s * qd[i];
            F = F - t * fc[i];
            D_out[i] = d_in[i] + s;
        }
        F_out[i] = F + gext[i];
    }
    return 0;
}

/* SimulatorBase.tau_applied without saturation in the last step:
   (ff + (qt - q) kp) + (qdt - qd) kd (+ ((nfc th) - (fv qd)), th = tanh(qd / v_s)). */
void secact_tau_applied(int n, const double *qt, const double *qdt, const double *q,
                        const double *qd, const double *kp, const double *kd, const double *ff,
                        const double *th, const double *nfc, const double *fv, double *out)
{
    for (int i = 0; i < n; i++) {
        double tm = (ff[i] + (qt[i] - q[i]) * kp[i]) + (qdt[i] - qd[i]) * kd[i];
        if (th)
            tm = tm + (nfc[i] * th[i] - fv[i] * qd[i]);
        out[i] = tm;
    }
}

/* exudyn's Newton Jacobian (ExudynSimulator._jacobian_uf): the n x n mass matrix J (in place)
   times cM, plus (bh2 P) + (gh D) on its diagonal. */
void secact_newton_jacobian(int n, double *J, double cM, double bh2, double gh,
                            const double *P, const double *D)
{
    for (int k = 0; k < n * n; k++)
        J[k] = J[k] * cM;
    for (int i = 0; i < n; i++)
        J[i * (n + 1)] = J[i * (n + 1)] + (bh2 * P[i] + gh * D[i]);
}

/* A sufficient test of the backends' divergence test (q . q <= L_q and qd . qd <= L_qd, the
   dot products numpy's): 1 if the plain sums of squares are at most lq and lqd, which the
   callers pass as half their limits. The two sums differ by rounding only (a relative 2 n eps
   at most), so 1 means the exact test passes; 0 (also for NaN and overflow) decides nothing:
   the caller then takes the exact test. */
int secact_within(int n, const double *q, const double *qd, double lq, double lqd)
{
    double a = 0.0, b = 0.0;
    for (int i = 0; i < n; i++) {
        a += q[i] * q[i];
        b += qd[i] * qd[i];
    }
    return a <= lq && b <= lqd;
}
"""

_KERNEL = CompiledKernel(CDEF, SOURCE, folder="simulator", prefix="_secact_simlaw_", log=log,
                         fallback="numpy", libraries=())


def kernel() -> tuple | None:
    """``(ffi, lib)`` of the compiled joint-law functions, or ``None`` when they cannot be had
    here (the reason is logged once at debug level); built on the first call, then cached."""
    return _KERNEL.get()


class Pointers:
    """C pointers (``double *``) to numpy float arrays, for the kernels' calls: one slot per
    argument, each remembering the array it was taken from, so that an argument that is the
    same array as last time (the common case: most joint-law arrays change only when set)
    costs an identity test instead of a new ``ffi.from_buffer``. The pointer keeps its array
    alive. The arrays must be C-contiguous float64 (the simulator's own arrays are)."""

    __slots__ = ("arrays", "ptrs", "_fb", "_ct")

    def __init__(self, ffi, slots: int):
        self.arrays = [None] * slots
        self.ptrs = [None] * slots
        self._fb = ffi.from_buffer
        self._ct = ffi.typeof("double[]")

    def get(self, slot: int, arr):
        """The pointer to ``arr`` (taken anew when ``arr`` is not the slot's last array)."""
        if arr is not self.arrays[slot]:
            self.ptrs[slot] = self._fb(self._ct, arr)
            self.arrays[slot] = arr
        return self.ptrs[slot]

    def put(self, slot: int, arr, ptr) -> None:
        """Remember ``ptr`` (taken by the caller) as the pointer to ``arr`` in ``slot``."""
        self.arrays[slot] = arr
        self.ptrs[slot] = ptr

    def get4(self, a, b, c, d):
        """:meth:`get` of slots 0-3 in one call (the four command arrays)."""
        arrays, ptrs = self.arrays, self.ptrs
        if a is not arrays[0]:
            ptrs[0] = self._fb(self._ct, a)
            arrays[0] = a
        if b is not arrays[1]:
            ptrs[1] = self._fb(self._ct, b)
            arrays[1] = b
        if c is not arrays[2]:
            ptrs[2] = self._fb(self._ct, c)
            arrays[2] = c
        if d is not arrays[3]:
            ptrs[3] = self._fb(self._ct, d)
            arrays[3] = d
        return ptrs[0], ptrs[1], ptrs[2], ptrs[3]


__all__ = ["CDEF", "SOURCE", "Pointers", "kernel"]
