"""The optimizer contract for every registered optimizer: the growing box, pickling, seeding, options."""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from devlearn.box import Box
from devlearn.errors import ConfigError
from devlearn.evaluation import Status
from devlearn.optimizers.base import Feedback
from devlearn.registry import optimizers

# (registry name, options): every optimizer and the variants whose box handling differs.
VARIANTS = [
    ("cma", {}),
    ("cma", {"diagonal": True, "popsize": 6}),
    ("pso", {"batch_size": 7}),
    ("ng:DE", {"batch_size": 5}),
    ("ng:OnePlusOne", {"batch_size": 4}),
    ("ng:TBPSA", {"batch_size": 6}),
    ("ng:DE", {"batch_size": 5, "bounds": "projection"}),
    ("cma", {"restarts": "bipop", "popsize": 4}),
    ("pi2", {"batch_size": 8}),
    ("pi2", {"batch_size": 8, "diagonal": False}),
    ("pi2", {"batch_size": 8, "covariance": "decay"}),
    ("pgpe", {"pairs": 3}),
    ("pgpe", {"pairs": 2, "normalization": "none", "positive_sigma": False}),
    ("random-search", {"batch_size": 5}),
    ("nsga2", {"pop_size": 6}),
    ("nsga2", {"pop_size": 4, "eliminate_duplicates": False}),
]
IDS = [f"{n}{'-' + '-'.join(f'{k}={v}' for k, v in o.items()) if o else ''}" for n, o in VARIANTS]


def make(name, dim, seed=0, options=None):
    return optimizers.get(name)(dim, np.random.default_rng(seed), options)


def random_feedback(x: np.ndarray, rng: np.random.Generator) -> Feedback:
    """Losses and statuses as the loop makes them: ok, fell (worse) and diverged (worst)."""
    n = len(x)
    status = tuple(rng.choice([Status.OK, Status.OK, Status.FAILED, Status.DIVERGED], size=n))
    fitness = np.where([s is Status.DIVERGED for s in status], np.nan, rng.normal(0.0, 1.0, n))
    loss = np.array([-f if s is Status.OK else (2 - f if s is Status.FAILED else 12.0) for f, s in zip(fitness, status)])
    return Feedback(x, fitness, status, loss)


@st.composite
def growing_boxes(draw):
    """A dimension, a first box with some frozen parameters, and a sequence of grown boxes."""
    dim = draw(st.integers(1, 6))
    center = np.array(draw(st.lists(st.floats(-3, 3), min_size=dim, max_size=dim)))
    half = np.array(draw(st.lists(st.one_of(st.just(0.0), st.floats(1e-3, 3)), min_size=dim, max_size=dim)))
    boxes = [Box(center - half, center + half)]
    for _ in range(draw(st.integers(1, 6))):
        grow_low = np.array(draw(st.lists(st.one_of(st.just(0.0), st.floats(0, 2)), min_size=dim, max_size=dim)))
        grow_up = np.array(draw(st.lists(st.one_of(st.just(0.0), st.floats(0, 2)), min_size=dim, max_size=dim)))
        b = boxes[-1]
        boxes.append(Box(b.low - grow_low, b.up + grow_up))
    asks = draw(st.lists(st.integers(1, 3), min_size=len(boxes), max_size=len(boxes)))
    return dim, boxes, asks


def record_raw_asks(opt):
    """Wrap the instance's ``_ask`` to keep what the optimizer itself returned (before the base
    class's round-off clipping), so the test checks the optimizer, not the safety net."""
    raw: list[np.ndarray] = []
    inner = opt._ask

    def _ask(box):
        x = np.asarray(inner(box), dtype=float)
        raw.append(x.copy())
        return x

    opt._ask = _ask
    return raw


@pytest.mark.parametrize("name,options", VARIANTS, ids=IDS)
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=growing_boxes(), seed=st.integers(0, 2**32 - 1))
def test_every_candidate_lies_in_the_current_box(name, options, data, seed):
    dim, boxes, asks = data
    if name == "cma" and dim == 1:
        with pytest.raises(ConfigError, match="at least 2"):
            make(name, dim, seed, options)
        return
    opt = make(name, dim, seed, options)
    raw = record_raw_asks(opt)
    feedback_rng = np.random.default_rng(seed)
    for box, n in zip(boxes, asks):
        for _ in range(n):
            x = opt.ask(box)
            tol = 1e-12 * (1 + np.abs(box.low) + np.abs(box.up))
            assert np.all(raw[-1] >= box.low - tol) and np.all(raw[-1] <= box.up + tol), (box.low, box.up, raw[-1])
            assert box.contains(x)
            assert np.array_equal(x[:, ~box.free], np.broadcast_to(box.low[~box.free], x[:, ~box.free].shape))
            opt.tell(random_feedback(x, feedback_rng))


def grow(box: Box, k: int) -> Box:
    """A deterministic growth step: one more frozen parameter released, the others widened."""
    low, up = box.low.copy(), box.up.copy()
    frozen = np.flatnonzero(~box.free)
    if frozen.size:
        up[frozen[0]] += 0.3
    low[box.free] -= 0.05 * (k + 1)
    up[box.free] += 0.02
    return Box(low, up)


def drive(opt, box: Box, steps: int, rng: np.random.Generator, start: int = 0) -> tuple[list[np.ndarray], Box]:
    asked = []
    for k in range(start, start + steps):
        x = opt.ask(box)
        asked.append(x)
        opt.tell(random_feedback(x, rng))
        box = grow(box, k)
    return asked, box


@pytest.mark.parametrize("name,options", VARIANTS, ids=IDS)
def test_pickled_mid_run_resumes_to_identical_asks(name, options):
    dim = 7
    first = Box(np.r_[-1.0, -1.0, 0.5, 0.0, 0.0, 0.0, 0.0], np.r_[1.0, 2.0, 0.5, 0.0, 0.0, 0.5, 0.0])
    opt = make(name, dim, 3, options)
    _, box = drive(opt, first, 4, np.random.default_rng(1))
    clone = pickle.loads(pickle.dumps(opt))
    a, _ = drive(opt, box, 3, np.random.default_rng(2), start=4)
    b, _ = drive(clone, box, 3, np.random.default_rng(2), start=4)
    for xa, xb in zip(a, b):
        assert np.array_equal(xa, xb)


@pytest.mark.parametrize("name,options", VARIANTS, ids=IDS)
def test_same_seed_same_run_and_another_seed_another(name, options):
    box = Box(-np.ones(4), np.ones(4))
    runs = [drive(make(name, 4, seed, options), box, 3, np.random.default_rng(0))[0] for seed in (5, 5, 6)]
    assert all(np.array_equal(p, q) for p, q in zip(runs[0], runs[1]))
    assert not all(np.array_equal(p, q) for p, q in zip(runs[0], runs[2]))


def test_no_optimizer_touches_the_global_rngs():
    import torch

    from devlearn.optimizers.nevergrad_adapter import import_nevergrad

    import_nevergrad()  # (its import is guarded separately, see below)
    import cma  # noqa: F401

    np_state = np.random.get_state()
    torch_state = torch.random.get_rng_state().clone()
    for name, options in VARIANTS:
        drive(make(name, 5, 0, options), Box(-np.ones(5), np.ones(5)), 3, np.random.default_rng(0))
    after = np.random.get_state()
    assert np.array_equal(after[1], np_state[1]) and after[2] == np_state[2]
    assert torch.equal(torch.random.get_rng_state(), torch_state)


@pytest.mark.slow
def test_importing_nevergrad_through_devlearn_leaves_numpy_global_rng_alone():
    code = (
        "import numpy as np\n"
        "s = np.random.get_state()\n"
        "from devlearn.optimizers.nevergrad_adapter import import_nevergrad\n"
        "import_nevergrad()\n"
        "t = np.random.get_state()\n"
        "assert (s[1] == t[1]).all() and s[2] == t[2], 'nevergrad import moved np.random'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# -- options -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name,typo,accepted",
    [("cma", "popsiz", "popsize"), ("pso", "batchsize", "batch_size"), ("ng:DE", "bound_penalti", "bound_penalty"),
     ("pi2", "elitness", "eliteness"), ("pgpe", "lr_mu", "lr_mean")],
)
def test_a_misspelled_option_is_a_one_line_error_naming_the_accepted_ones(name, typo, accepted):
    with pytest.raises(ConfigError) as err:
        make(name, 3, 0, {typo: "1"})
    msg = str(err.value)
    assert "\n" not in msg and typo in msg and accepted in msg and name in msg


@pytest.mark.parametrize(
    "name,options,problem",
    [("cma", {"sigma0": "0"}, "sigma0"), ("pi2", {"learning_rate": "1.5"}, "learning_rate"),
     ("pi2", {"covariance": "full"}, "covariance"), ("pgpe", {"normalization": "rank"}, "normalization"),
     ("pso", {"bound_penalty": "0"}, "bound_penalty"), ("ng:PSO", {"bounds": "clip"}, "bounds"),
     ("ng:PSO", {"bound_penalty": "2"}, "bounds=projection only"),
     ("cma", {"restarts": "lpop"}, "restarts")],
)
def test_bad_option_values_are_one_line_errors(name, options, problem):
    with pytest.raises(ConfigError) as err:
        make(name, 3, 0, options)
    assert "\n" not in str(err.value) and problem in str(err.value)


def test_cli_strings_are_converted_by_type():
    opt = make("cma", 3, 0, {"popsize": "7", "diagonal": "true", "sigma0": "0.1"})
    assert (opt.options.popsize, opt.options.diagonal, opt.options.sigma0) == (7, True, 0.1)
    x = opt.ask(Box(-np.ones(3), np.ones(3)))
    assert x.shape == (7, 3)


def test_nevergrad_names_are_exact_and_unknown_ones_are_listed():
    from devlearn.optimizers.nevergrad_adapter import nevergrad_names

    names = nevergrad_names()
    assert "PSO" in names and "NGOpt" in names and len(names) > 400
    assert optimizers.get("ng:TwoPointsDE").name == "ng:TwoPointsDE"
    with pytest.raises(ConfigError) as err:
        optimizers.get("ng:PSOO")
    assert "ng:" in str(err.value) and "\n" not in str(err.value)


def test_a_sequential_nevergrad_optimizer_refuses_batches():
    with pytest.raises(ConfigError) as err:
        make("ng:Cobyla", 3)
    assert "batch_size" in str(err.value) and "accepted: 1" in str(err.value)
    opt = make("ng:Cobyla", 3, 0, {"batch_size": 1})
    assert opt.ask(Box(-np.ones(3), np.ones(3))).shape == (1, 3)


def _numpy_refuses_float_of_an_array() -> bool:
    try:
        float(np.zeros(1))
    except TypeError:
        return True
    return False


@pytest.mark.skipif(not _numpy_refuses_float_of_an_array(), reason="nevergrad's metamodel works with this numpy")
def test_nevergrads_metamodel_failing_under_this_numpy_is_one_line_saying_what_works(tmp_path, capsys):
    """nevergrad 1.0.12's metamodel calls float() on a one-element array, which numpy 2.4 refuses; NGOpt
    picks a metamodel in one dimension at any batch size, in a few more at batch_size=1 (or small budgets)."""
    import devlearn
    from devlearn.cli import main
    from devlearn.errors import OptimizerFailed

    with pytest.raises(OptimizerFailed) as err:
        devlearn.minimize(lambda x: float(np.sum(x ** 2)), -1.0, 1.0, dim=5, optimizer="ng:NGOpt", seed=0,
                          options={"batch_size": 1}, budget=1000)
    line = str(err.value)
    assert "\n" not in line and line.startswith("optimizer 'ng:NGOpt': nevergrad ") and f"numpy {np.__version__}" in line
    assert "NGOpt chose ParametrizedMetaModel" in line and "another optimizer (cma, ng:TwoPointsDE)" in line, line
    assert line.endswith("or with batch_size=2 NGOpt chooses CMA > CMAbounded"), line
    rc = main(["run", "--oracle", "function", "--oracle-opt", "function=sphere", "--oracle-opt", "dim=1",
               "--optimizer", "ng:NGOpt", "--optimizer-opt", "batch_size=1", "--optimizer-opt", "budget=300",
               "--evaluations", "300", "--out", str(tmp_path / "r"), "--no-progress", "--workers", "1"])
    err_line = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err_line and "NGOpt chose MetaModel for 1 dimensions" in err_line, err_line


def test_cli_rejects_a_misspelled_optimizer_option(tmp_path, capsys):
    from devlearn.cli import main

    rc = main(["run", "--oracle", "synthetic", "--optimizer", "pi2", "--optimizer-opt", "eliteness_h=3",
               "--iterations", "1", "--out", str(tmp_path / "r"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2 and "eliteness_h" in err and "eliteness" in err and "learning_rate" in err


def test_devlearn_list_shows_every_optimizer_with_a_description(capsys):
    from devlearn.cli import main

    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("cma", "pso", "pi2", "pgpe", "random-search", "hill-climber", "nsga2", "ng:<Name>"):
        line = next(line for line in out.splitlines() if line.strip().startswith(name + " "))
        assert len(line.split()) > 3, line


# -- box following, specifically -------------------------------------------------------------------
def test_cma_keeps_its_mean_at_the_same_point_when_the_box_grows():
    opt = make("cma", 4, 0)
    box = Box(np.r_[-1.0, -1.0, 0.2, 0.0], np.r_[1.0, 1.0, 0.2, 0.0])
    rng = np.random.default_rng(0)
    for _ in range(5):
        opt.tell(random_feedback(opt.ask(box), rng))
    before = opt._phenotype_mean()
    bigger = Box(np.r_[-3.0, -1.5, 0.0, -0.5], np.r_[3.0, 1.5, 0.5, 0.5])
    opt._follow(bigger)
    assert np.allclose(opt._phenotype_mean(), before, atol=1e-12)
    assert np.allclose(opt.es.opts["maxstd"], bigger.width / 3)
    stds = opt.es.stds
    assert np.isclose(stds[3], 0.25 * bigger.width[3], rtol=1e-6)  # released: sigma0 * width
    assert np.isclose(stds[2], 0.25 * bigger.width[2], rtol=1e-6)
    assert np.all(stds <= bigger.width / 3 * (1 + 1e-6))


@pytest.mark.parametrize("name", ["pi2", "pgpe"])
def test_gaussian_optimizers_restart_a_released_parameter_at_sigma0(name):
    opt = make(name, 3, 0)
    box = Box(np.r_[-1.0, 0.0, 0.0], np.r_[1.0, 0.0, 1.0])
    drive(opt, box, 1, np.random.default_rng(0))
    opt.ask(Box(np.r_[-1.0, -0.4, 0.0], np.r_[1.0, 0.4, 1.0]))
    std = np.sqrt(np.diag(opt.covar)) if name == "pi2" else opt.std
    assert np.isclose(std[1], 0.25 * 0.8)
    assert np.all(std <= np.r_[2.0, 0.8, 1.0] / 3 + 1e-12)


def test_nevergrad_penalises_the_projected_distance():
    opt = make("pso", 2, 0, {"batch_size": 40, "bound_penalty": 5.0})
    box = Box(np.r_[-1.0, 0.0], np.r_[1.0, 0.0])
    x = opt.ask(box)
    moved = opt._moved.copy()
    assert moved.max() > 0  # nevergrad's swarm starts partly outside the first box
    told = []
    opt.ng_optimizer.tell = lambda cand, loss: told.append(loss)
    opt.tell(Feedback(x, np.zeros(40), tuple([Status.OK] * 40), np.zeros(40)))
    assert np.allclose(told, 5.0 * moved)


def test_nevergrad_searches_its_own_unit_cube_mapped_onto_the_growing_box():
    opt = make("ng:PSO", 3, 0, {"batch_size": 40})
    small = Box(np.r_[-1.0, 0.0, 2.0], np.r_[1.0, 0.0, 4.0])
    x = opt.ask(small)
    u = np.array([c.value for c in opt._asked])
    assert np.all((u >= 0) & (u <= 1)) and np.allclose(x, small.low + u * small.width)
    assert np.all(x[:, 1] == 0.0)  # frozen: held whatever nevergrad proposes
    opt.tell(Feedback.from_loss(x, np.zeros(40)))
    big = Box(np.r_[-2.0, -1.0, 0.0], np.r_[2.0, 1.0, 4.0])
    x = opt.ask(big)  # the same optimizer (nothing rebuilt), its cube mapped onto the new box
    u = np.array([c.value for c in opt._asked])
    assert np.allclose(x, big.low + u * big.width) and np.ptp(x[:, 1]) > 0.5


@pytest.mark.parametrize("name,widen", [("cma", "keep"), ("cma", "scale"), ("pi2", "keep"), ("pi2", "scale"),
                                        ("pgpe", "keep"), ("pgpe", "scale")])
def test_widen_keeps_or_stretches_the_standard_deviations(name, widen):
    opt = make(name, 3, 0, {"widen": widen})
    box = Box(-np.ones(3), np.ones(3))
    rng = np.random.default_rng(0)
    for _ in range(6):
        opt.tell(random_feedback(opt.ask(box), rng))

    def stds():
        return opt.es.stds.copy() if name == "cma" else (
            np.sqrt(np.diag(opt.covar)) if name == "pi2" else opt.std.copy())

    before = stds()
    wider = Box(np.r_[-1.0, -1.5, -1.0], np.r_[1.0, 1.5, 1.0])  # the middle parameter widens by 1.5
    opt.ask(wider)
    after = stds()
    expected = before * (np.r_[1.0, 1.5, 1.0] if widen == "scale" else 1.0)
    expected = np.minimum(expected, wider.width / 3)
    assert np.allclose(after, expected, rtol=1e-6)
