"""The servo targets the MJX program computes from a primitive's parameters (mjx/targets.py)
against the CPU primitive's, the reference: the curve, the start ramp's blend and the hold between
servo updates. JAX alone (no MJX, no physics): seconds."""

from __future__ import annotations

import numpy as np
import pytest

from devlearn.maturation import MotorSpace, get_case
from devlearn.oracles.acroban import AcrobanOracle
from devlearn.oracles.mjx.targets import device_curve, hold_index, servo_table
from devlearn.primitives.dmp import DMP

jax = pytest.importorskip("jax", reason="the device targets need jax (pip install 'devlearn[mjx]')")


def _gaits(oracle: AcrobanOracle, n: int) -> np.ndarray:
    box = MotorSpace(oracle.layout, get_case("none")).box(4.0)  # every joint open: the whole curve
    x = np.random.default_rng(7).uniform(box.low, box.up, size=(n, oracle.layout.dim))
    x[0] = box.neutral
    return x


@pytest.mark.parametrize("curve", ["bezier", "spline"])
def test_the_device_curve_gives_the_cpu_primitive_targets(curve):
    oracle = AcrobanOracle({"primitive_options": {"curve": curve}})  # the paper's 9 s: phases up to ~20 periods
    robot = oracle.compiled
    fn, key = device_curve(oracle.primitive)
    assert key == ("bezier-cpg", curve)
    x = _gaits(oracle, 5)
    table = servo_table(robot, fn, np.float32)  # what the device program computes
    st = robot.stepping
    n_chunks = -(-st.n_steps // st.chunk)
    index = hold_index(robot.update_of_step, n_chunks, st.chunk).reshape(-1)[:st.n_steps]

    @jax.jit
    def program(p):
        return table(p)[index]

    device = np.stack([np.asarray(program(np.asarray(row, dtype=np.float32))) for row in x])
    cpu = oracle.targets(x)
    assert device.shape == cpu.shape == (5, st.n_steps, len(robot.servo_actuators))
    # float32 on the device: the phase t / T - phi of a 9 s rollout holds ~20 periods in 24 bits,
    # so angles agree to a few 1e-5 rad where the curve is steepest (2.4e-5 measured), far below a servo's
    # resolution (5e-3 rad for a Dynamixel RX-28); the physics runs in float32 on the device anyway
    np.testing.assert_allclose(device, cpu, rtol=0, atol=5e-5)
    assert np.ptp(cpu[1:], axis=1).max() > 0.1  # the gaits move: the comparison is not of constants


def test_the_hold_index_repeats_the_last_update_over_the_padding():
    idx = hold_index(np.array([0, 0, 1, 1, 2]), n_chunks=2, chunk=3)
    np.testing.assert_array_equal(idx, [[0, 0, 1], [1, 2, 2]])


def test_a_primitive_without_a_device_port_ships_its_targets_from_the_host():
    oracle = AcrobanOracle({"t_end": 0.2})
    assert device_curve(DMP(oracle.table)) is None
