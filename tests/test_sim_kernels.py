"""The compiled joint law (secact.simulator_c) against the numpy formulation, bit for bit.

Two simulators of the same robot, one with the kernels and one with numpy alone (its kernel
handles removed), get the same commands every step, moving and saturating ones included; their
states, torque outputs and saturation masks must be equal to the last bit, on both backends,
with and without saturation and friction. The kernels' functions are also compared with their
numpy expressions directly, on random inputs with saturating joints and non-finite values.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from secact import simulator_c
from secact.model import load_robot
from secact.simulator import SimOverrides

from fixtures_sim import SIMON

KERNEL = simulator_c.kernel()
pytestmark = pytest.mark.skipif(KERNEL is None, reason="no C compiler or cffi here")


def _backend(name):
    if name == "mujoco":
        pytest.importorskip("mujoco")
        from secact.plugins.sim_mujoco.simulator import MujocoSimulator as cls
    else:
        pytest.importorskip("exudyn")
        from secact.plugins.sim_exudyn.simulator import ExudynSimulator as cls
    return cls


class _Counting:
    """The kernel library, counting the calls of each function."""

    def __init__(self, lib):
        self.lib, self.calls = lib, {}

    def __getattr__(self, name):
        fn = getattr(self.lib, name)

        def call(*args):
            self.calls[name] = self.calls.get(name, 0) + 1
            return fn(*args)
        return call


def _pair(name, overrides):
    cls = _backend(name)
    model = load_robot(SIMON)
    fast, plain = cls(model, overrides), cls(model, overrides)
    plain._c_lib = None          # numpy alone
    plain._c_law = None
    assert fast._c_lib is not None
    fast._c_lib = _Counting(fast._c_lib)
    if name == "mujoco":
        fast._c_law = fast._c_lib.secact_law_mujoco
    return model, fast, plain


def _bits(a):
    return np.asarray(a, dtype=float).tobytes()


@pytest.mark.parametrize("backend", ["mujoco", "exudyn"])
@pytest.mark.parametrize("saturate,friction", [(True, True), (True, False), (False, True),
                                               (False, False)])
def test_kernel_run_is_bit_identical(backend, saturate, friction):
    model, fast, plain = _pair(backend, SimOverrides(saturate=saturate, friction=friction))
    n = model.dof
    rng = np.random.default_rng(3)
    q0 = np.clip(rng.normal(0.0, 0.2, n), model.lower, model.upper)
    kp, kd = model.hw_kp, model.hw_kd
    saturated_steps = 0
    for sim in (fast, plain):
        sim.set_state(q0, np.zeros(n))
        sim.set_gains(kp, kd)
    tau_g = fast.gravity_torques(q0)
    for k in range(300):
        qt = q0 + 0.3 * math.sin(2 * math.pi * k / 200) * np.ones(n)
        qdt = np.full(n, 0.3 * 2 * math.pi / 0.2 * math.cos(2 * math.pi * k / 200))
        ff = tau_g.copy()
        if 100 <= k < 120:
            ff = ff + 3.0 * model.effort_limit   # saturates every joint for a while
        if 150 <= k < 160:
            ff[::3] += 2.0 * model.effort_limit[::3]   # and some of them
        for sim in (fast, plain):
            sim.set_targets(qt, qdt)
            sim.set_feedforward(ff)
            if k == 200:
                sim.set_generalized_force(np.full(n, 0.5))
            sim.step()
        saturated_steps += bool(np.any(plain.saturated))
        assert _bits(fast.q) == _bits(plain.q), k
        assert _bits(fast.qd) == _bits(plain.qd), k
        assert _bits(fast.qdd) == _bits(plain.qdd), k
        assert _bits(fast.tau_applied) == _bits(plain.tau_applied), k
        assert _bits(fast.tau_motor) == _bits(plain.tau_motor), k
        assert np.array_equal(fast.saturated, plain.saturated), k
    # the run went through both paths when saturation is on
    assert (saturated_steps >= 20) == saturate
    calls = fast._c_lib.calls
    if saturate or friction:
        assert calls[f"secact_law_{backend}"] >= 300   # every step (and at set_state)
    # tau_applied compiled after every step without saturation, with friction or without
    assert calls.get("secact_tau_applied", 0) == 300 - saturated_steps


@pytest.mark.parametrize("backend", ["mujoco", "exudyn"])
def test_setters_copy_into_the_simulators_own_arrays(backend):
    """set_targets / set_feedforward copy a float vector into the simulator's own arrays (the
    same objects every call, so the kernels' pointers stay valid); the caller's array is not
    aliased; the generalized force is a new array per call (the stage tells by identity)."""
    model, fast, _ = _pair(backend, SimOverrides(friction=True))
    n = model.dof
    qt0, qdt0, ff0, g0 = fast._qt, fast._qdt, fast._ff, fast._gext
    a, b, c = np.full(n, 0.1), np.full(n, 0.2), np.full(n, 0.3)
    fast.set_targets(a, b)
    fast.set_feedforward(c)
    fast.set_generalized_force(c)
    assert fast._qt is qt0 and fast._qdt is qdt0 and fast._ff is ff0
    assert fast._gext is not g0
    a[:], b[:], c[:] = 9.0, 9.0, 9.0     # the caller's arrays again: the simulator's unchanged
    assert np.all(fast._qt == 0.1) and np.all(fast._qdt == 0.2) and np.all(fast._ff == 0.3)
    assert np.all(fast._gext == 0.3)
    fast.step()
    p = fast._c_ptr
    assert p.arrays[0] is qt0 and p.arrays[1] is qdt0 and p.arrays[2] is ff0
    fast.set_targets([0.5] * n)           # not an array: a new one, through as_vector
    assert fast._qt is not qt0 and np.all(fast._qt == 0.5) and np.all(fast._qdt == 0.0)


def _random_inputs(rng, n):
    x = {k: rng.normal(0.0, 1.0, n) for k in ("P", "KV", "qt", "qdt", "ff", "gext", "q", "qd",
                                              "fcv", "fc", "damp")}
    x["P"] = np.abs(x["P"]) * 100
    x["qd"] = x["qd"] * 0.02   # around the Coulomb velocity scale: the slope matters
    x["lim"] = np.full(n, np.inf)
    return x


def test_law_functions_match_numpy():
    ffi, lib = KERNEL
    fb = ffi.from_buffer
    n = 16
    rng = np.random.default_rng(7)
    for trial in range(200):
        x = _random_inputs(rng, n)
        if trial % 5 == 0:
            x["qd"][trial % n] = np.nan
        th = np.tanh(x["qd"] * 10.0)
        P, KV, qt, qdt, ff, gext, q, qd = (x[k] for k in ("P", "KV", "qt", "qdt", "ff", "gext",
                                                          "q", "qd"))
        # MuJoCo's law
        bias = np.zeros((n, 10))
        qfrc, damp = np.zeros(n), np.zeros(n)
        r = lib.secact_law_mujoco(n, *(fb("double[]", a) for a in (P, KV, qt, qdt, ff, gext, q, qd,
                                                                   x["lim"], th, x["fcv"], x["fc"],
                                                                   x["damp"])),
                                  fb("double[]", bias), 10, fb("double[]", qfrc),
                                  fb("double[]", damp))
        assert r == 0
        Fpd = P * qt + KV * qdt
        slope = (1.0 - th * th) * x["fcv"]
        F = (ff + gext) + slope * qd - th * x["fc"]
        assert _bits(bias[:, 0]) == _bits(Fpd)
        assert _bits(qfrc) == _bits(F)
        assert _bits(damp) == _bits(x["damp"] + slope)
        # exudyn's law
        Fo, Do = np.zeros(n), np.zeros(n)
        r = lib.secact_law_exudyn(n, *(fb("double[]", a) for a in (P, KV, qt, qdt, ff, gext, q, qd,
                                                                   x["lim"], th, x["fcv"], x["fc"],
                                                                   x["damp"], Fo, Do)))
        assert r == 0
        Fe = (((ff + P * qt) + KV * qdt) + slope * qd - th * x["fc"]) + gext
        assert _bits(Fo) == _bits(Fe)
        assert _bits(Do) == _bits(x["damp"] + slope)
        # the applied torque
        out = np.zeros(n)
        lib.secact_tau_applied(n, *(fb("double[]", a) for a in (qt, qdt, q, qd, P, KV, ff, th,
                                                                x["fc"], x["damp"], out)))
        want = ((ff + (qt - q) * P) + (qdt - qd) * KV) + (x["fc"] * th - x["damp"] * qd)
        assert _bits(out) == _bits(want)


def test_saturation_writes_nothing():
    ffi, lib = KERNEL
    fb = ffi.from_buffer
    n = 8
    x = _random_inputs(np.random.default_rng(1), n)
    x["lim"] = np.full(n, 1e9)
    x["lim"][5] = 0.0   # joint 5 saturates (|pred| > 0)
    bias, qfrc, damp = np.full((n, 10), 7.0), np.full(n, 7.0), np.full(n, 7.0)
    args = [fb("double[]", x[k]) for k in ("P", "KV", "qt", "qdt", "ff", "gext", "q", "qd",
                                           "lim", "qd", "fcv", "fc", "damp")]
    assert lib.secact_law_mujoco(n, *args, fb("double[]", bias), 10, fb("double[]", qfrc),
                                 fb("double[]", damp)) == 1
    assert (bias == 7.0).all() and (qfrc == 7.0).all() and (damp == 7.0).all()
    Fo, Do = np.full(n, 7.0), np.full(n, 7.0)
    assert lib.secact_law_exudyn(n, *args, fb("double[]", Fo), fb("double[]", Do)) == 1
    assert (Fo == 7.0).all() and (Do == 7.0).all()
    # a NaN prediction does not saturate (as numpy's comparison says)
    x["q"][5] = np.nan
    x["lim"][5] = 1e9
    args[6] = fb("double[]", x["q"])
    args[8] = fb("double[]", x["lim"])
    assert lib.secact_law_exudyn(n, *args, fb("double[]", Fo), fb("double[]", Do)) == 0


def test_pointers_follow_the_array():
    ffi, _ = KERNEL
    p = simulator_c.Pointers(ffi, 2)
    a, b = np.arange(3.0), np.arange(3.0) + 10
    pa = p.get(0, a)
    assert p.get(0, a) is pa            # the same array: the same pointer, not a new one
    pb = p.get(0, b)
    assert pb is not pa and pb[0] == 10.0
    a[0] = 5.0
    assert p.get(0, a)[0] == 5.0


def test_within_is_a_sufficient_test_of_the_divergence_limits():
    """secact_within at half the limits: whenever it passes, numpy's dot-product test passes;
    NaN, inf and overflow never pass; far inside, it passes."""
    ffi, lib = KERNEL
    fb = ffi.from_buffer
    rng = np.random.default_rng(11)
    L = 1e8
    passed = 0
    for trial in range(3000):
        n = int(rng.integers(1, 40))
        scale = 10.0 ** rng.uniform(-3, 5)
        q, qd = rng.normal(0.0, scale, n), rng.normal(0.0, 1.0, n)
        ok = lib.secact_within(n, fb("double[]", q), fb("double[]", qd), 0.5 * L, 0.5 * L)
        if ok:
            passed += 1
            assert q.dot(q) <= L and qd.dot(qd) <= L
        if q.dot(q) <= 0.25 * L and qd.dot(qd) <= 0.25 * L:
            assert ok
    assert 500 < passed < 3000
    for bad in (np.nan, np.inf, -np.inf, 1e200):
        q = np.zeros(16)
        q[3] = bad
        z = fb("double[]", np.zeros(16))
        assert not lib.secact_within(16, fb("double[]", q), z, 1e300, 1e300)
        assert not lib.secact_within(16, z, fb("double[]", q), 1e300, 1e300)
