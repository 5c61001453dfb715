"""Regenerate the shipped graphs under configs/ from `secact design` (no hand edits):

    python bench/regenerate_configs.py          # configs/tennis_*.yaml and configs/box_push_*.yaml

Each design is deterministic (lockstep runs, seeded sensor noise), so running this again on an
unchanged robot file, motion and design code rewrites the same files; tests/test_design.py says
whether the committed graphs are current (the design inputs' fingerprint in tennis_design.json).
"""
from __future__ import annotations

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CONFIGS = REPO / "configs"
#: (robot, motion, graph name prefix, scenario or None) of every designed graph set.
DESIGNS = [("robots/simon.yaml", "motions/tennis_swing.yaml", "tennis", None),
           ("robots/simon.yaml", "motions/box_carry.yaml", "box_push", "scenarios/box_push.yaml")]


def main(argv=None) -> int:
    """Run `secact design` for every entry of DESIGNS into configs/."""
    from secact.cli import main as secact
    code = 0
    only = set(argv if argv is not None else sys.argv[1:])   # prefixes (default: all)
    for robot, motion, prefix, scenario in DESIGNS:
        if only and prefix not in only:
            continue
        code |= secact(["design", str(CONFIGS / robot), str(CONFIGS / motion), "--name", prefix,
                        "-o", str(CONFIGS)]
                       + (["--scenario", str(CONFIGS / scenario)] if scenario else []))
    return code


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
