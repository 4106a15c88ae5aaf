import math

import pytest

from tasking.events import EventError, Expression


@pytest.mark.parametrize(
    ("source", "env", "value"),
    [
        ("0.75 / max(velocity, 0.05)", {"velocity": 0.25}, 3.0),
        ("0.75 / max(velocity, 0.05)", {"velocity": 0.0}, 15.0),
        ("count == 3 and own > opponent", {"count": 3, "own": 2, "opponent": 1}, True),
        ("count == 3 and own > opponent", {"count": 2, "own": 2, "opponent": 1}, False),
        ("stable / unstable if unstable > 0 else None", {"stable": 3, "unstable": 0}, None),
        ("stable / unstable if unstable > 0 else None", {"stable": 3, "unstable": 2}, 1.5),
        ("not a or b", {"a": True, "b": False}, False),
        ("1 < x <= 3", {"x": 3}, True),
        (
            "sqrt(x ** 2 + 9) - abs(-1) + floor(2.7) + ceil(0.2) + round(1.26, 1)",
            {"x": 4},
            5 - 1 + 2 + 1 + 1.3,
        ),
        ("-x % 4 + x // 3", {"x": 5}, 3 + 1),
    ],
)
def test_expressions_evaluate(source, env, value):
    got = Expression(source).evaluate(env)
    assert got == pytest.approx(value) if isinstance(value, float) else got == value


@pytest.mark.parametrize(
    "source",
    [
        "__import__('os').system('true')",
        "x.real",
        "open('f')",
        "[1, 2]",
        "'text'",
        "lambda: 1",
        "x[0]",
        "(y := 2)",
        "a is b",
        "min(*xs)",
        "max(x, key=abs)",
    ],
)
def test_anything_but_arithmetic_is_refused(source):
    with pytest.raises(EventError) as exc:
        Expression(source)
    assert exc.value.field == "expression"


def test_names_and_runtime_errors():
    e = Expression("a / b + c")
    assert e.names == {"a", "b", "c"}
    with pytest.raises(EventError, match="no parameter 'c'") as exc:
        e.evaluate({"a": 1, "b": 2}, "op.within")
    assert exc.value.field == "op.within"
    with pytest.raises(EventError, match="division by zero"):
        e.evaluate({"a": 1, "b": 0, "c": 1})
    with pytest.raises(EventError, match="not a finite number"):
        Expression("a > 1").number({"a": 2})
    with pytest.raises(EventError, match="not a finite number"):
        Expression("a * 1e308 * 10").number({"a": 1.0})
    assert Expression("2 * a").number({"a": 1.5}) == 3.0
    assert math.isclose(Expression("a").number({"a": 1}), 1.0)


def test_expressions_compare_by_source():
    assert Expression("a + 1") == Expression("a + 1")
    assert Expression("a + 1") != Expression("a+1")
    with pytest.raises(EventError, match="does not parse"):
        Expression("a +")
    with pytest.raises(EventError, match="non-empty"):
        Expression("  ")
