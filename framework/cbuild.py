"""Optional compiled helpers: a small C module built once per machine with cffi and cached.

The hot loops of the backends and the hardware path keep a Python (or numpy) formulation and,
where a compiler is there, a C one doing the same IEEE double operations in the same order
(compiled with ``-ffp-contract=off`` and without fast math, so no fused multiply-add or
reassociation changes a rounding). :class:`CompiledKernel` builds such a module on first use
into ``$XDG_CACHE_HOME/secact/<folder>`` (default ``~/.cache``), named by a hash of its source,
flags, Python and cffi versions and platform, atomically (several processes may start at once),
and returns ``None`` without cffi or a compiler, or with ``SECACT_NO_COMPILE=1``: pure-Python
installs work unchanged.
"""
from __future__ import annotations

import hashlib
import importlib.util
import logging
import os
import shutil
import sys
import sysconfig
import tempfile
from pathlib import Path

#: Compiler flags of every kernel: optimised, with the rounding of the source kept.
FLAGS = ("-O2", "-ffp-contract=off", "-fno-fast-math")


class CompiledKernel:
    """The C functions ``cdef`` declares and ``source`` defines, as ``(ffi, lib)`` from
    :meth:`get` (``None`` where they cannot be built; the reason is logged once at debug level
    on ``log`` with ``fallback`` saying what runs instead)."""

    def __init__(self, cdef: str, source: str, *, folder: str, prefix: str,
                 log: logging.Logger, fallback: str, libraries: tuple = ()):
        self.cdef, self.source = cdef, source
        self.folder, self.prefix = folder, prefix
        self.log, self.fallback = log, fallback
        self.libraries = list(libraries)
        self._kernel: tuple | None = None
        self._tried = False

    def cache_dir(self) -> Path:
        """Where the built module is kept."""
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        return Path(base) / "secact" / self.folder

    def module_name(self) -> str:
        """The module's name: the prefix and a hash of everything the binary depends on."""
        import cffi
        tag = "\0".join([self.cdef, self.source, " ".join(FLAGS), sys.version, cffi.__version__,
                         sysconfig.get_platform()])
        return self.prefix + hashlib.sha256(tag.encode()).hexdigest()[:16]

    def _build(self) -> tuple | None:
        if os.environ.get("SECACT_NO_COMPILE"):
            return None
        try:
            import cffi
        except ImportError:
            return None
        name = self.module_name()
        cache = self.cache_dir()
        suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
        target = cache / (name + suffix)
        if not target.exists():
            cache.mkdir(parents=True, exist_ok=True)
            tmp = tempfile.mkdtemp(dir=cache, prefix="build-")
            try:
                ffi = cffi.FFI()
                ffi.cdef(self.cdef)
                ffi.set_source(name, self.source, extra_compile_args=list(FLAGS),
                               libraries=self.libraries)
                built = ffi.compile(tmpdir=tmp, verbose=False)
                os.replace(built, target)   # atomic: a process starting meanwhile sees all or none
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
        spec = importlib.util.spec_from_file_location(name, target)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod.ffi, mod.lib

    def get(self) -> tuple | None:
        """``(ffi, lib)``, built on the first call and then cached, or ``None``."""
        if not self._tried:
            self._tried = True
            try:
                self._kernel = self._build()
            except Exception as exc:   # no compiler, no headers, read-only cache
                self.log.debug("compiled %s unavailable (%s: %s); using %s", self.prefix.strip("_"),
                               type(exc).__name__, exc, self.fallback)
                self._kernel = None
        return self._kernel
