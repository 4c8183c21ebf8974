"""The Python examples of docs/black-box.md's ``devlearn.minimize`` section run as written, and say
what they show: a page whose examples no longer run, or no longer give what their comments say, fails."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

PAGE = Path(__file__).resolve().parents[1] / "docs" / "black-box.md"


def minimize_examples() -> list[str]:
    """The ```python blocks of the page's ``devlearn.minimize`` section, in order."""
    text = PAGE.read_text()
    section = text[text.index("## `devlearn.minimize`"):text.index("## The `function` oracle")]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_minimize_examples_run_and_give_what_their_comments_say():
    blocks = minimize_examples()
    assert len(blocks) == 2
    page: dict = {}  # one namespace, as a reader runs the page from the top
    exec(compile(blocks[0], f"{PAGE}:first example", "exec"), page)
    res = page["res"]
    assert res.nfev == 2000 and res.success and len(res.history.x) == 2000 and res.fun < 1e-3
    exec(compile(blocks[1], f"{PAGE}:scipy's call", "exec"), page)
    res, again, fit = page["res"], page["again"], page["fit"]
    assert res.status == 1 and res.success and 2000 < res.nfev < 20_000  # "4,000 to 8,000": a fresh seed each time
    assert res.message.startswith(f"stopped on tol after {res.nfev} of 50000 evaluations: ")
    assert isinstance(res.seed, int) and again.seed == res.seed
    np.testing.assert_array_equal(again.history.x, res.history.x)  # "the same run, point for point"
    np.testing.assert_allclose(fit.x, [2.0, 2.0, 2.0], atol=1e-3)  # args=(2.0, 3.0) reached fun
    assert fit.nfev == 600 and fit.nit == 50 and fit.seed == 0
