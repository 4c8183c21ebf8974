"""Any black-box problem: devlearn.minimize, the function oracle through run and campaign, exact
budgets, scalar boxes, generic Feedback, start points and the out-of-box rule."""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import sys

import numpy as np
import pytest

import devlearn
from devlearn.box import Box
from devlearn.coordinates import CoordinateLayout
from devlearn.errors import ConfigError
from devlearn.evaluation import Status
from devlearn.maturation import MotorSpace, get_case
from devlearn.optimizers.base import Feedback, OutOfBox
from devlearn.registry import optimizers, oracles
from devlearn.run import RunConfig, run
from devlearn.seeding import optimizer_rng
from devlearn.testfunctions import get_function, growing_box


def scalar_sphere(x):
    return float(np.sum((np.asarray(x) - 1.0) ** 2))


USER_FUNCTIONS = """
import numpy as np

def positive_raises(x):
    if x[0] > 0:
        raise ValueError(f"x[0] = {x[0]} > 0")
    return float(np.sum(x ** 2))

def batch_positive_raises(x):
    if np.any(x[:, 0] > 0):
        raise ValueError("a row has x[0] > 0")
    return np.sum(x ** 2, axis=1)

def text(x):
    return "1.0"

def vector(x):
    return np.asarray(x) * 2.0

def always_raises(x):
    raise RuntimeError("the simulator is not installed")

def always_nan(x):
    return float("nan")
"""


@pytest.fixture
def user_functions(tmp_path, monkeypatch):
    """A module of user functions, importable as ``userfuncs:<name>``."""
    (tmp_path / "userfuncs.py").write_text(USER_FUNCTIONS)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "userfuncs"
    sys.modules.pop("userfuncs", None)


def function_oracle(name, **options):
    return oracles.get("function")({"function": f"userfuncs:{name}", "dim": 3, "low": "-1", "up": "1", **options})


@pytest.mark.parametrize("name", ["cma", "hill-climber", "random-search", "pi2", "pgpe", "pso", "ng:TwoPointsDE", "nsga2"])
def test_minimize_takes_a_scalar_function_and_meets_the_budget_exactly(name):
    res = devlearn.minimize(scalar_sphere, -5.0, 5.0, dim=4, optimizer=name, budget=97, seed=3)
    assert res.nfev == 97 and res.history.x.shape == (97, 4) and res.history.loss.shape == (97,)
    assert res.success and res.status == 0 and res.nit == len(res.trace)
    k = int(np.argmin(res.history.loss))
    assert res.fun == res.history.loss[k] and np.array_equal(res.x, res.history.x[k])
    assert res.fun == pytest.approx(scalar_sphere(res.x)) and np.all(np.abs(res.history.x) <= 5.0)
    assert res.trace[-1] == (97, res.fun)


def test_minimize_is_reproducible_and_vectorized_gives_the_same_run():
    vec = lambda x: np.sum((np.atleast_2d(x) - 1.0) ** 2, axis=1)  # noqa: E731
    a = devlearn.minimize(scalar_sphere, -5.0, 5.0, dim=3, budget=200, seed=1)
    b = devlearn.minimize(vec, -5.0, 5.0, dim=3, budget=200, seed=1, vectorized=True)
    assert np.array_equal(a.history.x, b.history.x) and a.fun < 1e-3


def test_minimize_follows_a_growing_box_and_refuses_non_finite_values():
    fn = get_function("sphere", 5)
    res = devlearn.minimize(fn, fn.low, fn.up, dim=5, budget=300, vectorized=True, box=growing_box(fn))
    first = res.history.x[res.history.ask == 0]
    assert np.all(np.abs(first - fn.box.center) <= 0.1 * 5.0 + 1e-12)  # 10 % open at first
    with pytest.raises(ValueError, match="finite"):
        devlearn.minimize(lambda x: float("nan"), -1.0, 1.0, dim=2, budget=10)


def test_a_cma_generation_may_be_assembled_from_several_asks():
    box = Box(-1.0, 1.0, dim=3)
    opt = optimizers.get("cma")(3, optimizer_rng(0), {"popsize": 6})
    assert opt.next_batch_size() == 6
    x = opt.ask(box, n=4)
    opt.tell(Feedback.from_loss(x, np.sum(x**2, axis=1)))
    assert opt.next_batch_size() == 2 and opt.es.countiter == 0
    x = opt.ask(box)
    assert x.shape == (2, 3)
    opt.tell(Feedback.from_loss(x, np.sum(x**2, axis=1)))
    assert opt.es.countiter == 1 and opt.next_batch_size() == 6


@pytest.mark.parametrize("restarts", ["ipop", "bipop"])
def test_cma_restarts_by_pycmas_criteria_and_resumes_identically(restarts):
    fn = get_function("rastrigin", 4)
    opt = optimizers.get("cma")(4, optimizer_rng(2), {"restarts": restarts, "popsize": 6})
    for _ in range(400):
        x = opt.ask(fn.box)
        opt.tell(Feedback.from_loss(x, fn(x)))
        if len(opt.runs) >= 3:
            break
    assert len(opt.runs) >= 3 and opt.runs[0]["stop"]
    assert any(r["popsize"] > 6 for r in opt.runs)
    twin = pickle.loads(pickle.dumps(opt))
    assert np.array_equal(opt.ask(fn.box), twin.ask(fn.box))


@pytest.mark.parametrize("name", ["cma", "pi2", "pgpe"])
def test_gaussian_optimizers_start_at_the_neutral_point_or_x0(name):
    box = Box(np.zeros(3), np.ones(3) * 4, neutral=[0.5, 3.0, 1.0])
    opt = optimizers.get(name)(3, optimizer_rng(0))
    opt.ask(box)
    mean = opt._phenotype_mean() if name == "cma" else opt.mean
    assert np.allclose(mean, box.neutral)
    opt = optimizers.get(name)(3, optimizer_rng(0), {"x0": "1,2,3"})
    opt.ask(box)
    assert np.allclose(opt._phenotype_mean() if name == "cma" else opt.mean, [1, 2, 3])
    with pytest.raises(ConfigError, match="x0"):
        optimizers.get(name)(3, optimizer_rng(0), {"x0": "9"}).ask(box)


def test_the_motor_space_box_carries_the_neutral_posture():
    oracle = oracles.get("synthetic")()
    box = MotorSpace(oracle.layout, get_case("none")).box(0.0)
    assert np.array_equal(box.neutral, oracle.layout.neutral()) and not np.allclose(box.neutral, box.center)


def test_ask_raises_beyond_round_off_and_clips_round_off():
    class Sloppy(optimizers.get("random-search")):
        over = 0.0

        def _ask(self, box, n=None):
            return np.full((2, box.dim), box.up + self.over)

    box = Box(0.0, 1.0, dim=2)
    opt = Sloppy(2, optimizer_rng(0))
    opt.over = 1e-14
    assert np.array_equal(opt.ask(box), np.ones((2, 2)))
    opt = Sloppy(2, optimizer_rng(0))
    opt.over = 1e-6
    with pytest.raises(OutOfBox, match="outside the box"):
        opt.ask(box)


def test_box_broadcasts_scalars_and_checks_the_neutral_point():
    b = Box(-5.0, 5.0, dim=3)
    assert b.dim == 3 and np.array_equal(b.low, -5 * np.ones(3)) and np.array_equal(b.neutral, np.zeros(3))
    assert Box(np.zeros(2), 1.0).up.tolist() == [1.0, 1.0]
    with pytest.raises(ValueError, match="dim"):
        Box(-5.0, 5.0)
    with pytest.raises(ValueError, match="neutral"):
        Box(0.0, 1.0, dim=2, neutral=2.0)
    assert pickle.loads(pickle.dumps(b)) == b and Box(0.0, 1.0, dim=2, neutral=0.2) != Box(0.0, 1.0, dim=2)


def test_feedback_has_generic_fields_and_the_robot_alias():
    fb = Feedback.from_loss(np.zeros((2, 1)), np.array([1.0, 2.0]))
    assert fb.status == (Status.OK, Status.OK) and np.array_equal(fb.score, [-1.0, -2.0]) and fb.fitness is fb.score


def test_a_coordinate_layout_gates_coordinates_by_group():
    layout = CoordinateLayout.of(4, -1.0, 1.0, groups=[1, 1, 2, 3], neutral=0.5)
    box = MotorSpace(layout, get_case("case1")).box(0.0)
    assert np.all(box.width[:2] > 0) and np.all(box.width[2:] == 0) and np.all(box.low[2:] == 0.5)
    assert MotorSpace(layout, get_case("none")).box(0.0) == Box(-1.0, 1.0, dim=4, neutral=0.5)


def test_the_function_oracle_runs_through_run_and_resumes(tmp_path):
    cfg = RunConfig(oracle="function", oracle_options={"function": "rastrigin", "dim": 4, "groups": [1, 1, 2, 2]},
                    optimizer="cma", case="case1", iterations=6, seed=1)
    run(cfg, tmp_path / "r")
    best = json.loads((tmp_path / "r" / "best.json").read_text())
    assert best["metrics"]["value"] == pytest.approx(-best["fitness"])
    o = oracles.get("function")({"function": "numpy:linalg.norm", "dim": 2, "low": "-1", "up": "1"})
    rec = pickle.loads(pickle.dumps(o)).evaluate(np.array([[1.0, 1.0], [0.0, 0.0]]), [None, None])
    assert [r.fitness for r in rec] == [-np.sqrt(2.0), 0.0]
    bad = oracles.get("function")({"function": "numpy:log", "dim": 1, "low": "-1", "up": "1", "vectorized": "true"})
    assert bad.evaluate(np.array([[-0.5]]), [None])[0].status is Status.ERROR


@pytest.mark.slow
def test_the_function_oracle_runs_a_campaign(tmp_path):
    spec = tmp_path / "c.toml"
    spec.write_text(
        '[grid]\noracle = "function"\noracle_options = { function = "sphere", dim = 3 }\ncases = ["case1", "none"]\n'
        'seeds = 1\nevaluations = 40\n[[grid.optimizers]]\nname = "cma"\n[[grid.optimizers]]\nname = "pso"\n'
        'options = { batch_size = 10 }\n')
    r = subprocess.run([sys.executable, "-m", "devlearn", "campaign", str(spec), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "out").rglob("summary.json"))) == 4


@pytest.mark.parametrize("vectorized", [False, True])
def test_one_failing_point_costs_only_its_own_record(user_functions, vectorized):
    name = "batch_positive_raises" if vectorized else "positive_raises"
    oracle = function_oracle(name, vectorized=str(vectorized).lower())
    x = np.array([[-0.5, 0.1, 0.2], [0.5, 0.0, 0.0], [-0.1, -0.2, 0.3], [0.25, 0.0, 0.0]])
    rec = oracle.evaluate(x, [None] * 4)
    assert [r.status for r in rec] == [Status.OK, Status.ERROR, Status.OK, Status.ERROR]
    assert rec[0].metrics["value"] == pytest.approx(0.3) and rec[2].metrics["value"] == pytest.approx(0.14)
    if vectorized:  # the batch raised: each point alone, as a batch of one
        assert rec[1].metrics["error"] == "ValueError: a row has x[0] > 0"
    else:  # each point its own exception, type and message
        assert rec[1].metrics["error"] == "ValueError: x[0] = 0.5 > 0"
        assert rec[3].metrics["error"] == "ValueError: x[0] = 0.25 > 0"
    assert all(math.isnan(r.fitness) for r in rec[1::2])


@pytest.mark.parametrize("name,message", [
    ("text", "the function returned a str ('1.0'), expected a number"),
    ("vector", "the function returned an array of shape (3,), expected a scalar"),
    ("always_nan", "the function returned nan"),
])
def test_a_value_that_is_not_one_finite_number_is_an_error_record_saying_so(user_functions, name, message):
    rec = function_oracle(name).evaluate(np.zeros((2, 3)), [None, None])
    assert [r.status for r in rec] == [Status.ERROR] * 2 and rec[0].metrics["error"] == message


@pytest.mark.parametrize("name,quote", [
    ("always_raises", "candidate 0: RuntimeError: the simulator is not installed"),
    ("always_nan", "candidate 0: the function returned nan"),
])
def test_a_run_whose_first_batch_all_failed_is_an_error_quoting_the_first(user_functions, name, quote, tmp_path, capsys):
    from devlearn.cli import main

    code = main(["run", "--oracle", "function", "--oracle-opt", f"function=userfuncs:{name}", "--oracle-opt", "dim=3",
                 "--oracle-opt", "low=-1", "--oracle-opt", "up=1", "--optimizer", "cma", "--iterations", "3",
                 "--workers", "1", "--no-progress", "--out", str(tmp_path / "r")])
    out, err = capsys.readouterr()
    line = err.strip()
    assert code == 1 and not out and "\n" not in line, (code, out, err)
    assert "first batch (iteration 0)" in line and "7 error" in line and quote in line, line
    assert "fell" not in line and "fall" not in line
    assert not (tmp_path / "r" / "summary.json").exists()


def test_notes_of_a_function_run_name_its_own_failure_never_a_fall(user_functions, tmp_path, capsys):
    from devlearn.registry import schedules
    from devlearn.schedules.base import IterationSummary

    schedule = schedules.get("gradient")()
    schedule.update(IterationSummary(3, 40, 10, math.nan, -1.0, 1.0, 1.0, (("error", 10),)))
    assert schedule.note.startswith("no candidate was evaluated (10 error)") and "fell" not in schedule.note
    schedule.update(IterationSummary(4, 50, 10, math.nan, -1.0, 1.0, 1.0, (("fell", 8), ("diverged", 2))))
    assert schedule.note.startswith("no rollout stood (8 fell, 2 diverged)")
    from devlearn.cli import main

    code = main(["run", "--oracle", "function", "--oracle-opt", "function=userfuncs:positive_raises", "--oracle-opt",
                 "dim=3", "--oracle-opt", "low=-1", "--oracle-opt", "up=1", "--optimizer", "cma", "--case", "none",
                 "--iterations", "2", "--workers", "1", "--out", str(tmp_path / "r")])
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert code == 0 and summary["status_counts"]["error"] > 0 and summary["status_counts"]["ok"] > 0
    assert summary["best_note"] == "the best candidate that ended ok"
    assert "iteration 2/2" in err and "failed " in err and "fall" not in err and "fell" not in err, err


# -- devlearn.minimize in scipy's terms --------------------------------------------------------------
def test_minimize_returns_scipys_optimize_result_and_takes_scipys_bounds():
    from scipy.optimize import Bounds, OptimizeResult

    a = devlearn.minimize(scalar_sphere, -5.0, 5.0, dim=3, budget=60, seed=2)
    assert isinstance(a, OptimizeResult) and {"x", "fun", "nfev", "nit", "success", "status", "message"} <= set(a)
    assert a.success and a.nfev == 60 and a.message == "spent the budget of 60 evaluations"
    assert not hasattr(a, "loss")  # one name for the best value: scipy's fun
    for bounds in ([(-5.0, 5.0)] * 3, Bounds([-5.0] * 3, [5.0] * 3), Box(-5.0, 5.0, dim=3)):
        b = devlearn.minimize(scalar_sphere, bounds=bounds, budget=60, seed=2)
        assert np.array_equal(a.history.x, b.history.x) and a.fun == b.fun
    with pytest.raises(ConfigError, match="coordinate 1 is unbounded"):
        devlearn.minimize(scalar_sphere, bounds=[(-1, 1), (None, 1)], budget=10)
    with pytest.raises(ConfigError, match="not both"):
        devlearn.minimize(scalar_sphere, low=-1.0, up=1.0, bounds=[(-1, 1)], budget=10)


def test_minimize_takes_an_optimizer_instance_as_the_test_functions_did():
    fn = get_function("sphere", 3)
    opt = optimizers.get("cma")(3, optimizer_rng(4))
    res = devlearn.minimize(fn, bounds=fn.box, optimizer=opt, budget=50, vectorized=True, box=growing_box(fn))
    twin = devlearn.minimize(fn, bounds=fn.box, optimizer="cma", seed=4, budget=50, vectorized=True, box=growing_box(fn))
    assert res.nfev == 50 and np.array_equal(res.history.x, twin.history.x)
    assert not hasattr(devlearn.testfunctions, "minimize")  # one minimize
    with pytest.raises(ConfigError, match="comes with its options"):
        devlearn.minimize(fn, bounds=fn.box, optimizer=opt, seed=1, budget=10, vectorized=True)


@pytest.mark.parametrize("style", ["intermediate_result", "xk", "StopIteration"])
def test_a_callback_sees_the_best_so_far_after_each_ask_and_may_stop_the_run(style):
    seen = []

    def by_result(intermediate_result):
        seen.append((intermediate_result.nfev, intermediate_result.fun, intermediate_result.x.copy()))
        return intermediate_result.nfev >= 18

    def by_point(xk):
        seen.append(xk.copy())
        return len(seen) == 3

    def by_raising(xk):
        seen.append(xk)
        if len(seen) == 3:
            raise StopIteration

    callback = {"intermediate_result": by_result, "xk": by_point, "StopIteration": by_raising}[style]
    res = devlearn.minimize(scalar_sphere, -5.0, 5.0, dim=2, optimizer="cma", options={"popsize": 6}, budget=600,
                            callback=callback)
    assert not res.success and res.status == 99 and res.nfev == 18 and res.nit == 3 == len(seen)
    assert res.message == "the callback asked to stop after 18 of 600 evaluations"
    if style == "intermediate_result":
        nfev, fun, x = seen[-1]
        assert nfev == 18 and fun == res.fun and np.array_equal(x, res.x)
    else:
        assert np.array_equal(seen[-1], res.x)


@pytest.mark.parametrize("name", ["cma", "pi2", "pgpe", "pso"])
def test_x0_has_one_rule_for_minimize_and_the_option_refused_beyond_round_off_clipped_within(name):
    box = Box(-5.0, 5.0, dim=3)
    start = optimizers.get(name)(3, optimizer_rng(0), {"x0": (0.0, 5.0 + 1e-13, -5.0 - 1e-13)}).start_point(box)
    assert start.tolist() == [0.0, 5.0, -5.0]  # round-off clipped, as Box.check_inside does
    want = r"1 parameter lies outside the box: x0\[1\] = 7 not in \[-5, 5\]"
    with pytest.raises(ConfigError, match=rf"optimizer '{name}' option 'x0': {want}"):
        optimizers.get(name)(3, optimizer_rng(0), {"x0": "0,7,0"}).ask(box)
    with pytest.raises(ConfigError, match=rf"^x0: {want}"):
        devlearn.minimize(scalar_sphere, -5.0, 5.0, dim=3, x0=[0.0, 7.0, 0.0], optimizer=name, budget=10)


def test_minimize_refuses_an_x0_outside_the_box_and_values_that_are_not_one_number():
    with pytest.raises(ConfigError, match=r"x0: 1 parameter lies outside the box: x0\[1\] = 7 not in \[-5, 5\]"):
        devlearn.minimize(scalar_sphere, -5.0, 5.0, dim=3, x0=[0.0, 7.0, 0.0], budget=10)
    res = devlearn.minimize(scalar_sphere, -5.0, 5.0, dim=3, x0=[1.0, 2.0, 3.0], budget=10)
    assert res.nfev == 10
    with pytest.raises(TypeError, match=r"^the function returned a str \('1.0'\), expected a number \(at x = "):
        devlearn.minimize(lambda x: "1.0", -1.0, 1.0, dim=2, budget=10)
    with pytest.raises(ValueError, match=r"^the function returned an array of shape \(3,\), expected a scalar"):
        devlearn.minimize(lambda x: np.asarray(x) * 2, -1.0, 1.0, dim=3, budget=10)
    assert devlearn.minimize(lambda x: np.array([scalar_sphere(x)]), -1.0, 1.0, dim=2, budget=10).nfev == 10


# -- scipy's call: x0 second, method, args, tol, options; seed=None -----------------------------------
def shifted_sphere(x, centre=1.0, scale=1.0):
    return scale * float(np.sum((np.asarray(x) - centre) ** 2))


def test_x0_second_as_scipy_orders_it_is_the_start_point_and_low_up_still_the_box():
    x0 = np.array([1.0, -2.0, 3.0])
    scipy_order = devlearn.minimize(scalar_sphere, x0, bounds=[(-5.0, 5.0)] * 3, budget=40, seed=5)
    named = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, x0=x0, budget=40, seed=5)
    centre = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, budget=40, seed=5)
    assert np.array_equal(scipy_order.history.x, named.history.x)
    assert not np.array_equal(scipy_order.history.x, centre.history.x)  # x0 was not read as anything else
    box = devlearn.minimize(scalar_sphere, -5.0, 5.0, dim=3, budget=40, seed=5)
    low_named_up = devlearn.minimize(scalar_sphere, -5.0, up=5.0, dim=3, budget=40, seed=5)
    assert np.array_equal(box.history.x, centre.history.x) and np.array_equal(box.history.x, low_named_up.history.x)


@pytest.mark.parametrize("call, line", [
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(4), budget=10),
     r"^bounds: x0 alone is a start point, and devlearn's optimizers search a finite box; accepted: "
     r"bounds=\[\(lo, hi\)\] \* 4 \(or one pair per coordinate\), or low=, up=$"),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), x0=np.zeros(2), bounds=[(-1, 1)] * 2),
     r"^x0: given twice: as the second argument \(scipy's x0\) and as x0=; give one$"),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), (), bounds=[(-1, 1)] * 2),
     r"^bounds: given beside two positional arguments after fun, .*pass args= by name$"),
    (lambda: devlearn.minimize(scalar_sphere, -1.0, 1.0, None, dim=2),
     r"^minimize: takes at most 2 positional arguments after fun, got 3"),
    (lambda: devlearn.minimize(scalar_sphere, -1.0, 1.0, low=-1.0, dim=2), r"^low: given twice"),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, method="BFGS"),
     r"^method: unknown name 'BFGS' \(scipy's methods are not devlearn's optimizers\); accepted: cma, "),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, method="pso", optimizer="cma"),
     r"^method: names 'pso' and optimizer= names 'cma'; give one"),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, jac=lambda x: 2 * x),
     r"^jac: devlearn's optimizers use function values only; drop jac$"),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, constraints=[{"type": "ineq"}]),
     r"^constraints: devlearn's optimizers search a box only"),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, options={"maxiter": 5}),
     r"^optimizer 'cma' option 'maxiter': unknown option; accepted: "),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, tol=-1.0), r"^tol: must be a finite"),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, tol=1e-3, patience=0),
     r"^patience: must be an integer >= 1"),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, patience=10), r"^patience: needs tol="),
    (lambda: devlearn.minimize(scalar_sphere, np.zeros(2), bounds=[(-1, 1)] * 2, seed=-1), r"^seed: must be"),
])
def test_a_call_in_scipys_form_that_cannot_run_names_its_own_mistake_in_one_line(call, line):
    with pytest.raises(ConfigError, match=line) as err:
        call()
    assert "\n" not in str(err.value)


def test_method_args_and_options_are_read_as_scipy_reads_them():
    bounds = [(-5.0, 5.0)] * 3
    by_method = devlearn.minimize(shifted_sphere, np.zeros(3), bounds=bounds, method="pso", budget=60, seed=1)
    by_name = devlearn.minimize(shifted_sphere, np.zeros(3), bounds=bounds, optimizer="pso", budget=60, seed=1)
    assert np.array_equal(by_method.history.x, by_name.history.x)
    res = devlearn.minimize(shifted_sphere, np.zeros(3), bounds=bounds, args=(2.0, 3.0), budget=60, seed=1)
    assert res.fun == pytest.approx(shifted_sphere(res.x, 2.0, 3.0))  # fun(x, *args)
    np.testing.assert_allclose(res.history.loss, [shifted_sphere(x, 2.0, 3.0) for x in res.history.x])
    lone = devlearn.minimize(shifted_sphere, np.zeros(3), bounds=bounds, args=2.0, budget=60, seed=1)
    np.testing.assert_allclose(lone.history.loss, [shifted_sphere(x, 2.0) for x in lone.history.x])
    popsize = devlearn.minimize(shifted_sphere, np.zeros(3), bounds=bounds, options={"popsize": 6}, budget=60, seed=1)
    assert np.bincount(popsize.history.ask).tolist() == [6] * 10  # scipy's options are the method's


def test_seed_none_draws_fresh_entropy_and_the_result_records_it():
    a = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, budget=30)
    b = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, budget=30)
    assert a.seed != b.seed and not np.array_equal(a.history.x, b.history.x)
    again = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, budget=30, seed=a.seed)
    assert again.seed == a.seed and np.array_equal(again.history.x, a.history.x)
    assert devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, budget=30, seed=7).seed == 7
    opt = optimizers.get("cma")(3, optimizer_rng(4))
    assert devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, optimizer=opt, budget=30).seed is None


def test_tol_stops_on_pycmas_criteria_for_cma_and_on_a_stalled_best_for_every_optimizer():
    from scipy.optimize import rosen

    from devlearn.blackbox import CONVERGED

    full = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, budget=3000, seed=1)
    assert full.nfev == 3000 and full.status == 0  # no tol: the budget is spent exactly
    # cma: pycma's own criteria, the generic window made too long to fire
    own = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 3, budget=3000, seed=1, tol=0.0, patience=10**6)
    assert own.status == CONVERGED and own.success and own.nfev < 3000
    assert own.message.startswith(f"stopped on tol after {own.nfev} of 3000 evaluations: the optimizer's own "
                                  "criteria hold (tolfun")
    assert np.array_equal(own.history.x, full.history.x[:own.nfev])  # the same run, stopped
    # 10-D Rosenbrock, as pycma's fmin runs it: stops by itself well before the budget
    rosenbrock = devlearn.minimize(rosen, np.zeros(10), bounds=[(-5.0, 5.0)] * 10, budget=50_000, tol=1e-11, seed=1)
    assert rosenbrock.status == CONVERGED and rosenbrock.nfev < 10_000 and rosenbrock.fun < 1e-8
    # the generic rule, for an optimizer without criteria of its own
    tol, patience = 1e-3, 50
    rs = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 2, optimizer="random-search", budget=20_000,
                           seed=0, tol=tol, patience=patience)
    best = rs.history.best_so_far
    assert rs.status == CONVERGED and rs.nfev < 20_000 and best[-1 - patience] - best[-1] <= tol
    assert rs.message.endswith(f"improved by no more than tol=0.001 over the last {patience} evaluations")
    last_ask = rs.history.ask == rs.history.ask[-1]
    before = best[~last_ask]
    assert not before[-1 - patience] - before[-1] <= tol  # it stopped at the first ask where the rule held
    seen = []
    watched = devlearn.minimize(scalar_sphere, bounds=[(-5.0, 5.0)] * 2, optimizer="random-search", budget=20_000,
                                seed=0, tol=tol, patience=patience, callback=lambda xk: seen.append(xk))
    assert watched.nfev == rs.nfev and len(seen) == watched.nit  # the callback saw the last ask too
