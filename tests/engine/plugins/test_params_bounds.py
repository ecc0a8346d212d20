"""α grids and lists are finite and bounded in their model, the bound in the message: every stage
taking an ``AlphaSpec`` (and ``lfgraph decode --refocus``) refuses an absurd grid before it runs."""

import math

import pytest
from pydantic import BaseModel, ValidationError

from lfgraph.params import MAX_ABS_ALPHA, MAX_ALPHAS, AlphaRange, AlphaSpec


class _Stage(BaseModel):
    alpha: AlphaSpec


@pytest.mark.parametrize(("spec", "message"), [
    ({"start": -10, "stop": 10, "step": 0.002}, f"holds 10001 α values, at most {MAX_ALPHAS}"),  # 20 / 0.002 + 1
    ({"start": -1, "stop": 1, "step": math.inf}, "finite number"),
    ({"start": math.nan, "stop": 1, "step": 0.1}, "finite number"),
    ({"start": -2 * MAX_ABS_ALPHA, "stop": 0, "step": 1e3}, f"greater than or equal to {-MAX_ABS_ALPHA:g}"),
    ([0.0, math.nan], "finite number"),
    ([0.5] * (MAX_ALPHAS + 1), f"at most {MAX_ALPHAS} items"),
    ([], "at least 1 item"),
])
def test_an_absurd_alpha_spec_is_refused_naming_the_bound(spec, message):
    with pytest.raises(ValidationError, match=message):
        _Stage(alpha=spec)


def test_the_largest_grid_allowed_is_allowed():
    grid = AlphaRange(start=0, stop=(MAX_ALPHAS - 1) * 0.5, step=0.5)
    assert len(grid.values()) == MAX_ALPHAS and grid.values()[-1] == (MAX_ALPHAS - 1) * 0.5
