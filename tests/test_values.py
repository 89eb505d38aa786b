"""The shared value helpers (optimizer/base/values.py): one message per kind of bad per-joint
value, wherever it is checked (the problem, the box, the plants)."""

import math

import numpy as np
import pytest

from workcycle.optimizer.base.errors import InputError
from workcycle.optimizer.base.values import fmt_numbers, one_line, per_joint


def test_a_scalar_is_repeated_and_the_copy_is_read_only():
    given = np.array([1.0, 2.0, 3.0])
    a = per_joint("v", given, 3)
    given[0] = 9.0
    assert a.tolist() == [1.0, 2.0, 3.0] and not a.flags.writeable
    assert per_joint("v", 2, 4).tolist() == [2.0] * 4


@pytest.mark.parametrize("value, kwargs, reason", [
    ([1, 2], {}, "expected a scalar or 3 values, one per joint, got shape (2,)"),
    ("abc", {}, "expected a number or 3 numbers, got 'abc'"),
    ([0, -1, 0], {"lo": 0.0}, "expected finite values >= 0, got (0, -1, 0)"),
    ([1, 0, 1], {"lo": 0.0, "lo_open": True}, "expected finite values > 0, got (1, 0, 1)"),
    ([0.5, 2, 0], {"lo": 0.0, "hi": 1.0}, "expected finite values in [0, 1], got (0.5, 2, 0)"),
    ([1, math.nan, 1], {}, "expected finite values, got (1, nan, 1)"),
    ([1, math.inf, 1], {"lo": 0.0}, "expected finite values >= 0, got (1, inf, 1)"),
    ([1, math.nan, 1], {"lo": 0.0, "allow_inf": True}, "expected finite values >= 0 (or inf), got (1, nan, 1)"),
])
def test_bad_values_name_the_field_and_the_reason(value, kwargs, reason):
    with pytest.raises(InputError) as e:
        per_joint("damping", value, 3, **kwargs)
    assert (e.value.field, e.value.reason) == ("damping", reason)


def test_inf_passes_where_allowed():
    assert per_joint("max_jerk", [1.0, math.inf, 2.0], 3, lo=0.0, lo_open=True, allow_inf=True)[1] == math.inf


def test_messages_on_one_line():
    assert one_line("a\n\n  b  \nc") == "a; b; c"
    assert fmt_numbers([1, 2.5, 1e-7]) == "(1, 2.5, 1e-07)"
