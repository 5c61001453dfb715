"""Cost per message of the publisher session stamp and of the optional HMAC (SHA-256) on a
SIMON joint command (16 joints): stamping alone, signing (on publish) and verifying (in the
driver). Target: signing + verifying a small share of a 1 ms tick."""
from __future__ import annotations

import sys
import time

import numpy as np

TARGET_US = 100.0    # 10 % of a 1 ms tick, for signing on publish + verifying in the driver


def measure(n: int = 20000) -> dict:
    """Microseconds per message: ``stamp`` (no key), ``sign`` (beyond the encode the bus does
    anyway), ``verify`` (a re-encode and the MAC), ``encode``."""
    from secact.msgauth import Sealer, verify
    from secact.msgtools import joint_command
    names = [f"joint_{i}" for i in range(16)]
    key = b"k" * 32
    msgs = [joint_command(names, np.full(16, 0.1 * i)) for i in range(n)]
    for m in msgs:
        m.utime = 1
    out = {}
    plain = Sealer(None)
    t0 = time.perf_counter()
    for m in msgs:
        plain("CMD", m)
    out["stamp"] = (time.perf_counter() - t0) / n * 1e6
    t0 = time.perf_counter()
    for m in msgs:
        m.encode()
    out["encode"] = (time.perf_counter() - t0) / n * 1e6
    keyed = Sealer(key)
    for m in msgs:
        m.session = 0
    t0 = time.perf_counter()
    for m in msgs:
        data = keyed("CMD", m)
    out["sign"] = (time.perf_counter() - t0) / n * 1e6 - out["encode"]   # beyond the encode
    assert data == msgs[-1].encode()
    t0 = time.perf_counter()
    ok = sum(verify(m, key) for m in msgs)
    out["verify"] = (time.perf_counter() - t0) / n * 1e6
    assert ok == n
    return out


def main() -> int:
    """Print the figures against the target."""
    r = measure()
    total = r["sign"] + r["verify"]
    ok = total <= TARGET_US
    print(f"session stamp (no key) {r['stamp']:.1f} us/msg; encode {r['encode']:.1f} us/msg; "
          f"HMAC-SHA256 sign on publish {r['sign']:.1f} us/msg beyond the encode, verify in "
          f"the driver {r['verify']:.1f} us/msg (re-encodes); "
          f"sign + verify {total:.1f} us = {total / 10:.1f} % of a 1 ms tick "
          f"(target <= {TARGET_US:.0f} us) {'ok' if ok else 'MISS'}")
    return 0 if ok else 1


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
