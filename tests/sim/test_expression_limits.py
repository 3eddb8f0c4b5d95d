"""The bounds of path expressions: each limit refuses with its number named, and expressions
within the limits evaluate to the same values as the equivalent numpy code."""

from __future__ import annotations

import numpy as np
import pytest

from varact.errors import ValidationError
from varact.guidance.paths._expression import (
    MAX_CONSTANT,
    MAX_DEPTH,
    MAX_EXPONENT,
    MAX_LENGTH,
    compile_expression,
)


@pytest.mark.parametrize(("text", "limit"), [
    ("9**9**9", f"{MAX_EXPONENT:g}"),
    ("t*10**10**10", f"{MAX_EXPONENT:g}"),
    ("t**(-101)", f"{MAX_EXPONENT:g}"),
    ("1e13*t", f"{MAX_CONSTANT:g}"),
    ("1" + "0" * 400, f"{MAX_CONSTANT:g}"),
    ("t+" * (MAX_LENGTH // 2) + "t", f"{MAX_LENGTH}"),
    ("-" * (MAX_DEPTH + 1) + "t", f"{MAX_DEPTH}"),
    ("(" * 300 + "t" + ")" * 300, "valid numpy expression"),
])
def test_expression_limits_are_named(text, limit):
    with pytest.raises(ValidationError) as info:
        compile_expression("x", text)
    assert limit in str(info.value)


@pytest.mark.parametrize(("text", "expected"), [
    ("-" * (MAX_DEPTH - 3) + "t", lambda t: (-1.0) ** (MAX_DEPTH - 3) * t),
    ("t**100 + 2**10", lambda t: t**100 + 1024.0),
    ("(2**10)**20", lambda t: np.full_like(t, 2.0**200)),
    ("7 % 2 * t", lambda t: t),
    ("1e12 * t / 1e12", lambda t: t),
])
def test_expressions_within_the_limits_evaluate_exactly(text, expected):
    t = np.linspace(-1.0, 1.0, 11)
    np.testing.assert_allclose(compile_expression("x", text)(t), expected(t), rtol=1e-15)


def test_integer_literals_evaluate_as_floats():
    # 3**40 is exact in Python integers; in floats it is the nearest double, so evaluation
    # never builds big integers
    value = compile_expression("x", "3**40 + 0*t")(np.zeros(1))
    assert value[0] == float(3**40)
