"""Records of the stability check: what a node declares (:class:`LoopSpec`) and what the check
demands (:class:`Thresholds`, :data:`THRESHOLDS_SCHEMA`)."""
from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, fields
from typing import Any, Callable, Mapping, Optional, Union

import numpy as np

LOOP_KINDS = ("simulation", "hardware")
GRAVITY_COMPENSATION = ("none", "measured", "feedforward")
SAMPLING = ("zoh", "continuous")


def _rest_pose(model, n: int) -> np.ndarray:
    """Zero clipped into ``model``'s joint ranges (when it has them), as one row."""
    q = np.zeros(n)
    lower, upper = getattr(model, "lower", None), getattr(model, "upper", None)
    if lower is not None and upper is not None and np.shape(lower) == (n,) == np.shape(upper):
        q = np.clip(q, np.asarray(lower, dtype=float), np.asarray(upper, dtype=float))
    return q[None, :]


@dataclass(frozen=True, eq=False)
class LoopSpec:
    """One feedback loop a node closes, as the stability check sees it.

    The loop is the PD law ``tau = Kp (q_ref - q) + Kd (qd_ref - qd)`` (plus optional gravity
    compensation) acting on the rigid-body model of ``model`` with ``overrides``, linearized at
    each of ``poses``.

    Attributes:
        name: loop name, unique within a graph (e.g. ``"ff.sim"``, ``"driver.hardware"``).
        node: name of the node that closes it.
        kind: ``"simulation"`` (a technique's simulated robot; tuned by :func:`tune_loops`) or
            ``"hardware"`` (the robot's own tracking loop; checked, never tuned).
        model: the :class:`secact.model.RobotModel` whose dynamics the loop acts on.
        overrides: :class:`secact.simulator.SimOverrides` of the simulated robot, or ``None``.
        kp, kd: per-joint gains (length ``model.dof``) [N m/rad, N m s/rad].
        rotor_inertia: reflected rotor inertia added to the diagonal of M(q) (zeros for a
            simulation that models none; ``model.rotor_inertia`` for the hardware). Ignored on
            passive joints, which have no motor.
        passive: boolean mask of joints that carry no actuator at all (SIL); their gains are
            ignored (treated as zero) and they have no loop of their own.
        delay_ticks: transport delay between the measured state and the torque it produces, in
            ticks: 0 inside one simulation, >= 1 for anything that crosses the bus.
        gravity_compensation: ``"measured"`` (G(q) of the measured state: cancels the gravity
            stiffness, with the loop's delay), ``"feedforward"`` (G at the *planned* pose: does
            not cancel the gravity stiffness) or ``"none"``.
        poses: array (P x dof) of poses sampled along the primary trajectory, or a callable
            returning one (called as ``poses(n)`` with the wanted count if it takes an argument,
            else ``poses()``). ``None`` means "the motion this loop follows": the pre-run check
            (``secact check`` / ``run`` / ``tune``, :func:`secact.precheck.collect_loops`) gives
            the loop the poses of another loop on the same robot that declares them, else those
            of a source's :meth:`secact.node.Node.primary_poses`; only when there are none (and
            when :func:`check_loops` is called directly) is it the zero pose alone.
        rate_hz: the loop's control rate.
        gravity_held: boolean mask of passive joints whose gravity torque the node compensates
            from the state (SIL's ``gravity_hold``); default none.
        sampling: ``"zoh"`` (default: the PD law is evaluated once per tick and held, as a node
            computing torques does) or ``"continuous"`` (the PD acts inside the simulator's
            integrator, e.g. exudyn's built-in joint PD; requires ``delay_ticks == 0``; the tick
            map is then the exact flow of the continuous closed loop).
    """

    name: str
    node: str
    kind: str
    model: Any
    kp: Any
    kd: Any
    overrides: Any = None
    rotor_inertia: Any = None
    passive: Any = None
    delay_ticks: int = 0
    gravity_compensation: str = "none"
    poses: Union[np.ndarray, Callable[..., np.ndarray], None] = None
    rate_hz: float = 1000.0
    sampling: str = "zoh"
    gravity_held: Any = None

    def __post_init__(self):
        n = int(self.model.dof)
        where = f"loop '{self.name}' (node '{self.node}')"
        if self.kind not in LOOP_KINDS:
            raise ValueError(f"{where}: kind {self.kind!r} is not one of {LOOP_KINDS}")
        if self.gravity_compensation not in GRAVITY_COMPENSATION:
            raise ValueError(f"{where}: gravity_compensation {self.gravity_compensation!r} is not "
                             f"one of {GRAVITY_COMPENSATION}")
        if self.sampling not in SAMPLING:
            raise ValueError(f"{where}: sampling {self.sampling!r} is not one of {SAMPLING}")
        if int(self.delay_ticks) != self.delay_ticks or self.delay_ticks < 0:
            raise ValueError(f"{where}: delay_ticks must be an integer >= 0, got {self.delay_ticks!r}")
        if self.sampling == "continuous" and self.delay_ticks:
            raise ValueError(f"{where}: sampling 'continuous' (PD inside the integrator) has no "
                             f"transport delay; got delay_ticks={self.delay_ticks}")
        if not (self.rate_hz > 0 and math.isfinite(self.rate_hz)):
            raise ValueError(f"{where}: rate_hz must be a positive number, got {self.rate_hz!r}")

        def vec(value, what, default, dtype=float):
            a = np.array(default if value is None else value, dtype=dtype)
            if a.ndim == 0:
                a = np.full(n, a, dtype=dtype)
            if a.shape != (n,):
                raise ValueError(f"{where}: {what} must have {n} entries (one per joint of "
                                 f"'{getattr(self.model, 'name', 'model')}'), got shape {a.shape}")
            a.setflags(write=False)
            return a

        # Frozen dataclass: normalise the arrays once, here, so every consumer sees (dof,) arrays.
        object.__setattr__(self, "kp", vec(self.kp, "kp", 0.0))
        object.__setattr__(self, "kd", vec(self.kd, "kd", 0.0))
        object.__setattr__(self, "rotor_inertia", vec(self.rotor_inertia, "rotor_inertia", 0.0))
        object.__setattr__(self, "passive", vec(self.passive, "passive", False, dtype=bool))
        object.__setattr__(self, "gravity_held", vec(self.gravity_held, "gravity_held", False, dtype=bool))
        object.__setattr__(self, "delay_ticks", int(self.delay_ticks))
        object.__setattr__(self, "rate_hz", float(self.rate_hz))

    @property
    def joint_names(self) -> list:
        """The model's joint names."""
        return list(self.model.joint_names)

    @property
    def dt(self) -> float:
        """Tick length [s]."""
        return 1.0 / self.rate_hz

    def pose_array(self, n_poses: Optional[int] = None) -> np.ndarray:
        """The loop's poses as a (P x dof) array, evenly subsampled (first and last kept) to at
        most ``n_poses`` rows; without poses, the zero pose clipped into the joint ranges (a
        robot cannot stand at a zero its limits exclude)."""
        p = self.poses
        if callable(p):
            try:
                takes_n = any(prm.kind in (prm.POSITIONAL_ONLY, prm.POSITIONAL_OR_KEYWORD, prm.VAR_POSITIONAL)
                              for prm in inspect.signature(p).parameters.values())
            except (TypeError, ValueError):
                takes_n = False
            p = p(n_poses) if (takes_n and n_poses) else p()
        n = int(self.model.dof)
        arr = _rest_pose(self.model, n) if p is None else np.atleast_2d(np.asarray(p, dtype=float))
        if arr.ndim != 2 or arr.shape[1] != n or arr.shape[0] == 0:
            raise ValueError(f"loop '{self.name}': poses must be a (P x {n}) array, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"loop '{self.name}': poses contain NaN or inf")
        if n_poses and arr.shape[0] > n_poses:
            idx = np.unique(np.round(np.linspace(0, arr.shape[0] - 1, n_poses)).astype(int))
            arr = arr[idx]
        return arr

    def with_gains(self, kp=None, kd=None) -> "LoopSpec":
        """A copy with other gains (``None`` keeps the current ones)."""
        import dataclasses
        return dataclasses.replace(self, kp=self.kp if kp is None else kp,
                                   kd=self.kd if kd is None else kd)


#: JSON schema (draft 2020-12) of a graph's ``checks.stability`` section.
THRESHOLDS_SCHEMA: Mapping[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "checks.stability",
    "description": "Thresholds of the pre-deployment loop-stability check (every loop, joint "
                   "and sampled pose must meet them).",
    "type": "object",
    "additionalProperties": False,
    "properties": {
        "enabled": {"type": "boolean", "default": True,
                    "description": "run the check (secact run refuses a failing graph)"},
        "min_gain_margin_db": {"type": "number", "minimum": 0, "default": 6.0,
                               "description": "minimum gain margin per joint loop [dB] (up or down)"},
        "min_phase_margin_deg": {"type": "number", "minimum": 0, "maximum": 180, "default": 30.0,
                                 "description": "minimum phase margin per joint loop [deg]"},
        "min_damping": {"type": "number", "minimum": -1, "maximum": 1, "default": 0.05,
                        "description": "minimum damping ratio of the closed-loop modes"},
        "max_spectral_radius": {"type": "number", "exclusiveMinimum": 0, "default": 1.0,
                                "description": "largest allowed closed-loop pole magnitude"},
        "n_poses": {"type": "integer", "minimum": 1, "default": 50,
                    "description": "poses sampled along the primary trajectory"},
    },
}


@dataclass(frozen=True)
class Thresholds:
    """What every loop must meet at every sampled pose.

    Attributes:
        min_gain_margin_db: smallest gain change (up or down, whichever is nearer) that would
            destabilize a joint's loop, with the other loops closed [dB].
        min_phase_margin_deg: smallest phase lag at a gain crossover that would destabilize it.
        min_damping: minimum damping ratio of the closed-loop modes of actuated joints.
        max_spectral_radius: largest allowed closed-loop pole magnitude (1 = marginal).
        n_poses: poses sampled along the primary trajectory.
        enabled: whether the check runs at all (a graph may switch it off).
    """

    min_gain_margin_db: float = 6.0
    min_phase_margin_deg: float = 30.0
    min_damping: float = 0.05
    max_spectral_radius: float = 1.0
    n_poses: int = 50
    enabled: bool = True

    @classmethod
    def from_dict(cls, data: Optional[Mapping[str, Any]]) -> "Thresholds":
        """Thresholds from a graph's ``checks.stability`` mapping (missing keys take defaults).

        Validates against :data:`THRESHOLDS_SCHEMA` and raises ``ValueError`` naming the key."""
        data = dict(data or {})
        try:
            import jsonschema
        except ImportError:  # pragma: no cover - jsonschema is a dependency
            jsonschema = None
        if jsonschema is not None:
            errors = sorted(jsonschema.Draft202012Validator(THRESHOLDS_SCHEMA).iter_errors(data),
                            key=lambda e: list(e.path))
            if errors:
                e = errors[0]
                key = "".join(f".{p}" for p in e.path)
                raise ValueError(f"checks.stability{key}: {e.message}")
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"checks.stability: unknown key(s) {sorted(unknown)}; expected "
                             f"{sorted(known)}")
        return cls(**data)

    def as_dict(self) -> dict:
        """The thresholds as a plain mapping (the ``checks.stability`` form)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def simulation_loop(name: str, node: str, model, kp, kd, *, overrides=None, passive=None,
                    delay_ticks: int = 0, gravity_compensation: str = "none", poses=None,
                    rate_hz: float = 1000.0, sampling: str = "zoh") -> LoopSpec:
    """A technique's simulated loop. Its rotor inertia follows the simulator's: the model's
    reflected rotor inertia on non-passive joints when ``overrides`` is ``None`` or has
    ``rotor_inertia=True`` (the :class:`secact.simulator.SimOverrides` default), else none."""
    n = int(model.dof)
    pas = np.zeros(n, dtype=bool) if passive is None else np.asarray(passive, dtype=bool)
    with_rotor = overrides is None or bool(getattr(overrides, "rotor_inertia", False))
    ri = np.where(pas, 0.0, np.asarray(model.rotor_inertia, dtype=float)) if with_rotor else np.zeros(n)
    return LoopSpec(name=name, node=node, kind="simulation", model=model, overrides=overrides, kp=kp, kd=kd,
                    rotor_inertia=ri, passive=pas, delay_ticks=delay_ticks,
                    gravity_compensation=gravity_compensation, poses=poses, rate_hz=rate_hz, sampling=sampling)


def hardware_loop(name: str, node: str, model, *, kp=None, kd=None, delay_ticks: int = 1,
                  gravity_compensation: str = "none", poses=None, rate_hz: float = 1000.0) -> LoopSpec:
    """The robot's own tracking loop: hardware gains (default ``model.hw_kp`` / ``hw_kd``),
    reflected rotor inertia, at least one tick of delay."""
    return LoopSpec(name=name, node=node, kind="hardware", model=model, overrides=None,
                    kp=model.hw_kp if kp is None else kp, kd=model.hw_kd if kd is None else kd,
                    rotor_inertia=model.rotor_inertia, delay_ticks=delay_ticks,
                    gravity_compensation=gravity_compensation, poses=poses, rate_hz=rate_hz)
