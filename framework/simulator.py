"""Backend-neutral simulator interface.

A backend (for example ``secact.plugins.sim_exudyn``) builds a :class:`Simulator` from a
:class:`secact.model.RobotModel` and :class:`SimOverrides`; graphs pick the backend by name.

Control law applied at every non-passive joint i (SI units, model joint order)::

    tau_motor_i = tau_ff_i + kp_i (q_target_i - q_i) + kd_i (qd_target_i - qd_i)
    tau_friction_i = -coulomb_i tanh(qd_i / v_s) - viscous_i qd_i      (if overrides.friction)
    tau_applied_i = tau_motor_i + tau_friction_i

plus the generalized force ``tau_ext`` and external link forces. Passive joints have no PD,
no rotor inertia and no friction. Rotor inertia (reflected at the joint) adds to the diagonal
of the mass matrix when ``overrides.rotor_inertia``.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from secact.model import RobotModel, RobotModelError
from secact.namematch import select

Scale = Union[float, Mapping[str, float]]


class SimulationDiverged(RuntimeError):
    """The simulated state became non-finite or absurd. The message names the joint, the
    simulated time and the value. The simulator is left unusable until ``restore_state`` or
    ``set_state`` is called (never silently reset)."""


@dataclass
class Payload:
    """A rigid body rigidly attached to ``link`` (a body or a merged link name): ``mass`` [kg],
    ``com`` (3,) in the link frame, ``inertia`` (3x3) about its COM in the link frame."""

    link: str
    mass: float
    com: Sequence[float] = (0.0, 0.0, 0.0)
    inertia: Any = field(default_factory=lambda: np.zeros((3, 3)))
    name: str = ""


@dataclass
class SimOverrides:
    """How the simulated robot differs from the nominal model.

    ``mass_scale`` / ``inertia_scale``: a factor for every link, or a mapping
    ``{link_name_or_fnmatch_pattern: factor}`` (later patterns win; unmatched links keep 1).
    Masses are scaled about the link's own COM (the COM does not move). ``gravity`` is the world
    gravity vector. ``payloads`` are extra bodies fixed to links. ``rotor_inertia`` and
    ``friction`` switch the hardware's reflected rotor inertia and joint friction on or off.
    ``saturate``: clip the actuator torque (``tau_motor``) at the joints' effort limits (see the
    backend for how that interacts with its implicit PD). ``coulomb_velocity`` is the velocity
    scale [rad/s] of the smooth (tanh) Coulomb friction.
    """

    mass_scale: Scale = 1.0
    inertia_scale: Scale = 1.0
    gravity: Sequence[float] = (0.0, 0.0, -9.81)
    payloads: Sequence[Payload] = ()
    rotor_inertia: bool = True
    friction: bool = True
    saturate: bool = False
    coulomb_velocity: float = 0.01

    def link_factor(self, which: str, link_names: Sequence[str], source: Scale) -> dict:
        """``{link: factor}`` for every name in ``link_names`` from ``source`` (a float or a
        pattern mapping); a pattern that matches no link is a :class:`RobotModelError`."""
        if not isinstance(source, Mapping):
            return {n: float(source) for n in link_names}
        out = {n: 1.0 for n in link_names}
        for pat, f in source.items():
            hits = [link_names[i] for i in select(pat, link_names)]
            if not hits:
                raise RobotModelError(f"SimOverrides.{which}: pattern {pat!r} matches no link "
                                      f"(links: {', '.join(link_names)})")
            for h in hits:
                out[h] = float(f)
        return out


@dataclass
class SimState:
    """Opaque full simulator state for :meth:`Simulator.save_state` / ``restore_state``.

    ``time``, ``q``, ``qd`` are readable; ``data`` holds backend-specific internals (integrator
    history, commands) needed to continue bit-exactly.
    """

    time: float
    q: np.ndarray
    qd: np.ndarray
    data: Any = None


class Simulator(ABC):
    """One simulated robot, stepped one step per call.

    Commands (gains, targets, feedforward, passive mask, external forces) persist until changed.
    All vectors have length ``dof`` in model joint order; getters return copies.
    """

    model: RobotModel
    overrides: SimOverrides

    # ---------------------------------------------------------------- structure
    @property
    def dof(self) -> int:
        """Number of independent joints."""
        return self.model.dof

    @property
    def joint_names(self) -> list:
        """Joint names in model order."""
        return self.model.joint_names

    @property
    @abstractmethod
    def time(self) -> float:
        """Simulated time [s]."""

    # ---------------------------------------------------------------- commands
    @abstractmethod
    def set_gains(self, kp, kd) -> None:
        """PD gains per joint (scalars broadcast). Passive joints ignore them."""

    @abstractmethod
    def set_targets(self, q, qd=None) -> None:
        """Position and velocity targets (qd defaults to zeros)."""

    @abstractmethod
    def set_feedforward(self, tau) -> None:
        """Feedforward actuator torque per joint."""

    @abstractmethod
    def set_passive(self, mask) -> None:
        """Boolean mask: passive joints get no PD, no rotor inertia, no friction (feedforward and
        generalized forces still act)."""

    @abstractmethod
    def set_external_force(self, link: str, force, point=(0.0, 0.0, 0.0), torque=(0.0, 0.0, 0.0)) -> None:
        """World-frame ``force`` [N] at ``point`` (link frame of ``link``) plus world-frame
        ``torque`` [Nm]; replaces any previous external force on that link."""

    @abstractmethod
    def clear_external_forces(self) -> None:
        """Remove every external link force."""

    @abstractmethod
    def set_generalized_force(self, tau_ext) -> None:
        """Extra joint-space torque, applied from now on until changed."""

    # ---------------------------------------------------------------- stepping and state
    @abstractmethod
    def step(self, dt: float) -> None:
        """Advance exactly one integration step of ``dt`` seconds. Raises
        :class:`SimulationDiverged` if the state becomes non-finite or absurd."""

    @property
    @abstractmethod
    def q(self) -> np.ndarray:
        """Joint positions (copy)."""

    @property
    @abstractmethod
    def qd(self) -> np.ndarray:
        """Joint velocities (copy)."""

    @property
    @abstractmethod
    def qdd(self) -> np.ndarray:
        """Joint accelerations of the last step (copy)."""

    @property
    @abstractmethod
    def tau_applied(self) -> np.ndarray:
        """Torque the drive train applied at each joint during the last step: ``tau_motor +
        tau_friction`` (see module docstring), evaluated at the end-of-step state (copy)."""

    @property
    @abstractmethod
    def tau_motor(self) -> np.ndarray:
        """Actuator torque (PD + feedforward, saturated if enabled) of the last step (copy)."""

    @abstractmethod
    def set_state(self, q, qd=None) -> None:
        """Set positions and velocities (accelerations are recomputed); time is kept."""

    @abstractmethod
    def save_state(self) -> SimState:
        """Full state, time included; ``restore_state`` continues bit-exactly from it."""

    @abstractmethod
    def restore_state(self, state: SimState) -> None:
        """Restore a state from :meth:`save_state` (commands included)."""

    # ---------------------------------------------------------------- kinematics and dynamics
    @abstractmethod
    def link_pose(self, link: str) -> tuple:
        """World ``(R 3x3, p 3)`` of ``link`` (merged links included) at the current state."""

    @abstractmethod
    def link_jacobian(self, link: str, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """(6, dof) world-frame Jacobian of ``point`` (link frame), rows linear then angular."""

    @abstractmethod
    def mass_matrix(self, q=None) -> np.ndarray:
        """Joint-space mass matrix of the simulated (overridden) model at ``q`` (default: the
        current q), including reflected rotor inertia of non-passive joints if enabled."""

    @abstractmethod
    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """Joint torques that produce ``qdd`` at ``(q, qd)`` on the simulated model (gravity and
        rotor inertia included; no PD, no friction, no external forces)."""

    def gravity_torques(self, q) -> np.ndarray:
        """Torques that hold the simulated robot still at ``q`` against gravity."""
        z = np.zeros(self.dof)
        return self.inverse_dynamics(q, z, z)


__all__ = ["Payload", "SimOverrides", "SimState", "SimulationDiverged", "Simulator"]
