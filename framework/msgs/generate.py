"""Regenerate the Python message classes from the ``.lcm`` definitions with ``lcm-gen``.

Run ``python -m secact.msgs.generate`` after editing a file in ``lcm/``; a test fails when the
checked-in classes differ from what ``lcm-gen`` produces.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
LCM_DIR = HERE / "lcm"


def generate(out_dir: Path) -> list[Path]:
    """Run lcm-gen on every definition into ``out_dir``; return the generated ``.py`` files."""
    lcm_gen = shutil.which("lcm-gen")
    if lcm_gen is None:
        raise RuntimeError("lcm-gen not found on PATH: install the 'lcm' wheel (pip install lcm)")
    sources = sorted(str(p) for p in LCM_DIR.glob("*.lcm"))
    subprocess.run([lcm_gen, "-p", "--ppath", str(out_dir), *sources], check=True)
    return sorted((out_dir / "secact" / "msgs").glob("*.py"))


def main() -> int:
    """Regenerate the checked-in classes in place."""
    with tempfile.TemporaryDirectory() as tmp:
        for path in generate(Path(tmp)):
            if path.name == "__init__.py":
                continue  # ours is hand-written: it documents the types and exports them all
            target = HERE / path.name
            shutil.copyfile(path, target)
            print(f"wrote {target.relative_to(HERE.parent.parent)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
