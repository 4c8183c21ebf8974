"""How much of a walk is the trolley's: ``trolley_travel``, ``beyond_lead`` and ``hand_pull``
(:mod:`devlearn.attachments.trolley.hooks`), on the standing robot, without the trolley, without
its lead, withdrawn, at a fall, and the sign of the pull."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from devlearn import registry
from devlearn.attachments.trolley.hooks import TOW_METRICS
from devlearn.cli import main
from devlearn.maturation import MotorSpace, get_case
from devlearn.seeding import evaluation_seeds

V = 0.04  # m/s, the default Vtarget


def _stand(**options):
    o = registry.oracles.get("acroban")({"threads": 1, **options})
    return o.evaluate(o.layout.neutral()[None], evaluation_seeds(0, 0, 1))[0]


@pytest.fixture(scope="module")
def standing():
    """The standing robot for the whole 9 s: the trolley's full lead is 0.36 m."""
    return _stand()


def test_every_trolley_record_declares_and_carries_the_tow_measures(standing):
    o = registry.oracles.get("acroban")({"t_end": 0.2})
    assert set(TOW_METRICS) <= set(o.metric_names)
    assert set(TOW_METRICS) <= set(standing.metrics)


def test_the_standing_robot_is_about_minus_the_lead_beyond_it(standing):
    m = standing.metrics
    assert standing.outcome == "ok" and standing.sim_time == pytest.approx(9.0)
    # it drifts 1.4 cm: beyond the 0.36 m lead by about -(0.36 - 0.014) m
    assert m["beyond_lead"] == pytest.approx(standing.fitness - V * 9.0, abs=1e-12)
    assert m["beyond_lead"] == pytest.approx(-(0.36 - 0.014), abs=2e-3)
    # the trolley guides: it stops about Vtarget / k = 2 cm ahead of a robot that stands, it does not
    # run off with the lead
    assert 0.01 < m["trolley_travel"] < 0.04
    # the trolley, ahead, pulls the stretched arms forward
    assert m["hand_pull"] > 0.3


def test_without_the_trolley_there_is_no_travel_no_lead_and_no_pull():
    alone = _stand(t_end=2.0, trolley_mode="absent")
    m = alone.metrics
    assert abs(m["trolley_travel"]) < 1e-9  # parked
    assert m["beyond_lead"] == alone.fitness  # the lead is 0
    assert m["hand_pull"] == 0.0


def test_without_the_pull_the_lead_is_zero():
    follow = _stand(t_end=2.0, trolley_pull=0.0)
    assert follow.metrics["beyond_lead"] == follow.fitness
    half = _stand(t_end=2.0, trolley_pull=0.5)
    assert half.metrics["beyond_lead"] == pytest.approx(half.fitness - 0.5 * V * 2.0, abs=1e-12)


def test_a_withdrawn_trolley_leads_only_until_it_lets_go():
    released = _stand(t_end=2.0, withdraw="release", withdraw_time=0.5)
    m = released.metrics
    assert m["trolley_free_at"] == pytest.approx(0.5)
    assert m["beyond_lead"] == pytest.approx(released.fitness - V * 0.5, abs=1e-12)


def test_a_fallen_rollout_is_measured_at_its_fall_in_the_settle_time():
    o = registry.oracles.get("acroban")({"threads": 1, "t_end": 2.0})
    rng = np.random.default_rng(2024)
    X = np.vstack([MotorSpace(o.layout, get_case(c)).box(p).uniform(rng, 6)
                   for c, p in (("case2", 0.0), ("case3", 3.0), ("case4", 2.0))])
    x = X[13]  # a case-4 gait that falls in the settle time, both hands on the handle
    rec, qpos = o.replay(x)
    m, dt = rec.metrics, o.model.opt.timestep
    assert rec.outcome == "fell" and rec.sim_time > 2.0 and math.isnan(m["grip_released"])
    # the fitness is read from the record of the state at sim_time - dt (its count includes the step
    # that fell): the lead there, and the trolley there
    assert m["beyond_lead"] == pytest.approx(rec.fitness - V * (rec.sim_time - dt), abs=1e-12)
    f = round(rec.sim_time / dt) - 1  # that record; qpos[s] is the state after step s, at (s + 1) dt

    def front_x(q: np.ndarray) -> float:
        data = mujoco.MjData(o.model)
        data.qpos[:] = q
        mujoco.mj_kinematics(o.model, data)
        return float(data.site("front_wheel").xpos[0])

    at_fall = front_x(qpos[f - 1]) - front_x(o.model.qpos0)
    assert m["trolley_travel"] == pytest.approx(at_fall, abs=1e-12)
    end_step = round(2.0 / dt)
    assert abs(front_x(qpos[end_step - 1]) - front_x(o.model.qpos0) - at_fall) > 1e-3  # not the t_end one


def test_the_pull_is_positive_when_the_trolley_pulls_the_robot_forward():
    ahead, behind, towed = (_stand(t_end=3.0, trolley_speed=s) for s in (V, -V, 0.1))
    # a trolley leading ahead pulls, one backing away holds the robot back, a faster one pulls harder
    assert behind.metrics["hand_pull"] < 0 < ahead.metrics["hand_pull"] < towed.metrics["hand_pull"]
    assert behind.fitness < 0 < ahead.fitness < towed.fitness


def test_the_grip_sensor_reads_the_handles_force_on_the_hand():
    # the convention hand_pull and hand_support rest on: the x of a grip's force sensor is the
    # force of the connect constraint on the hand (its site1), i.e. of the handle on the hand
    o = registry.oracles.get("acroban")({"t_end": 0.2})
    model, rig = o.model, o.compiled.attachment("trolley")
    data = mujoco.MjData(model)
    data.ctrl[rig.actuator] = 0.3  # the wheels drive the trolley forward, away from the hands
    for _ in range(50):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    eq = model.equality("l_hand").id
    rows = (data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (data.efc_id == eq)
    on_hand = data.efc_force[rows]
    grip = data.sensordata[rig.grips[0]:rig.grips[0] + 3]
    assert on_hand[0] > 0.1  # the handle pulls the left hand forward
    assert grip[0] == pytest.approx(on_hand[0], abs=0.01)  # the rest: the 10 g grip body's own inertia


def test_devlearn_evaluate_prints_the_tow_measures(capsys):
    walk = Path(__file__).resolve().parent.parent / "models" / "acroban" / "gaits" / "walk.json"
    assert main(["evaluate", "--params", str(walk), "--oracle-opt", "t_end=0.5", "--oracle-opt", "threads=1"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert set(TOW_METRICS) <= set(rec["metrics"])
    assert rec["metrics"]["beyond_lead"] == pytest.approx(rec["fitness"] - V * 0.5, abs=1e-12)
