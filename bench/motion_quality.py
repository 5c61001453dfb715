"""Motion quality of the tennis swing and the box push under every technique: runs
``configs/tennis_{baseline,sil,ff,eigen}.yaml`` and ``configs/box_push_{baseline,sil,ff,eigen}.yaml``
the way ``secact run`` does (graph validation, then the stability check, which refuses a
failing graph), records each run, measures it with the ``metrics`` plugin (the same library as
``secact metrics LOG``) and prints the side-by-side tables; saves the chain-lag plots
``docs/img/chain_lags.png`` (tennis) and ``docs/img/chain_lags_box_push.png``.

Secondary motion: tennis, measured minus the primary motion shifted by the measured transport
delay; box push, measured minus the same graph run without the push (its no-push control,
``nodes.emulator.params.pushes_file=null``), so that the push's own effect is measured.

A graph refused by the stability check is not run: its column says so, the reason is printed,
and the script exits 1 (the table is incomplete). ``--skip-checks`` runs it anyway, as
``secact run --skip-checks`` does, and says so loudly above the table.

Targets (exit 1 on a miss): every graph passes the stability check and runs; on the tennis
swing the baseline's left arm moves less (secondary RMS) than under every technique.

    python bench/motion_quality.py                 # run the 12 graphs (~3 min on 2 cores)
    python bench/motion_quality.py --no-run        # re-measure the logs in --out
"""
from __future__ import annotations

import argparse
import contextlib
import io
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CONFIGS = REPO / "configs"
TECHNIQUES = ("baseline", "sil", "ff", "eigen")
TENNIS_JOINTS = ["left_shoulder_x", "left_elbow_x", "left_wrist_x"]
BOX_JOINTS = ["torso_pitch", "left_shoulder_x", "left_elbow_x"]


def run_like_secact(path: Path, record: Path, sets: list[str], skip_checks: bool,
                    registry, run: bool = True) -> tuple[bool, str]:
    """Validate, check and run a graph as ``secact run`` does, recording to ``record``
    (``run=False``: validate and check only). ``(passed or forced, message)``: the stability
    check's verdict when it failed."""
    from secact import precheck
    from secact.graph import load_graph
    from secact.scheduler import Runner
    graph = load_graph(path, registry, sets)
    check = precheck.stability_check(graph, registry)
    verdict = check.report.verdict() if check.report is not None else "no loops"
    if not check.ok and not skip_checks:
        return False, verdict
    if run:
        with contextlib.redirect_stdout(io.StringIO()):
            Runner(graph, registry, record=str(record)).run()
    return True, verdict if not check.ok else ""


def sinks(path: Path, out: Path, tag: str) -> list[str]:
    """``--set`` overrides that send the graph's npz sinks into ``out`` (not the repo's logs/)."""
    from secact.yamlsrc import load_yaml
    data, _lines = load_yaml(path)
    return [f"nodes.{n}.params.path={out / f'{tag}_{n}.npz'}"
            for n, spec in (data.get("nodes") or {}).items() if spec.get("type") == "npz_sink"]


def main(argv=None) -> int:
    """Run (unless --no-run), measure, print, plot; exit 1 on a refused graph or a missed
    target."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "out" / "motion_quality"))
    ap.add_argument("--img", default=str(REPO / "docs" / "img"))
    ap.add_argument("--no-run", action="store_true", help="measure the logs already in --out")
    ap.add_argument("--skip-checks", action="store_true",
                    help="run graphs the stability check refuses (printed loudly)")
    ap.add_argument("--duration", type=float, help="override the graphs' duration [s]")
    a = ap.parse_args(argv)
    out, img = Path(a.out), Path(a.img)
    out.mkdir(parents=True, exist_ok=True)
    from secact.host import Host
    from secact.plugins.metrics import comparison_table, compute_log
    from secact.plugins.metrics.plots import lag_figure
    registry = Host().registry
    dur = [f"duration={a.duration}"] if a.duration else []
    jobs = []  # (group, technique, graph, log, sets)
    for t in TECHNIQUES:
        g = CONFIGS / f"tennis_{t}.yaml"
        jobs.append(("tennis", t, g, out / f"tennis_{t}.lcmlog", sinks(g, out, f"tennis_{t}") + dur))
    for t in TECHNIQUES:
        g = CONFIGS / f"box_push_{t}.yaml"
        jobs.append(("box", t, g, out / f"box_push_{t}.lcmlog", sinks(g, out, f"box_{t}") + dur))
        jobs.append(("box_control", t, g, out / f"box_push_{t}_nopush.lcmlog",
                     sinks(g, out, f"box_{t}_nopush") + dur
                     + ["nodes.emulator.params.pushes_file=null"]))
    refused: dict[tuple[str, str], str] = {}
    forced: dict[tuple[str, str], str] = {}
    for group, t, g, log, sets in jobs:
        # --no-run still checks (well under a second a graph): a log of a graph that fails
        # the check must not pass for a checked run
        ran, msg = run_like_secact(g, log, sets, a.skip_checks, registry, run=not a.no_run)
        if not ran:
            refused[group, t] = msg
            if not a.no_run:
                log.unlink(missing_ok=True)  # an old log must not stand in for a refused graph
        elif a.no_run and not log.exists():
            refused[group, t] = f"no log {log} (run without --no-run)"
        elif msg:
            forced[group, t] = msg
    code = 0
    if forced:
        print("!" * 100)
        for (group, t), msg in forced.items():
            print(f"!! {group} {t}: RUN DESPITE A FAILED STABILITY CHECK (--skip-checks): {msg}")
        print("!" * 100)
    for (group, t), msg in refused.items():
        if group != "box_control" or ("box", t) not in refused:
            print(f"REFUSED {group if group != 'box' else 'box_push'} {t}: {msg}")
    if refused or forced:
        print("target: every graph passes the stability check and runs -- MISSED "
              f"({len({t for _g, t in {**refused, **forced}})} technique(s) failed the check; "
              "`secact check`/`secact tune` the graph"
              + (", or --skip-checks to run it anyway)" if refused else ")"))
        code = 1

    def measure(group, control_group=None):
        ms, labels = [], []
        for t in TECHNIQUES:
            if (group, t) in refused or (control_group and (control_group, t) in refused):
                continue
            ctl = out / f"box_push_{t}_nopush.lcmlog" if control_group else None
            log = out / (f"tennis_{t}.lcmlog" if group == "tennis" else f"box_push_{t}.lcmlog")
            ms.append(compute_log(log, registry, control=ctl, label=t))
            labels.append(t)
        return ms, labels

    tennis, tl = measure("tennis")
    print("\nMOTION QUALITY, tennis swing (secondary = measured - primary, delay-aligned)")
    print("not in the table (refused or missing, see above): " + ", ".join(t for t in TECHNIQUES if ("tennis", t) in refused)
          if any(("tennis", t) in refused for t in TECHNIQUES) else "all four ran")
    if tennis:
        print(comparison_table(tennis, tl, TENNIS_JOINTS, "left_hand"))
        for m in tennis:
            print(f"  {m.label}: {m.summary_line()}")
    box, bl = measure("box", "box_control")
    print("\nMOTION QUALITY, box push (secondary = measured - the same graph without the push)")
    miss = [t for t in TECHNIQUES if ("box", t) in refused or ("box_control", t) in refused]
    print("not in the table (refused or missing, see above): " + ", ".join(miss) if miss
          else "all four ran")
    if box:
        print(comparison_table(box, bl, BOX_JOINTS, "left_hand"))
        for m in box:
            print(f"  {m.label}: {m.summary_line()}")
    img.mkdir(parents=True, exist_ok=True)
    for ms, labels, name, title in ((tennis, tl, "chain_lags.png", "tennis swing"),
                                    (box, bl, "chain_lags_box_push.png", "box push (vs no push)")):
        if ms:
            fig = lag_figure(ms, labels, title,  # one colour per technique in both figures
                             [f"C{TECHNIQUES.index(lab)}" for lab in labels])
            fig.savefig(img / name, dpi=90, metadata={"Software": None})
            shown = img / name
            print(f"plot: {shown.relative_to(REPO) if shown.is_relative_to(REPO) else shown}")
    if tennis and "baseline" in tl:
        base = tennis[tl.index("baseline")]
        worst = max(base.joints[j].rms for j in TENNIS_JOINTS)
        fails = [m.label for m in tennis if m.label != "baseline"
                 and max(m.joints[j].rms for j in TENNIS_JOINTS) <= worst]
        ok = not fails
        print(f"target: tennis baseline left-arm secondary RMS ({57.29578 * worst:.3f} deg) below "
              f"every technique's -- {'ok' if ok else 'MISSED by ' + ', '.join(fails)}")
        code = code or (0 if ok else 1)
    return code


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
