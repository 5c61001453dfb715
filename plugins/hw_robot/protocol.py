"""The robot protocol: channels, types and the checks both ends apply.

The full description for a lab writing the bridge on the robot's real-time PC is the plugin's
``README.md``; this module holds the constants and the validation code shared by the driver and
the emulator, so that both ends of the protocol check messages the same way.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from secact.msgs import joint_command_t, joint_state_t, node_status_t

#: Default channel names (graph-local; a graph's ``channel_prefix`` is prepended on the wire).
COMMAND_CHANNEL = "ROBOT_COMMAND"   #: joint_command_t, driver -> robot, every tick
STATE_CHANNEL = "ROBOT_STATE"       #: joint_state_t, robot -> driver, every tick
ESTOP_CHANNEL = "ROBOT_ESTOP"       #: node_status_t, e-stop button/bridge -> driver
TRUTH_CHANNEL = "ROBOT_PUSH_TRUTH"  #: external_force_t, emulator only (ground truth)

#: ``node_status_t.state`` values that mean "e-stop engaged" on the e-stop channel.
ESTOP_ENGAGED = (node_status_t.HELD, node_status_t.FAULT)


def estop_engaged(msg: node_status_t | None) -> bool:
    """True if an e-stop message says engaged (``state`` HELD or FAULT)."""
    return msg is not None and int(msg.state) in ESTOP_ENGAGED


def check_names(msg, names: Sequence[str]) -> str | None:
    """Why ``msg`` (a joint message) does not match the robot's joints, or ``None`` if it does.

    The protocol is strict: ``n`` equals the robot's DOF and ``names`` equal the robot model's
    joint names in model order (no subsets, no reordering), so a mis-wired bridge is caught at
    the first message instead of driving the wrong joint.
    """
    n = len(names)
    if int(msg.n) != n:
        return f"has {msg.n} joints, robot has {n}"
    arrays = {"names": msg.names}
    for f in ("q", "qd", "tau", "tau_ff"):
        if hasattr(msg, f):
            arrays[f] = getattr(msg, f)
    for f, a in arrays.items():
        if len(a) != n:
            return f"field {f} has {len(a)} entries, n = {n}"
    if list(msg.names) != list(names):
        bad = next(i for i, (a, b) in enumerate(zip(msg.names, names)) if a != b)
        return f"joint {bad} is {msg.names[bad]!r}, expected {names[bad]!r} (model order)"
    return None


def finite(*arrays) -> bool:
    """True if every value of every array is finite."""
    return all(bool(np.all(np.isfinite(np.asarray(a, dtype=float)))) for a in arrays)


class SessionGate:
    """The session rule of both ends (README "Who may command"): follow one publisher session
    at a time; within it the sequence number must grow; a new session is admitted once the
    followed one has sent nothing for ``silence_s`` (or released the robot), unless it
    interleaved: a session refused while the followed one was still sending (the followed one
    spoke again after the refusal) is a rogue, not a restarted source, and never takes over.
    """

    #: How many refused sessions are remembered (random session ids must not grow memory).
    MAX_REMEMBERED = 4096

    def __init__(self, silence_s: float):
        self.silence_s = float(silence_s)
        self.session = None
        self.last_seq = 0
        self.last_time = None
        self.pending: dict[int, None] = {}    # refused since the followed one last spoke
        self.rogue: dict[int, None] = {}      # refused, and the followed one spoke after it

    @classmethod
    def _remember(cls, d: dict, session: int) -> None:
        d[session] = None
        if len(d) > cls.MAX_REMEMBERED:
            d.pop(next(iter(d)))

    def followed_spoke(self) -> None:
        """The followed session sent a valid message: who was refused meanwhile interleaved."""
        if self.pending:
            for s in self.pending:
                self._remember(self.rogue, s)
            self.pending.clear()

    def release(self) -> None:
        """The followed session handed over explicitly: anyone may take over."""
        self.session = None
        self.pending.clear()
        self.rogue.clear()

    def may_take_over(self, session: int, silent: bool) -> bool:
        """Whether ``session`` (not the followed one) may take over now; remembers a refusal."""
        if session not in self.rogue and (self.session is None or silent):
            return True
        if session not in self.rogue:
            self._remember(self.pending, session)
        return False

    def admit(self, msg, now: float) -> str | None:
        """``None`` if ``msg`` may be used (and remember it), else the counter to bump:
        ``replayed`` or ``foreign_session``."""
        s, seq = int(msg.session), int(msg.seq)
        if s != self.session:
            silent = self.last_time is None or now - self.last_time > self.silence_s + 1e-9
            if not self.may_take_over(s, silent):
                return "foreign_session"
            self.session, self.last_seq = s, 0
            self.pending.clear()
        elif seq <= self.last_seq:
            return "replayed"
        if self.pending:   # (the common case, nobody refused, without a call)
            self.followed_spoke()
        self.last_seq, self.last_time = seq, now
        return None


def hold_command() -> joint_command_t:
    """The empty command (``n = 0``): "no target, hold where you are" (robot side)."""
    m = joint_command_t()
    m.n, m.names, m.q, m.qd, m.tau_ff = 0, [], [], [], []
    m.n_gains, m.kp, m.kd = 0, [], []
    return m


__all__ = ["COMMAND_CHANNEL", "SessionGate", "ESTOP_CHANNEL", "ESTOP_ENGAGED", "STATE_CHANNEL", "TRUTH_CHANNEL",
           "check_names", "estop_engaged", "finite", "hold_command", "joint_state_t"]
