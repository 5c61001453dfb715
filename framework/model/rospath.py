"""``package://`` URLs as ROS tools resolve them, without a ROS install.

``package://NAME/rest`` is ``<package NAME's folder>/rest``, the package found, in this order,
in the folders of ``ROS_PACKAGE_PATH`` (ROS 1: a folder that is the package, holds it, or holds
it a few levels down), under ``share/NAME`` of each prefix in ``AMENT_PREFIX_PATH`` (ROS 2), and
beside the robot file: the file's folder and its ancestors (a description package checked out
next to the lab's robot files, or the robot file inside the package).
"""
from __future__ import annotations

import os

_DEPTH = 3  # how deep a ROS_PACKAGE_PATH folder is searched for a package folder


def _is_package(d: str, name: str) -> bool:
    return os.path.basename(os.path.normpath(d)) == name and os.path.isdir(d)


def _search(root: str, name: str, depth: int):
    if _is_package(root, name):
        return root
    if depth <= 0 or not os.path.isdir(root):
        return None
    try:
        entries = sorted(os.scandir(root), key=lambda e: e.name)
    except OSError:
        return None
    for e in entries:
        if e.is_dir() and not e.name.startswith("."):
            hit = _search(e.path, name, depth - 1)
            if hit:
                return hit
    return None


def package_dirs(name: str, start_dir: str) -> list:
    """Candidate folders of package ``name``, in search order (those that exist)."""
    out = []
    for root in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        hit = _search(root, name, _DEPTH)
        if hit:
            out.append(hit)
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        d = os.path.join(prefix, "share", name)
        if os.path.isdir(d):
            out.append(d)
    d = os.path.abspath(start_dir)
    while True:
        if _is_package(d, name):
            out.append(d)
        if os.path.isdir(os.path.join(d, name)):
            out.append(os.path.join(d, name))
        parent = os.path.dirname(d)
        if parent == d:
            break
        d = parent
    return out


def resolve_package_path(ref: str, start_dir: str) -> str:
    """The file ``ref`` names: ``package://NAME/rest``, an absolute path, or a path relative to
    ``start_dir``. Raises ``FileNotFoundError`` saying where it looked."""
    if not ref.startswith("package://"):
        p = ref if os.path.isabs(ref) else os.path.join(start_dir, ref)
        p = os.path.expanduser(p)
        if not os.path.isfile(p):
            raise FileNotFoundError(f"{ref}: no such file ({p})")
        return p
    body = ref[len("package://"):]
    name, _, rest = body.partition("/")
    if not name or not rest:
        raise FileNotFoundError(f"{ref}: expected package://PACKAGE/path/inside/it")
    tried = package_dirs(name, start_dir)
    for d in tried:
        p = os.path.join(d, rest)
        if os.path.isfile(p):
            return p
    where = ("found package folder(s) " + ", ".join(tried) + f" but no {rest} in them") if tried \
        else ("package not found in ROS_PACKAGE_PATH, AMENT_PREFIX_PATH/share or beside the "
              "robot file")
    raise FileNotFoundError(f"{ref}: {where}")


def environment_needed(ref: str, start_dir: str) -> str | None:
    """The environment variable (``ROS_PACKAGE_PATH`` or ``AMENT_PREFIX_PATH``) through which
    ``package://`` URL ``ref`` resolves here, when it does not resolve beside the robot file
    alone (whoever runs a graph on it elsewhere needs that variable set too); else ``None``."""
    if not ref.startswith("package://"):
        return None
    saved = {k: os.environ.pop(k, None) for k in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")}
    try:
        try:
            resolve_package_path(ref, start_dir)
            return None
        except FileNotFoundError:
            pass
        for k in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH"):
            if saved[k] is None:
                continue
            os.environ[k] = saved[k]
            try:
                resolve_package_path(ref, start_dir)
                return k
            except FileNotFoundError:
                pass
            finally:
                os.environ.pop(k, None)
        return None
    finally:
        for k, v in saved.items():
            if v is not None:
                os.environ[k] = v
