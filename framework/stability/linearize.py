"""Linearization of a PD-controlled robot about sampled poses, and its discrete closed loop.

Only the :class:`secact.simulator.Simulator` interface is used (``mass_matrix`` and
``gravity_torques``): any backend, or any object with those two methods, will do.

Conventions (all arrays batched over poses, leading axis P):

- state ``x = [dq, dqd]`` (2n), input ``u`` = joint torque deviation (n);
- plant ``M dqdd + Kg dq = u`` with ``Kg = dG/dq`` (G = torque that holds the robot against
  gravity; ``Kg < 0`` for an inverted pendulum such as a torso pitch under the upper body), so
  ``A = [[0, I], [-M^-1 Kg, 0]]``, ``B = [0; M^-1]``;
- feedback ``u[k] = -K x[k - N]`` with ``K = [Kp - c Kg, Kd]`` on the actuated rows (``c = 1``
  for gravity compensation from the measured state, else 0), N = the loop's delay in ticks,
  implemented as a delay line of N torque vectors (only for actuated joints: a passive joint's
  line would carry zeros and add defective poles at z = 0).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg


@dataclass
class Linearization:
    """Pose-wise linear model of a robot (batched over P poses).

    Attributes:
        poses: (P, n) joint positions.
        M: (P, n, n) mass matrices, rotor inertia included.
        Kg: (P, n, n) symmetrized gravity stiffness dG/dq.
        A, B: (P, 2n, 2n), (P, 2n, n) continuous plant.
        dt: tick [s].
        Ad, Bd: (P, 2n, 2n), (P, 2n, n) zero-order-hold plant at ``dt``.
    """

    poses: np.ndarray
    M: np.ndarray
    Kg: np.ndarray
    A: np.ndarray
    B: np.ndarray
    dt: float
    Ad: np.ndarray
    Bd: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.M.shape[-1]


def gravity_stiffness(dyn, q, eps: float = 1e-6) -> np.ndarray:
    """Symmetrized gravity stiffness ``Kg = dG/dq`` at ``q`` by central differences of
    ``dyn.gravity_torques`` (G is conservative, so Kg is symmetric up to the differencing
    error; symmetrizing removes that error's antisymmetric part)."""
    q = np.asarray(q, dtype=float)
    n = q.size
    K = np.empty((n, n))
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = eps
        K[:, j] = (np.asarray(dyn.gravity_torques(q + dq)) - np.asarray(dyn.gravity_torques(q - dq))) / (2 * eps)
    return 0.5 * (K + K.T)


def plant_matrices(M: np.ndarray, Kg: np.ndarray) -> tuple:
    """Continuous plant ``(A, B)`` (batched) of ``M dqdd + Kg dq = u``."""
    M = np.asarray(M, dtype=float)
    P, n, _ = M.shape
    Minv = np.linalg.inv(M)
    A = np.zeros((P, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -Minv @ Kg
    B = np.zeros((P, 2 * n, n))
    B[:, n:, :] = Minv
    return A, B


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple:
    """Zero-order-hold discretization ``(Ad, Bd)`` (batched) from one matrix exponential of
    the block matrix ``[[A, B], [0, 0]] * dt`` (equals ``control.c2d(..., 'zoh')``)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    single = A.ndim == 2
    if single:
        A, B = A[None], B[None]
    P, ns, m = B.shape
    blk = np.zeros((P, ns + m, ns + m))
    blk[:, :ns, :ns] = A * dt
    blk[:, :ns, ns:] = B * dt
    E = scipy.linalg.expm(blk)
    Ad, Bd = E[:, :ns, :ns], E[:, :ns, ns:]
    return (Ad[0], Bd[0]) if single else (Ad, Bd)


def linearize(dyn, poses, dt: float, rotor_inertia=None, eps: float = 1e-6) -> Linearization:
    """Linearize ``dyn`` (anything with ``mass_matrix(q)`` and ``gravity_torques(q)``) at each
    row of ``poses``, adding ``rotor_inertia`` to the diagonal of M, and discretize with ZOH.

    Velocity terms are left out: along a primary trajectory of robot speed they changed the
    spectral radius by ~1e-3 (measured), while gravity stiffness decides torso stability."""
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    P, n = poses.shape
    ri = np.zeros(n) if rotor_inertia is None else np.asarray(rotor_inertia, dtype=float)
    M = np.empty((P, n, n))
    Kg = np.empty((P, n, n))
    for p, q in enumerate(poses):
        Mq = np.asarray(dyn.mass_matrix(q), dtype=float)
        M[p] = 0.5 * (Mq + Mq.T) + np.diag(ri)
        Kg[p] = gravity_stiffness(dyn, q, eps)
    A, B = plant_matrices(M, Kg)
    Ad, Bd = zoh(A, B, dt)
    return Linearization(poses=poses, M=M, Kg=Kg, A=A, B=B, dt=float(dt), Ad=Ad, Bd=Bd)


def feedback_matrix(lin: Linearization, kp, kd, active, c: float) -> np.ndarray:
    """Feedback rows ``K = [Kp - c Kg, Kd]`` of the actuated joints, (P, na, 2n)."""
    n = lin.n
    active = np.asarray(active, dtype=int)
    P = lin.M.shape[0]
    K = np.zeros((P, n, 2 * n))
    K[:, :, :n] = np.diag(np.asarray(kp, dtype=float)) - c * lin.Kg
    K[:, :, n:] = np.diag(np.asarray(kd, dtype=float))
    return K[:, active, :]


@dataclass
class ClosedLoop:
    """Closed loop of one gain set, batched over poses.

    ``A`` (P, Ns, Ns) is the tick map (``discrete``) or the continuous closed-loop matrix;
    the loop of actuated joint ``a`` broken at its controller output has input column
    ``E[:, :, a]`` and output row ``C[:, a, :]``, so that ``C (x I - A)^-1 E`` is the
    complementary sensitivity ``T = L / (1 + L)`` of that loop.
    """

    A: np.ndarray
    E: np.ndarray
    C: np.ndarray
    discrete: bool
    dt: float
    n: int
    active: np.ndarray


def closed_loop(lin: Linearization, kp, kd, active, delay_ticks: int = 0, c: float = 0.0,
                sampling: str = "zoh") -> ClosedLoop:
    """Build the closed loop: ZOH plant, N-tick delay line, ``u = -K x_delayed``; or, for
    ``sampling='continuous'`` (PD inside the integrator, no delay), ``A - B K``."""
    n = lin.n
    active = np.asarray(active, dtype=int)
    na = active.size
    K = feedback_matrix(lin, kp, kd, active, c)            # (P, na, 2n)
    P = K.shape[0]
    if sampling == "continuous":
        if delay_ticks:
            raise ValueError("continuous sampling has no delay")
        Bact = lin.B[:, :, active]
        A = lin.A - Bact @ K
        return ClosedLoop(A=A, E=Bact, C=K, discrete=False, dt=lin.dt, n=n, active=active)
    Bact = lin.Bd[:, :, active]
    N = int(delay_ticks)
    if N == 0:
        A = lin.Ad - Bact @ K
        return ClosedLoop(A=A, E=Bact, C=K, discrete=True, dt=lin.dt, n=n, active=active)
    ns = 2 * n + N * na
    A = np.zeros((P, ns, ns))
    A[:, :2 * n, :2 * n] = lin.Ad
    last = 2 * n + (N - 1) * na
    A[:, :2 * n, last:last + na] = Bact                       # oldest torque drives the plant
    A[:, 2 * n:2 * n + na, :2 * n] = -K                       # newest torque from this tick's state
    for j in range(1, N):
        r = 2 * n + j * na
        A[:, r:r + na, r - na:r] = np.eye(na)
    E = np.zeros((P, ns, na))
    E[:, 2 * n:2 * n + na, :] = np.eye(na)
    C = np.zeros((P, na, ns))
    C[:, :, :2 * n] = K
    return ClosedLoop(A=A, E=E, C=C, discrete=True, dt=lin.dt, n=n, active=active)
