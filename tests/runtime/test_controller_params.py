"""ControllerParams checks itself: every setting finite and in its range, one clear error."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from motiongraph.runtime.controller import ControllerParams


def test_the_defaults_are_valid():
    p = ControllerParams()
    assert p.blend == "crossfade" and p.stand_plan_share == Fraction(2, 3)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"blend": "cut"}, r"blend must be 'crossfade' or 'inertialize', not 'cut'"),
        ({"input_halflife_s": 0.0}, r"input_halflife_s must be positive, not 0\.0"),
        ({"arrive_radius_m": -0.5}, r"arrive_radius_m must be positive, not -0\.5"),
        ({"plan_budget_s": math.inf}, r"plan_budget_s must be finite, not inf"),
        ({"horizon_s": math.nan}, r"horizon_s must be finite, not nan"),
        ({"heading_assist_deg_s": -5.0}, r"heading_assist_deg_s must be 0 or more, not -5\.0"),
        ({"stand_delay_s": -1.0}, r"stand_delay_s must be 0 or more"),
        ({"transition_weight": "0.1"}, r"transition_weight must be a number, not '0\.1'"),
        ({"max_expansions": 0}, r"max_expansions must be a whole number of at least 1, not 0"),
        ({"plan_expansions": 1.5}, r"plan_expansions must be a whole number"),
        ({"prefetch_edges": True}, r"prefetch_edges must be a whole number"),
        ({"foot_lock": 1}, r"foot_lock must be True or False, not 1"),
        ({"plan_radius_share": 1.5}, r"plan_radius_share must be in \(0, 1\], not 1\.5"),
        ({"quick_min_share": 0.0}, r"quick_min_share must be positive"),
        ({"stand_plan_share": Fraction(1)}, r"stand_plan_share must be in \(0, 1\), not 1"),
    ],
)
def test_an_invalid_setting_raises_one_precise_value_error(changes, message):
    with pytest.raises(ValueError, match=message):
        ControllerParams(**changes)


def test_zero_is_allowed_where_it_means_off():
    p = ControllerParams(heading_assist_deg_s=0.0, stand_delay_s=0.0, transition_weight=0.0)
    assert p.heading_assist_deg_s == 0.0


def test_numpy_numbers_are_accepted():
    p = ControllerParams(max_expansions=np.int64(400), horizon_s=np.float64(1.5))
    assert p.max_expansions == 400 and p.horizon_s == 1.5
