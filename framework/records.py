"""Typed records that plugin hooks return.

They are plain frozen dataclasses so that the host can list, validate and document what every
plugin contributes without importing anything else of the plugin.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

#: Kinds of node, shown by ``secact plugins``; ``secact replay`` replaces the ``source`` nodes
#: by default.
NODE_KINDS = ("source", "technique", "estimator", "driver", "sink", "filter", "emulator")


@dataclass(frozen=True)
class PortSpec:
    """One typed port of a node.

    ``msg_type`` is an lcm-gen generated class (for example
    :class:`secact.msgs.joint_state_t`). An input with ``optional=True`` may be left unbound in
    a graph; the node then sees ``None`` for it. An input with ``every=True``, when it is read
    from another process outside lockstep (where only the newest message would be read), gets
    the list of every message that came since the node's last tick, oldest first (at most
    256; ``[]`` when none came): a driver's session rule must see an interleaved stream, not
    only whichever message came last. Elsewhere the node sees one message, as for any port.
    """

    msg_type: type
    doc: str = ""
    optional: bool = False
    every: bool = False

    @property
    def type_name(self) -> str:
        """The LCM type name, e.g. ``secact.msgs.joint_state_t``."""
        mod = self.msg_type.__module__.rsplit(".", 1)[0]
        return f"{mod}.{self.msg_type.__name__}"


@dataclass(frozen=True)
class NodeType:
    """A node type contributed by a plugin.

    ``cls`` is a subclass of :class:`secact.node.Node`. ``params_schema`` is a JSON schema
    (draft 2020-12) for the node's ``params`` mapping; the graph loader validates every node
    against it before anything starts, so ``additionalProperties: false`` is recommended.
    ``inputs`` and ``outputs`` map port names to :class:`PortSpec`.
    """

    name: str
    cls: type
    kind: str
    params_schema: Mapping[str, Any]
    inputs: Mapping[str, PortSpec] = field(default_factory=dict)
    outputs: Mapping[str, PortSpec] = field(default_factory=dict)
    doc: str = ""

    def __post_init__(self):
        if self.kind not in NODE_KINDS:
            raise ValueError(f"node type {self.name!r}: kind {self.kind!r} is not one of {NODE_KINDS}")


@dataclass(frozen=True)
class SimulatorBackend:
    """A simulator backend contributed by a plugin.

    ``create(model, overrides=None, *, q0=None, qd0=None, **options)`` returns a
    :class:`secact.simulator.Simulator` for a :class:`secact.model.RobotModel` and
    :class:`secact.simulator.SimOverrides` (``None``: the defaults), starting at joint positions
    ``q0`` and velocities ``qd0`` (model order; default zeros); ``options`` are the backend's
    own keyword options (solver settings ...). A graph's nodes call ``create(model, overrides)``.
    ``available()`` says whether its dependencies are importable, so an optional backend can be
    listed without being usable; ``why_unavailable`` then explains how to install it.

    What the backend declares for the conformance suite (:mod:`secact.testing.conformance`):
    ``options`` maps a check's name to the keyword options the suite passes to ``create`` for
    that check (e.g. ``{"precise": {"newton_tolerance": 1e-10}}``), ``tolerances`` maps a
    tolerance's name to the backend's value; a name left out gets the suite's default
    (``secact.testing.conformance.DEFAULT_OPTIONS`` / ``DEFAULT_TOLERANCES``, which lists the
    names). The host rejects names the suite does not know.
    """

    name: str
    create: Callable[..., Any]
    doc: str = ""
    available: Callable[[], bool] = lambda: True
    why_unavailable: str = ""
    options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    tolerances: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CliCommand:
    """A ``secact`` sub-command contributed by a plugin.

    ``add_arguments(parser)`` fills an ``argparse.ArgumentParser``; ``run(args, registry)``
    performs the command and returns its exit code.
    """

    name: str
    help: str
    add_arguments: Callable[[Any], None]
    run: Callable[[Any, Any], int]
    description: str = ""
