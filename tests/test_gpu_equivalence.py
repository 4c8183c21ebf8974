"""benchmarks/gpu_equivalence.py pools the chunks of one comparison into one table's records."""

from pathlib import Path

import devlearn  # noqa: F401  (imported first: the checkout on the path below must not shadow the installed package)

ROOT = Path(__file__).resolve().parent.parent


def _chunk(case: str, n: int, offset: float) -> dict:
    rows = [["ok", offset + i, 9.0] for i in range(n)] + [["ok", 0.014, 9.0]]  # n gaits, then the neutral one
    return {"cases": [case] * n + ["neutral"], "params": [[offset + i] for i in range(n)] + [[0.0]],
            "records": {"cpu": rows, "mjx-f32": rows}, "neutral": {"cpu": {"energy": 1.0}, "mjx-f32": {}},
            "times": {"cpu": 1.0, "mjx-f32": 10.0}}


def test_chunks_pool_their_gaits_and_keep_one_neutral_gait_at_the_end(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are scripts of the checkout, not of the package
    from benchmarks.gpu_equivalence import merged

    a, b = _chunk("case1", 2, 0.0), _chunk("case3", 3, 100.0)
    b["records"]["cpu~1e-06"] = b["records"]["cpu"]  # a pass only one chunk has is left out
    m = merged([a, b])
    assert m["cases"] == ["case1", "case1", "case3", "case3", "case3", "neutral"]
    assert [p[0] for p in m["params"]] == [0.0, 1.0, 100.0, 101.0, 102.0, 0.0]
    assert set(m["records"]) == {"cpu", "mjx-f32"} and [r[1] for r in m["records"]["cpu"]] == [0, 1, 100, 101, 102, 0.014]
    assert m["times"] == {"cpu": 2.0, "mjx-f32": 20.0} and m["neutral"]["cpu"] == {"energy": 1.0}
    assert merged([a]) is a


def test_random_gaits_are_kept_by_their_draw_and_drawn_again_exactly(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))
    from benchmarks.gpu_equivalence import drawn_again, gaits, merged
    from devlearn.oracles.acroban import AcrobanOracle

    a, b = _chunk("case1", 2, 0.0), _chunk("case3", 3, 100.0)
    for d, seed in ((a, 0), (b, 1)):
        d.pop("params")
        d["draws"] = [{"n": 1, "psi": 1.0, "seed": seed}]
    assert merged([a, b])["draws"] == [{"n": 1, "psi": 1.0, "seed": 0}, {"n": 1, "psi": 1.0, "seed": 1}]
    oracle = AcrobanOracle({"t_end": 0.1})
    x, labels = drawn_again(oracle, merged([a, b])["draws"])
    first, second = gaits(oracle, 1, 1.0, 0), gaits(oracle, 1, 1.0, 1)
    assert (x[:5] == first[0][:5]).all() and (x[5:10] == second[0][:5]).all() and (x[-1] == first[0][-1]).all()
    assert labels == first[1][:-1] + second[1][:-1] + ["neutral"]
