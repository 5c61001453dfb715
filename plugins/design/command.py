"""``secact design ROBOT MOTION``: the graphs (baseline and techniques) for a robot and a
primary motion, every choice made by a stated rule and printed with the figures that verified
it (see :mod:`.analysis` and :mod:`.search` for the rules)."""
from __future__ import annotations

import json
import math
import shutil
import time
from pathlib import Path

import numpy as np
import yaml

from secact.errors import ConfigError, ConfigErrors, located

from .analysis import analyse_motion, primary_ramps
from .evaluate import run_graph
from .graphs import write_graph
from .search import AMPLIFICATION, BISECT_RATIO, MAX_RAISES, PUSH_AMPLIFICATION, Designer

TECHNIQUES = ("sil", "ff", "eigen")


def add_arguments(p) -> None:
    """The command's arguments."""
    p.add_argument("robot", help="robot file (YAML or URDF with hardware data)")
    p.add_argument("motion", help="primary motion (keyframes .yaml, recorded .csv/.npz)")
    p.add_argument("--technique", choices=[*TECHNIQUES, "all"], default="all")
    p.add_argument("--primary", nargs="+", metavar="JOINT",
                   help="primary joints (names or fnmatch patterns) instead of those the motion moves")
    p.add_argument("-o", "--output", metavar="DIR", default=".",
                   help="directory the graphs are written to (default: here)")
    p.add_argument("--name", metavar="PREFIX",
                   help="graph name prefix (default: the motion file's stem); graphs are "
                   "PREFIX_baseline.yaml, PREFIX_sil.yaml, ...")
    p.add_argument("--motion-param", action="append", default=[], metavar="KEY=JSON",
                   help="a motion-file param for the source, the technique and the analysis, e.g. "
                   "names='{\"waist_yaw\": \"waist_yaw_joint\"}' (repeatable)")
    p.add_argument("--bound", type=float, default=0.05, metavar="RAD",
                   help="primary joints' RMS tracking error bound (default 0.05 rad)")
    p.add_argument("--zeta", type=float, default=None,
                   help="damping ratio of every low-gain or passive mode (default: the smallest "
                   "of 0.2/0.3/0.4/0.5/0.7/1 whose low-gain loop passes the check)")
    p.add_argument("--amplification", metavar="A,B,..", default=None,
                   help="mass/inertia factors (with a push scenario: push scales) tried in order, "
                   "up to the first that cannot be designed (bisected below it while the motion "
                   "still grew; the one with the largest secondary motion is kept); default: 1 "
                   "and 1.5 times the powers of 2 up to the ladder's safety ceiling (push scales: "
                   "the same / 8)")
    p.add_argument("--scenario", metavar="FILE",
                   help="a push scenario (pushes on the emulated robot, the estimator, objects "
                   "the simulation holds; see secact.plugins.design.scenario): the graphs are "
                   "the whole experiment and the push's scale is the amplification")
    p.add_argument("--max-raises", type=int, default=MAX_RAISES, metavar="N",
                   help="how often a failing joint's gains (or passive damping) may be doubled in "
                   f"simulation (default {MAX_RAISES})")


def _floats(text: str, what: str) -> tuple:
    try:
        vals = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"{what}: expected comma-separated numbers, got {text!r}", None) from None
    if not vals or any(v <= 0 for v in vals):
        raise ConfigError(f"{what}: expected positive numbers, got {text!r}", None)
    return vals


def motion_params(items) -> dict:
    """``KEY=JSON`` items as a mapping (a value that is not JSON is a string), each checked
    against the motion sources' schema: an unknown key or a value of the wrong kind is
    refused naming the item (it surfaced as a TypeError of load_motion, or a misread)."""
    import jsonschema
    from secact.errors import did_you_mean
    from secact.plugins.sources.motion import MOTION_PARAMS
    out = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"--motion-param: expected KEY=VALUE, got {item!r}", None)
        if key not in MOTION_PARAMS:
            raise ConfigError(f"--motion-param {item!r}: no motion param {key!r}"
                              f"{did_you_mean(key, MOTION_PARAMS)}", "secact design")
        try:
            out[key] = json.loads(val)
        except json.JSONDecodeError:
            # YAML's flow form too ({a: 0.1}), as a graph file and the sources' hints write it
            from secact.yamlsrc import safe_load
            try:
                out[key] = safe_load(val, "--motion-param")
            except ConfigError:
                out[key] = val
        schema = {k: v for k, v in MOTION_PARAMS[key].items() if not k.startswith("x-")}
        try:
            jsonschema.validate(out[key], schema)
        except jsonschema.ValidationError as exc:
            several = "=" in val   # several KEY=VALUE in one item
            raise ConfigError(f"--motion-param {item!r}: {exc.message}"
                              + (" (give one --motion-param per KEY=VALUE)" if several else ""),
                              "secact design") from None
    return out


def _motion_param_hint(text: str) -> str:
    """The motion sources' suggested fix ``rest: {a: 0.1, b: 0.2}`` (a graph param) as the
    ``--motion-param`` that gives it here, or the general form."""
    import re
    m = re.search(r"rest: \{([^{}]*)\}", text)
    if m:
        pairs = [p.split(":", 1) for p in m.group(1).split(",") if ":" in p]
        try:
            rest = {k.strip(): float(v) for k, v in pairs}
        except ValueError:
            rest = None
        if rest:
            return f"--motion-param rest='{json.dumps(rest)}'"
    return "--motion-param KEY=JSON, e.g. --motion-param rest='{\"joint\": 0.1}'"


def _check_rest_joints(mparams: dict, model) -> None:
    """A ``rest`` for a joint the robot does not have is refused now, naming the option (it
    was refused after the motion analysis, at a candidate graph's line in a deleted file)."""
    from secact.errors import did_you_mean
    for name in (mparams.get("rest") or {}):
        if name not in model.joint_names:
            raise ConfigError(f"--motion-param rest: '{name}' is not a joint of robot "
                              f"'{model.name}'{did_you_mean(name, model.joint_names)}",
                              "secact design")


def inputs_digest(robot: Path, motion: Path, extra=()) -> str:
    """SHA-256 (16 hex digits) of what a design depends on: the robot file, the motion file and
    the design's own code (this package and the tuner); a committed design whose digest differs
    from this is out of date."""
    import hashlib
    import secact.stability.tune as tune
    h = hashlib.sha256()
    files = [Path(robot), Path(motion), *map(Path, extra), Path(tune.__file__),
             *sorted(Path(__file__).parent.glob("*.py"))]
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


def _fmt_top(fig, mask, names, n=3) -> str:
    idx = [i for i in np.argsort(-fig.pp) if mask[i]][:n]
    pris = fig.prismatic if fig.prismatic is not None else np.zeros(len(names), bool)
    # (the header says deg; a prismatic joint's figure carries its own unit)
    return ", ".join(f"{names[i]} {1e3 * fig.pp[i]:.1f} mm" if pris[i] else
                     f"{names[i]} {math.degrees(fig.pp[i]):.2f}" for i in idx)


#: A technique whose most-moving judged joint swings less than this many times the baseline's
#: (plus :data:`NOISE_PP_RAD`, the encoders' own peak to peak) adds no secondary action.
BEYOND_BASELINE = 1.5
NOISE_PP_RAD = math.radians(0.05)


def _beyond_baseline(fig, base, judged, names) -> str | None:
    """A notice when the design of a technique moves the judged joints no more than the
    baseline does (a graph written, but nothing of the technique to see), else ``None``."""
    mask = np.asarray(judged, bool)
    if base is None or base.pp is None or fig.pp is None or not mask.any():
        return None
    ours, theirs = float(np.max(fig.pp[mask])), float(np.max(base.pp[mask]))
    if ours > BEYOND_BASELINE * theirs + NOISE_PP_RAD:
        return None
    j = names[int(np.argmax(np.where(mask, fig.pp, -1.0)))]
    return (f"notice: no secondary action beyond the baseline's: {j} {math.degrees(ours):.2f} "
            f"deg p-p against the baseline's largest {math.degrees(theirs):.2f} deg (under "
            f"{BEYOND_BASELINE:g}x it); the motion drives these joints too little for the "
            f"technique to show (a faster or larger primary motion, or another technique)")


def _refused(log, robot: Path, baseline: Path, why: str, joints) -> int:
    """Say why nothing can be designed on this robot and motion, and what to change; exit 3
    (refused by the stability check), the baseline graph left for `secact check`."""
    from secact.cli import EXIT_REFUSED
    derived = robot.suffix.lower() == ".urdf"
    fix = (f"give {', '.join(joints) if joints else 'the failing joints'} hardware gains that "
           f"pass (hardware.kp / hardware.kd) "
           + (f"in a robot file beside the URDF (the gains now are derived from the model: see "
              f"the warning above)" if derived else f"in {robot.name}")
           + f"; `secact check {baseline}` prints every joint's margins")
    log(f"secact design: nothing designed: {why}.")
    log(f"  to go on: {fix}; or name other primary joints with --primary.")
    return EXIT_REFUSED


def _lower_derived(d, registry, urdf: Path, motion: Path, out: Path, prefix: str, bfig,
                   log) -> tuple | None:
    """A bare URDF's derived gains failed the robot's own loop along the motion: adjust them by
    :mod:`.hardware_gains`'s rule into ``PREFIX_robot.yaml``; ``(its path, the rule and the
    factors in one line)``, or ``None`` (said) when no adjustment passes."""
    from secact import precheck
    from secact.graph import load_graph
    from .evaluate import joint_failures
    from .hardware_gains import MAX_STEPS, STEP, lower_derived_gains, said_factors
    scratch = out / f".{prefix}_hardware_check.yaml"

    def check(robot_file: Path) -> tuple:
        d.robot = robot_file
        write_graph(scratch, d.graph(f"{prefix}_hardware_check", None), [])
        res = precheck.stability_check(load_graph(scratch, registry), registry)
        verdict = res.report.verdict() if res.report is not None else "no loops"
        return res.ok, ([] if res.ok else joint_failures(res.report)), verdict

    rule = (f"on each joint the check names, f = {STEP:g} per step: a phase-margin or damping "
            f"failure kd x 1/f (more damping), a gain-margin or stability failure kp x f^2, kd x f "
            f"(the damping ratio kept, the bandwidth x f); the fewest steps that pass (at most "
            f"{MAX_STEPS} on a joint)")
    header = (f"{prefix}_robot: written by `secact design {urdf.name} {motion.name}` (regenerate, "
              f"do not edit by hand).\n\nThe URDF's hardware gains are derived from its model "
              f"(it gives none); along this motion the robot's own loop failed the stability "
              f"check with them\n({bfig.check_line}), so the gains of the joints it named are adjusted: {rule}.\n"
              f"Give your robot's real gains in a robot file of your own to replace these.")
    try:
        path, factors, verdict = lower_derived_gains(urdf, d.model, out / f"{prefix}_robot.yaml",
                                                     bfig.check_failures, check, header)
    finally:
        d.robot = urdf
        if scratch.exists():
            scratch.unlink()
    said = said_factors(factors)
    if path is None:
        log(f"  hardware gains: derived from the URDF; adjusting them ({rule}) did not pass the "
            f"check ({said}: {verdict})")
        return None
    # (said with the rules, which every graph's header repeats)
    return path, (f"derived from the URDF, adjusted where the robot's own loop failed the check "
                  f"along the motion ({rule}): {said}; written to {path.name}, which the graphs "
                  f"use")


def _earlier_techniques(path: Path, summary: dict, techs, out: Path, prefix: str) -> list:
    """Designing one technique at a time into one folder: the earlier summary's techniques
    that this design did not redo are kept in ``summary`` (and named), when that summary is of
    the same inputs and requirements and their graphs are still there; a summary written by
    one ``--technique`` had dropped the others (the report then showed the last one alone)."""
    try:
        earlier = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    same = all(earlier.get(k) == summary.get(k)
               for k in ("inputs_digest", "primary", "bound", "zeta", "zeta_passive", "robot",
                         "motion", "scenario"))
    if not same or not isinstance(earlier.get("techniques"), dict):
        return []
    kept = []
    for tech, info in sorted(earlier["techniques"].items()):
        if tech not in techs and tech not in summary["techniques"] \
                and (out / f"{prefix}_{tech}.yaml").exists():
            summary["techniques"][tech] = info
            kept.append(tech)
    return kept


def _package_environment(robot: Path) -> str | None:
    """A line for the graphs' headers when the robot file's ``urdf: package://...`` is found
    through an environment variable (not beside the robot file): where the graphs run, it must
    be set as it is here."""
    if robot.suffix.lower() not in (".yaml", ".yml"):
        return None
    import os
    from secact.model.rospath import environment_needed
    try:
        doc = yaml.safe_load(robot.read_text()) or {}
    except (OSError, yaml.YAMLError):
        return None
    ref = doc.get("urdf") if isinstance(doc, dict) else None
    if not isinstance(ref, str):
        return None
    var = environment_needed(ref, str(robot.parent))
    if var is None:
        return None
    return (f"robot: {robot.name}'s urdf {ref} is found through {var}={os.environ.get(var, '')}: "
            f"set it as here wherever these graphs run (or check the package out beside "
            f"{robot.name})")


def _infeasible(log, baseline: Path, fails: list, model, an, bound: float,
                mparams: dict | None = None) -> int:
    """The robot's own servo cannot follow the primary motion within the requirements: no
    technique can (each runs the hardware at these gains behind a softer simulation). Say what
    fails and what to change; exit 1, the baseline graph left to run."""
    log(f"secact design: nothing designed: the baseline (the hardware's own servo following "
        f"the primary motion) misses the requirements every graph must meet: {'; '.join(fails)}.")
    qd = np.abs(np.asarray(an.traj.qd, dtype=float))
    vmax = np.asarray(model.velocity_limit, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(np.isfinite(vmax) & (vmax > 0), qd / vmax, 0.0).max(axis=0)
    j = int(np.argmax(share))
    effort = np.asarray(model.effort_limit, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        load = np.where(np.isfinite(effort) & (effort > 0),
                        np.abs(np.asarray(an.tau, float)) / effort, 0.0).max(axis=0)
    k = int(np.argmax(load))
    if load[k] > 1.0:
        # the servo saturates whatever its gains: say so before the speed or the gains
        log(f"  the motion needs {load[k] * effort[k]:.3g} N m at {model.joint_names[k]} (its "
            f"inverse dynamics on the model, gravity included), {100 * load[k]:.0f} % of its "
            f"effort limit ({effort[k]:g}): the robot cannot carry it there (a counterbalance "
            f"the model lacks? a higher effort limit in the robot file, or a motion that loads "
            f"it less)")
    if any("limit margin" in f or "clamped" in f for f in fails):
        _on_limit_hint(log, model, an, mparams or {})
    carried = load[k] <= 1.0   # (otherwise no gains or speed make the robot carry it)
    if share[j] > 1.0:
        log(f"  the motion itself moves {model.joint_names[j]} at {qd[:, j].max():.2f} rad/s, "
            f"{100 * share[j]:.0f} % of its velocity limit ({vmax[j]:g} rad/s): slow it down, e.g. "
            f"--motion-param time_scale={math.ceil(10 * share[j] * 1.1) / 10:g}")
    elif carried:
        log(f"  run {baseline} (`secact run`) to see it; raise the robot's gains, slow the motion "
            f"(--motion-param time_scale=2) or loosen the bound (--bound, now {bound:g} rad)")
    else:
        log(f"  run {baseline} (`secact run`) to see it")
    return 1


def _on_limit_hint(log, model, an, mparams: dict) -> None:
    """Name every joint the primary motion holds on (or beyond) a limit, where no command can
    keep a margin, with the rest pose that lifts off it each one the motion does not move
    (the motion sources' :func:`pose_inside`, farther off than the limit margin a command keeps),
    all in one ``--motion-param rest=...``."""
    from secact.plugins.sources.motion import pose_inside
    lo, hi = np.asarray(model.lower, float), np.asarray(model.upper, float)
    q = np.asarray(an.traj.q, float)
    with np.errstate(invalid="ignore"):   # (infinite limits: continuous joints)
        low, high = (q <= lo + 1e-6).any(axis=0), (q >= hi - 1e-6).any(axis=0)
    on = np.flatnonzero(low | high)
    if not on.size:
        return
    names = model.joint_names
    # a joint the motion moves onto a limit needs another motion; one it holds there (a joint
    # the file leaves out sits at its rest value) a rest pose off it
    moved = {names[i] for i in on if np.ptp(q[:, i]) > 1e-6}
    rest = dict(mparams.get("rest") or {})
    held = []
    for i in on:
        if names[i] in moved:
            continue
        # the motion sources' own suggestion (off the limit by more than the design's margin)
        rest[names[i]] = float(f"{pose_inside(lo[i] if low[i] else hi[i], lo[i], hi[i]):.4g}")
        held.append(names[i])
    said = ", ".join(f"{names[i]} ({'lower' if low[i] else 'upper'} limit "
                     f"{lo[i] if low[i] else hi[i]:.4g})" for i in on)
    log(f"  the motion holds {said} on or beyond a joint limit, where no command can keep a "
        f"margin: " + (f"give {'them' if len(held) > 1 else 'it'} a pose off the limit, "
                       f"--motion-param rest='{json.dumps(rest)}'" if held else "")
        + (" (or move them off it in the motion file)" if held and len(held) < on.size else
           "" if held else "move them off it in the motion file"))


def run(args, registry) -> int:
    """Design the graphs; exit 0 when every requested technique got a graph, 1 otherwise."""
    loaded: dict = {}
    try:
        return _design(args, registry, loaded)
    except ConfigError as exc:
        # an error met in a designed graph at what the scenario put there names the scenario
        # file's key, not the (deleted) candidate graph's
        scenario = loaded.get("scenario")
        mapped = scenario.locate(exc) if scenario is not None else None
        raise (mapped or exc) from None
    finally:  # the candidates' work folder, however the design ended
        if "work" in loaded:
            shutil.rmtree(loaded["work"], ignore_errors=True)


def _check_robot_needs(registry, model, robot: Path) -> None:
    """What the designed graphs' hardware nodes need of the robot (a velocity limit for every
    joint, ...), refused at the robot file before any work: found later, in the first
    candidate graph, it had named a hidden file that was gone by the time it was read."""
    from secact.robotnames import needs_errors
    errors = [f"the designed graphs' node type '{t}' {m}" for t in DESIGN_HARDWARE_NODES
              for m in needs_errors(registry.node_type(t).cls, model)]
    if errors:
        raise ConfigErrors([ConfigError(m, str(robot)) for m in errors])


#: The node types every designed graph runs the robot with (graphs.py).
DESIGN_HARDWARE_NODES = ("robot_driver", "robot_emulator")


def _check_options(args) -> None:
    """Refuse option values no design can meet before any work (each had cost a full
    analysis, then failed or designed nonsense)."""
    if not (math.isfinite(args.bound) and args.bound > 0):
        raise ConfigError(f"--bound {args.bound:g}: the primary joints' RMS tracking error bound "
                          f"is a positive number of radians (default 0.05)", "<command line>")
    if args.max_raises < 0:
        raise ConfigError(f"--max-raises {args.max_raises}: how often a failing joint's gains "
                          f"may be doubled is 0 or more (default {MAX_RAISES})", "<command line>")
    if args.zeta is not None and not (math.isfinite(args.zeta) and 0 < args.zeta <= 1):
        raise ConfigError(f"--zeta {args.zeta:g}: a damping ratio in (0, 1] (above 1 every mode "
                          f"is overdamped: no secondary motion is left to see); leave it out "
                          f"for the rule's smallest ratio that passes the check", "<command line>")


def _check_design_outputs(out: Path, prefix: str, techs, robot: Path, motion: Path, model,
                          scenario) -> None:
    """Refuse, before any work, a design whose files would replace one of its inputs (the
    motion file named ``PREFIX_baseline.yaml``, a robot file ``PREFIX_ff.yaml`` in the output
    folder) or each other: the input would be lost and the graph written over it would name
    itself as its robot or motion."""
    from secact.outputs import check_output_files
    outputs = [(f"the {t} graph", out / f"{prefix}_{t}.yaml") for t in ("baseline", *techs)]
    outputs.append(("the design summary", out / f"{prefix}_design.json"))
    if robot.suffix.lower() == ".urdf":  # where lowered derived gains would be written
        outputs.append(("the lowered robot file", out / f"{prefix}_robot.yaml"))
    inputs = [("the robot file", robot), ("the motion file", motion)]
    source = Path(model.source) if getattr(model, "source", "") else None
    if source is not None and source.is_file():
        inputs.append(("the robot's URDF", source))
    if scenario is not None:
        inputs += [("the scenario's file", f) for f in scenario.files()]
    check_output_files(outputs, inputs, fix=f"choose the graphs' names with --name PREFIX "
                                            f"(now {prefix!r}) or their folder with -o DIR")


def _design(args, registry, loaded: dict) -> int:
    """:func:`run`; the scenario, once read, and the work folder go into ``loaded``."""
    from secact.robotnames import load_graph_robot
    t0 = time.perf_counter()
    _check_options(args)
    robot, motion = Path(args.robot).resolve(), Path(args.motion).resolve()
    for p, what in ((robot, "robot file"), (motion, "motion file")):
        if not p.exists():
            raise ConfigError(f"{what} not found", str(p))
    # as a graph loads it (a bare URDF's gains derived, one warning): the design's gains are
    # fractions of these, and the graphs it writes run with them
    from secact.model.validate import check_robot_file
    # the robot checked as a graph checks it (physics too), so a problem is the robot file's,
    # said before any work, not the first candidate graph's
    model, why = load_graph_robot(robot)
    why = why or check_robot_file(robot)
    if why:
        raise located(why, robot)
    _check_robot_needs(registry, model, robot)
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise ConfigError("-o: a file, not a folder: give the folder the graphs are written to",
                          str(out))
    out.mkdir(parents=True, exist_ok=True)
    prefix = args.name or motion.stem
    techs = TECHNIQUES if args.technique == "all" else (args.technique,)
    make_sim = registry.simulator_backend("exudyn").create
    mparams = motion_params(args.motion_param)
    _check_rest_joints(mparams, model)
    scenario = None
    if getattr(args, "scenario", None):  # read first: a bad file is refused before any work
        from .scenario import load_scenario
        scenario = loaded["scenario"] = load_scenario(args.scenario)
    from secact.plugins.sources import MotionFileError
    try:
        ramps, ramp_note = primary_ramps(model, motion, mparams)
        mparams.update(ramps)
        an = analyse_motion(model, motion, make_sim, args.primary, motion_params=mparams)
    except (MotionFileError, ConfigError) as exc:
        # the sources speak of their graph params (``rest: {...}``); here those are given on
        # the command line (primary_ramps words a motion error as a ConfigError of its file)
        if isinstance(exc, ConfigError) and "rest" not in str(exc):
            raise
        raise MotionFileError(f"{exc}\n  (with `secact design`, a motion param is given on the "
                              f"command line: {_motion_param_hint(str(exc))})") from None
    _check_design_outputs(out, prefix, techs, robot, motion, model, scenario)
    pushed = scenario is not None and scenario.pushes
    ladder = (_floats(args.amplification, "--amplification") if args.amplification
              else PUSH_AMPLIFICATION if pushed else AMPLIFICATION)
    log = print
    log(f"secact design: robot '{model.name}' ({model.dof} DOF), motion {motion.name} "
        f"({an.traj.t[-1]:.2f} s)")
    log("  " + ramp_note)
    for ln in an.lines():
        log("  " + ln)
    loaded["work"] = out / ".design"  # the Designer's (made by it, removed by run)

    env_line = _package_environment(robot)

    def baseline(robot: Path, model, lowered_note: str | None):
        """The Designer on ``robot`` and its baseline graph, written and run: the hardware
        path alone at the robot's own gains, checked before anything is designed on top of
        it (every designed graph runs the hardware at these gains)."""
        d = Designer(registry, model, robot, motion, an, out, prefix, primary_bound=args.bound,
                     zeta=args.zeta, amplification=ladder, max_raises=args.max_raises, log=log,
                     motion_params=mparams, scenario=scenario, work_dir=loaded["work"])
        graph = d.graph(f"{prefix}_baseline", None)
        path = write_graph(out / f"{prefix}_baseline.yaml", graph, [
            f"{prefix}_baseline: written by `secact design {robot.name} {motion.name}{how}` -- no "
            f"technique: the stiff hardware servo tracks the primary motion.", ""]
            + ([f"  robot: {robot.name} ({lowered_note})", ""] if lowered_note else [])
            + ([f"  {env_line}", ""] if env_line else [])
            + ["  source --PRIMARY--> driver --ROBOT_COMMAND--> emulator --ROBOT_STATE--> driver"]
            + ([f"  ({scenario.path.name}: {scenario.description})"] if scenario is not None
               else []))
        return d, path, run_graph(path, registry, an.primary, d.work / "baseline.npz")

    how = f" --scenario {scenario.path.name}" if scenario is not None else ""
    d, base_path, bfig = baseline(robot, model, None)
    lowered = None
    if not bfig.ran and robot.suffix.lower() == ".urdf" and bfig.check_joints:
        # a bare URDF's derived gains that fail along the motion: lowered into a robot file
        # beside the graphs, and the baseline made again on it
        lowered = _lower_derived(d, registry, robot, motion, out, prefix, bfig, log)
        if lowered is not None:
            robot, model = lowered[0], load_graph_robot(lowered[0])[0]
            d, base_path, bfig = baseline(robot, model, lowered[1])
    if not bfig.ran:
        return _refused(log, robot, base_path,
                        f"the robot's own gains fail the stability check along this motion "
                        f"({bfig.check_line}); every designed graph runs the hardware at these "
                        f"gains, so none could pass", bfig.check_joints)
    if d.zeta is None:
        return _refused(log, robot, base_path, d.zeta_rule, [])
    base_fails = bfig.failures(args.bound)
    if base_fails:
        return _infeasible(log, base_path, base_fails, model, an, args.bound, mparams)
    who = ("every joint (the push scenario's rule: a joint at the hardware's gains cannot give "
           "under the push; the feedforward carries the motion) at the lowest gains"
           if pushed else
           "primary joints at the hardware gains, secondary joints at the lowest gains"
           + (" (those the motion does not reach, or holds within their limit margin, at the "
              "hardware gains: " + ", ".join(an.select(an.secondary & ~d.low_mask)) + ")"
              if (an.secondary & ~d.low_mask).any() else ""))
    rules = [
        f"rules: primary = {an.primary_rule}; F&F/eigen: {who} that pass the stability check, then run: the "
        f"gains of a joint whose command comes nearer a limit than min(5 deg{', 1 cm prismatic' if any(j.is_prismatic for j in model.joints) else ''}, 10 % of range) or "
        f"exceeds its velocity limit are doubled (all secondary joints' when the primary RMS "
        f"exceeds {args.bound:g} rad or the driver clamps), at most {d.max_raises} "
        f"times, until every requirement is met; weight: under a mass amplification a, a "
        f"low-gain joint's gain is doubled until the weight the feedforward does not hold, "
        f"(a - 1) |g(q)| along the motion, sags it by at most {args.bound:g} rad;",
        f"damping: the smallest ratio of 0.2/0.3/0.4/0.5/0.7/1 the check admits on each joint's "
        f"mode (gravity stiffness included): low-gain joints {d.zeta:g} ({d.zeta_rule}), passive "
        f"joints {d.zeta_passive:g} (no loop to reject it) on every mode of the coupled passive "
        f"chain (each joint's own-mode damping scaled by the smallest factor that gives it); "
        f"SIL passive = the free secondary "
        f"joints (reached through the body, neither carrying nor riding on a primary joint), else "
        f"the reached ones it carries, that hang at rest at the motion's first pose (their "
        f"carried mass within {args.bound:g} rad of hanging straight; under a push: any);",
        f"amplification = the {'push scale (external_scale: the estimated push the technique applies)' if pushed else 'mass/inertia factor'} of {'/'.join(f'{a:g}' for a in d.amp_ladder)} "
        f"(the geometric ladder up to its safety ceiling, climbed up to the first factor that "
        f"cannot be designed: loops failing the check, or primary, limits or clamps out of their "
        f"bounds; bisected below it while the motion still grew, to within x{BISECT_RATIO:g}) "
        f"with the largest secondary motion (most-moving "
        f"{'joint, peak to peak from the push to 1 s after it' if pushed else 'free DOF, peak to peak'})",
    ]
    if scenario is not None:
        rules.append(f"scenario {scenario.path.name}: {scenario.description or 'no description'}"
                     f"; the emulated robot starts at the motion's first pose"
                     + (f"; pushes {scenario.pushes_file.name}" if scenario.pushes else "")
                     + (f"; the technique reads {scenario.estimator['type']}'s estimate one tick "
                        f"late" if scenario.estimator else ""))
    if lowered is not None:
        rules.append(f"hardware gains: {lowered[1]}")
    if env_line is not None:
        rules.append(env_line)
    for r in rules:
        log("  " + r)
    log(f"  baseline: {bfig.check_line.split(';')[0]}; primary RMS {bfig.primary_rms:.4f} rad, "
        f"driver clamps {bfig.clamps}; secondary p-p [deg]: {_fmt_top(bfig, d.judged, d.names)}")
    import os
    summary = {"robot": os.path.relpath(robot, out.resolve()),
               "motion": os.path.relpath(motion, out.resolve()), "prefix": prefix,
               "inputs_digest": inputs_digest(robot, motion,
                                              scenario.files() if scenario is not None else ()),
               **({"scenario": os.path.relpath(scenario.path, out.resolve())}
                  if scenario is not None else {}),
               "primary": an.select(an.primary), "judged": an.select(d.judged),
               "bound": args.bound, "zeta": d.zeta, "zeta_passive": d.zeta_passive, "techniques": {}}
    status = 0
    limit_hint_said = False
    for tech in techs:
        log(f"  {tech}:")
        td = d.design(tech)
        for n in td.notes:
            log(f"    {n}")
        if td.chosen is None:
            log(f"    {tech}: no design meets every requirement ("
                + ("see the candidates above)" if td.candidates else
                   f"no candidate could be made: {td.stop.get('reason') or 'see above'})"))
            if not limit_hint_said and any(
                    "limit margin" in f or "clamped" in f
                    for c in td.candidates for f in (c.failures or ())):
                # a joint held on its stop (a finger the clip lacks, at rest there): a servo's
                # sag at any gain is past the stop, and the driver clamps it
                limit_hint_said = True
                _on_limit_hint(log, model, an, mparams)
            stale = out / f"{prefix}_{tech}.yaml"
            if stale.exists() and "written by `secact design" in stale.read_text()[:400]:
                # an earlier design's graph would read as this one's: moved aside, not lost
                from secact.recorder import keep_earlier_recording
                kept = keep_earlier_recording(stale)
                log(f"    moved the earlier design's {stale.name} aside to {Path(kept).name} "
                    f"(it would read as this design's)")
            status = 1
            continue
        pts = d.tradeoff(td)
        c, c1 = td.chosen, td.at_x1
        lines = [f"{prefix}_{tech}: written by `secact design {robot.name} {motion.name}{how}` "
                 f"(regenerate, do not edit by hand).", ""] + [r for r in rules] + [""]
        lines += [n for n in td.notes]
        scope = an.passive_set if tech == "sil" else d.low_mask
        raised = ", ".join(f"{n} x{m:g}" for n, m, sec in zip(d.names, c.mult, scope)
                           if sec and m != 1.0) or "none"
        what = "passive damping" if tech == "sil" else "secondary gains"
        # the choice and its figures: in the graph's header and on the screen
        shown = [f"chosen: amplification x{c.amplification:g}; {what} the stability-lowest, "
                 f"raised on: {raised}; {c.figures.check_line}"]
        first = d.amp_ladder[0]
        for label, x in ((f"at x{first:g}", c1), (f"at x{c.amplification:g}", None if c1 is c else c)):
            if x is not None:
                shown.append(f"{label}: primary RMS {x.figures.primary_rms:.4f} rad, clamps "
                             f"{x.figures.clamps}; secondary p-p [deg]: "
                             f"{_fmt_top(x.figures, d.judged, d.names)}")
        gain = _beyond_baseline(c.figures, bfig, d.judged, d.names)
        if gain is not None:
            shown.append(gain)
        for ln in shown:
            log(f"    {ln}")
        lines += shown
        lines += ["", "  source --PRIMARY--> technique --TECH_COMMAND--> driver --ROBOT_COMMAND--> "
                  "emulator --ROBOT_STATE--> driver"]
        if scenario is not None and scenario.estimator:
            lines += [f"  driver --MEASURED, ROBOT_COMMAND--> estimator --EST_EXTERNAL (delay 1)--> "
                      f"technique.external (x external_scale)"]
        write_graph(out / f"{prefix}_{tech}.yaml",
                    d.graph(f"{prefix}_{tech}", {"type": tech, "params": c.params}), lines)
        summary["techniques"][tech] = {
            "amplification": c.amplification, "variant": c.variant,
            "amplification_stop": td.stop,
            "raised": {n: float(m) for n, m in zip(d.names, c.mult) if m != 1.0},
            "x1": None if c1 is None else {n: math.degrees(v) for n, v in zip(d.names, c1.figures.pp)},
            "chosen": {n: math.degrees(v) for n, v in zip(d.names, c.figures.pp)},
            "points": [p.point() for p in pts], "seconds": td.seconds, "notes": td.notes}
    kept = _earlier_techniques(out / f"{prefix}_design.json", summary, techs, out, prefix)
    if kept:
        log(f"  the design summary keeps {', '.join(kept)} from the earlier design of the same "
            f"inputs (its graphs are still there)")
    (out / f"{prefix}_design.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    shutil.rmtree(d.work, ignore_errors=True)
    written = ("baseline", *(t for t in techs if t in summary["techniques"]))
    missing = [t for t in techs if t not in summary["techniques"]]
    log(f"  wrote {', '.join(f'{prefix}_{t}.yaml' for t in written)} and "
        f"{prefix}_design.json to {out} in {time.perf_counter() - t0:.0f} s"
        + (f"; no graph for {', '.join(missing)} (no candidate met every requirement)"
           if missing else ""))
    return status
