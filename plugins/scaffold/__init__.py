"""``secact new plugin NAME --kind KIND`` (a builtin plugin's command): write a plugin package that installs and passes its
tests unchanged (pyproject with the entry point, one working node or backend or command, a graph
using it, tests using :mod:`secact.testing`, a README).

The templates are files in ``templates/<kind>/`` (plus ``templates/common/``); a template's
name maps to the written path by ``__`` -> ``/`` (``tests__test_plugin.py.tmpl`` ->
``tests/test_plugin.py``), ``__pkg__.py`` -> ``<package>/__init__.py``, and the placeholders
``{{name}}``, ``{{pkg}}``, ``{{dist}}``, ``{{Class}}``, ``{{kind}}``, ``{{summary}}``,
``{{what}}``, ``{{run_line}}`` are replaced.
"""
from __future__ import annotations

import keyword
import re
import shutil
from pathlib import Path

from secact import hookimpl
from secact.errors import ConfigError, did_you_mean
from secact.records import CliCommand

TEMPLATES = Path(__file__).resolve().parent / "templates"
KINDS = ("technique", "source", "estimator", "backend", "command")
#: Kinds whose graph needs a robot file: the scaffold copies secact's shipped test robot.
_NEEDS_ROBOT = ("technique", "estimator", "backend")

_SUMMARY = {
    "technique": "A secondary-action technique: gravity feedforward plus low-gain feedback on "
                 "the simulated robot.",
    "source": "A primary-motion source: a ramp on the named joints.",
    "estimator": "An external-force estimator: the static residual of the measured torques.",
    "backend": "A simulator backend (here: secact's exudyn simulator underneath).",
    "command": "A secact sub-command: messages per channel of a recorded log.",
}
_WHAT = {"technique": "a node type of kind technique, subclassing the simulated-robot stage",
         "source": "a node type of kind source", "estimator": "a node type of kind estimator",
         "backend": "a simulator backend", "command": "a `secact` sub-command"}
_NAME_RE = re.compile(r"^[a-z][a-z0-9_]*$")


def _names(name: str) -> dict[str, str]:
    if not _NAME_RE.match(name) or keyword.iskeyword(name):
        raise ConfigError(f"plugin name '{name}' must be lower case letters, digits and _ "
                          f"starting with a letter (it names the node type, the entry point "
                          f"and the Python package), e.g. 'soft_arm'", "secact new plugin")
    return {"name": name, "pkg": f"secact_{name}", "dist": f"secact-{name.replace('_', '-')}",
            "Class": "".join(part.capitalize() for part in name.split("_"))}


def _target(template: Path, pkg: str) -> Path:
    rel = template.name[:-len(".tmpl")]
    if rel == "__pkg__.py":
        return Path(pkg) / "__init__.py"
    return Path(*rel.split("__"))


def new_plugin(name: str, kind: str, folder: str | Path) -> list[Path]:
    """Write the package of plugin ``name`` of ``kind`` into ``folder`` (created; it must not
    exist or be empty) and return the written files. :class:`ConfigError` for a bad name, kind
    or folder."""
    if kind not in KINDS:
        raise ConfigError(f"unknown plugin kind '{kind}'{did_you_mean(kind, KINDS)}",
                          "secact new plugin")
    folder = Path(folder)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise ConfigError("the folder exists and is not empty; give a new one with --dir",
                          str(folder))
    values = _names(name)
    values.update(kind=kind, summary=_SUMMARY[kind], what=_WHAT[kind],
                  run_line=(f"secact {name} logs/{name}_demo.lcmlog   # after: secact run graph.yaml"
                            if kind == "command" else "secact run graph.yaml"))
    written = []
    for tdir in (TEMPLATES / "common", TEMPLATES / kind):
        for template in sorted(tdir.glob("*.tmpl")):
            text = template.read_text()
            for key, value in values.items():
                text = text.replace("{{" + key + "}}", value)
            out = folder / _target(template, values["pkg"])
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text)
            written.append(out)
    if kind in _NEEDS_ROBOT:
        from secact.testing.models import robot_path
        out = folder / "robots" / "simon.yaml"
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(robot_path("simon"), out)
        written.append(out)
    return written


def add_arguments(p) -> None:
    """The ``new`` command's arguments (``secact new plugin NAME --kind KIND --dir DIR``)."""
    what = p.add_subparsers(dest="what", required=True, metavar="WHAT")
    q = what.add_parser("plugin", help="a plugin package")
    q.add_argument("name", help="plugin name: node type / backend / command and entry point")
    q.add_argument("--kind", choices=KINDS, default="technique", help="what the plugin "
                   "provides (default: technique)")
    q.add_argument("--dir", metavar="FOLDER", help="where to write it (default: ./NAME)")


def run(args, registry=None) -> int:
    """Perform ``secact new plugin``; print what was written and how to go on."""
    folder = Path(args.dir or args.name)
    files = new_plugin(args.name, args.kind, folder)
    for f in files:
        print(f"wrote {f}")
    print(f"next: cd {folder} && pip install -e . && python -m pytest")
    print(f"      (install it into the Python that runs secact; then `python -m secact plugins "
          f"{args.name}` lists it)")
    return 0


@hookimpl
def secact_cli_commands():
    """The ``secact new`` command."""
    return [CliCommand("new", "write a new plugin package from a template", add_arguments, run,
                       description="Write a plugin package that installs (pip install -e) and "
                       "passes its tests unchanged: pyproject with the entry point, one working "
                       "node type, backend or command, a graph using it, tests using "
                       "secact.testing, a README.")]
