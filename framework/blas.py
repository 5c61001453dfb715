"""One BLAS thread per secact process unless the user asks for more.

The matrices of a robot model (16 to 60 DOF) are far too small for a BLAS thread pool to pay,
and OpenBLAS's idle workers busy-wait: on a 2-core machine ``secact tune`` spent 12 s of CPU for
7 s of wall time with the default pool and 7 s of CPU with one thread, and a spinning worker
takes the core a 1 kHz loop needs. So every ``secact`` command limits the BLAS libraries that are
loaded (numpy's and scipy's own OpenBLAS builds included) to one thread, and sets the usual
environment variables for the processes it starts. A thread count the user set in
``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS`` or ``MKL_NUM_THREADS`` is left as it is.
"""
from __future__ import annotations

import os

#: The variables BLAS builds read at load time; a value the user set wins.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def user_thread_count() -> str | None:
    """The BLAS thread count the user set in the environment, or ``None``."""
    for var in THREAD_VARIABLES:
        if os.environ.get(var):
            return f"{var}={os.environ[var]}"
    return None


#: What :func:`limit_blas_threads` did in this process (the variables it set are then its own,
#: not the user's), or ``None`` before it ran.
_done: str | None = None


def limit_blas_threads(threads: int = 1) -> str:
    """Limit BLAS to ``threads`` threads in this process and the ones it starts; returns what
    was done, in words (for ``-v`` logs and the realtime start report)."""
    global _done
    if _done is not None and os.environ.get(THREAD_VARIABLES[0]) == str(threads):
        return _done
    user = user_thread_count()
    if user is not None:
        return f"BLAS threads as the environment says ({user})"
    for var in THREAD_VARIABLES:
        os.environ[var] = str(threads)
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # the variables still reach libraries loaded later and child processes
        _done = f"BLAS threads {threads} for libraries loaded from now on (no threadpoolctl)"
        return _done
    threadpool_limits(limits=threads, user_api="blas")
    _done = f"BLAS threads {threads}"
    return _done
