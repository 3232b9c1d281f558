import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hybrid import ModelError
from hybrid.conditions import relations
from hybrid.expr import FUNCTIONS, Scope, parse, parse_condition, parse_number, symbols, to_text

X, Y = symbols("x y")
H = [ca.SX.sym(f"h[{k}]") for k in range(3)]
SCOPE = Scope(names={"x": X, "y": Y}, arrays={"h": H})


def value(text, x=0.7, y=-0.3, h=(1.0, 2.0, 3.0)):
    sx = parse_number(text, SCOPE, "test")
    f = ca.Function("f", [X, Y, *H], [sx])
    return float(f(x, y, *h))


@pytest.mark.parametrize("text, expected", [
    ("sin(x)", math.sin(0.7)), ("cos(x)", math.cos(0.7)), ("tan(x)", math.tan(0.7)),
    ("asin(x)", math.asin(0.7)), ("acos(x)", math.acos(0.7)), ("atan(x)", math.atan(0.7)),
    ("atan2(y, x)", math.atan2(-0.3, 0.7)), ("sinh(x)", math.sinh(0.7)), ("cosh(x)", math.cosh(0.7)),
    ("tanh(x)", math.tanh(0.7)), ("exp(x)", math.exp(0.7)), ("log(x)", math.log(0.7)),
    ("sqrt(x)", math.sqrt(0.7)), ("abs(y)", 0.3), ("sign(y)", -1.0), ("floor(y)", -1.0),
    ("ceil(x)", 1.0), ("min(x, y, 0.1)", -0.3), ("max(x, y, 0.1)", 0.7), ("hypot(x, y)", math.hypot(0.7, -0.3)),
    ("x**2 - 2*x*y + 1/x", 0.49 + 0.42 + 1 / 0.7), ("-x + +y", -1.0), ("pi", math.pi),
    ("x if y < 0 else 2*x", 0.7), ("x if y > 0 else 2*x", 1.4), ("h[0] + h[2]", 4.0), ("h[1 + 1]", 3.0),
    ("min(h)", 1.0), ("max(h, x)", 3.0), ("min(h, y)", -0.3), ("sum(h)", 6.0), ("argmin(h)", 0.0),
    ("argmax(h)", 2.0), ("interp(h, h, x + 1.5)", 2.2), ("interp(h, h, 2*h[0] + 0.5)", 2.5),
])
def test_numbers_and_functions_match_python(text, expected):
    assert value(text) == pytest.approx(expected, rel=1e-14, abs=1e-15)


def test_every_whitelisted_function_is_tested():
    covered = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "exp", "log",
               "sqrt", "abs", "sign", "floor", "ceil", "min", "max", "hypot", "sum", "argmin", "argmax",
               "interp"}
    # interp2 (a 2-D table needs a grid of grids): tests/test_compose.py, test_a_2d_table_...
    assert covered | {"interp2"} == set(FUNCTIONS)


@pytest.mark.parametrize("text, piece, column", [
    ("x.real", "x.real", 1),
    ("y + x[0]", "x[0]", 5),
    ("foo(x)", "foo", 1),
    ("__import__('os').system('echo hi')", "__import__", 1),
    ("(lambda: 1)()", "lambda: 1", 2),
    ("x + z", "z", 5),
    ("[k for k in x]", "[k for k in x]", 1),
    ("'text'", "'text'", 1),
    ("x % 2", "x % 2", 1),
    ("sin(x, y)", "sin(x, y)", 1),
    ("max(x)", "max(x)", 1),
    ("sin(x=1)", "sin(x=1)", 1),
    ("h", "h", 1),
    ("sum(x)", "sum(x)", 1),
    ("argmin(h, h)", "argmin(h, h)", 1),
    ("h[5]", "h[5]", 1),
    ("h[0.5]", "h[0.5]", 1),
    ("h[0:2]", "h[0:2]", 1),
    ("x + (y < 1)", "(y < 1)", 6),
    ("not x", "x", 5),
    ("x ** y ** 1e999", "1e999", 11),
])
def test_rejected_expressions_name_piece_and_column(text, piece, column):
    with pytest.raises(ModelError) as info:
        parse(text, SCOPE, where="mode 'm', flow of 'x'")
    message = str(info.value)
    assert "mode 'm', flow of 'x'" in message
    assert f"'{piece}'" in message or piece in message
    assert f"column {column}" in message
    assert text in message


def test_syntax_error_is_a_model_error_with_column():
    with pytest.raises(ModelError, match="syntax error at column"):
        parse("x +* 2", SCOPE, "guard")


def test_conditions_become_relations():
    cond = parse_condition("x <= 0 and (y > 1 or not x == y)", SCOPE, "guard")
    kinds = [(r.kind, str(r.g)) for r in relations(cond)]
    assert kinds == [("le", "x"), ("lt", "(1-y)"), ("eq", "(x-y)")]
    chained = parse_condition("0 < x < 1", SCOPE, "guard")
    assert [str(r.g) for r in relations(chained)] == ["(-x)", "(x-1)"]


def test_number_is_not_a_condition():
    with pytest.raises(ModelError, match="not a boolean condition"):
        parse_condition("x + 1", SCOPE, "transition 't', guard")
    with pytest.raises(ModelError, match="expected a number"):
        parse_number("x < 1", SCOPE, "flow")


def test_symbolic_index_selects_element_and_nan_outside():
    i = ca.SX.sym("i")
    scope = Scope(names={"x": X, "i": i}, arrays={"h": H})
    sx = parse_number("h[i] * x", scope, "t")
    f = ca.Function("f", [X, i, *H], [sx])
    assert [float(f(2.0, k, 1.0, 2.0, 3.0)) for k in range(3)] == [2.0, 4.0, 6.0]
    assert math.isnan(float(f(2.0, 3, 1.0, 2.0, 3.0)))
    assert math.isnan(float(f(2.0, 0.5, 1.0, 2.0, 3.0)))


# Random expression trees built with CasADi, printed to text and parsed back.
_leaves = st.sampled_from(["x", "y"]) | st.floats(-5, 5, allow_nan=False).map(lambda v: round(v, 3))
_unary = st.sampled_from(["sin", "cos", "exp", "atan", "tanh", "abs", "neg", "sq"])
_binary = st.sampled_from(["+", "-", "*", "/", "atan2", "min", "max", "hypot", "ite"])


def _build(tree):
    if not isinstance(tree, tuple):
        return {"x": X, "y": Y}[tree] if isinstance(tree, str) else ca.SX(tree)
    op, *args = tree
    a = [_build(t) for t in args]
    table = {"sin": ca.sin, "cos": ca.cos, "exp": ca.exp, "atan": ca.atan, "tanh": ca.tanh, "abs": ca.fabs,
             "neg": lambda u: -u, "sq": lambda u: u ** 2}
    if op in table:
        return table[op](a[0])
    return {"+": lambda: a[0] + a[1], "-": lambda: a[0] - a[1], "*": lambda: a[0] * a[1], "/": lambda: a[0] / a[1],
            "atan2": lambda: ca.atan2(a[0], a[1]), "min": lambda: ca.fmin(a[0], a[1]),
            "max": lambda: ca.fmax(a[0], a[1]), "hypot": lambda: ca.hypot(a[0], a[1]),
            "ite": lambda: ca.if_else(a[0] < a[1], a[0], a[1] * 2)}[op]()


_trees = st.recursive(_leaves, lambda kids: st.tuples(_unary, kids) | st.tuples(_binary, kids, kids), max_leaves=12)


@given(_trees, st.floats(-2, 2), st.floats(-2, 2))
def test_printed_sx_parses_back_to_the_same_function(tree, x, y):
    sx = _build(tree)
    try:
        text = to_text(sx)
    except ModelError as exc:
        # CasADi folds e.g. x/0 into a multiplication by inf, which no model file can hold.
        assert "non-finite" in str(exc)
        return
    back = parse_number(text, Scope(names={"x": X, "y": Y}), "roundtrip")
    f = ca.Function("f", [X, Y], [sx, back])
    a, b = (float(v) for v in f(x, y))
    assert (math.isnan(a) and math.isnan(b)) or a == b or (math.isinf(a) and a == b)
    assert to_text(back) == text


def test_to_text_of_numbers_is_exact():
    assert float(to_text(0.1 + 0.2)) == 0.1 + 0.2
    with pytest.raises(ModelError):
        to_text(float("nan"))
    with pytest.raises(ModelError):
        to_text(object())
    assert to_text(np.float64(2.5)) == "2.5"


def test_argmin_takes_the_first_of_equal_elements():
    scope = Scope(names={"x": X}, arrays={"h": H})
    f = ca.Function("f", [*H], [parse_number("argmin(h)", scope, "t"), parse_number("argmax(h)", scope, "t")])
    assert [float(v) for v in f(2.0, 1.0, 1.0)] == [1.0, 0.0]
    assert [float(v) for v in f(5.0, 7.0, 7.0)] == [0.0, 1.0]
    empty = Scope(names={}, arrays={"e": []})
    assert float(ca.evalf(parse_number("argmin(e)", empty, "t"))) == -1.0
    assert float(ca.evalf(parse_number("min(e, 4)", empty, "t"))) == 4.0
    with pytest.raises(ModelError, match="empty array"):
        parse_number("min(e)", empty, "t")


def test_a_long_python_built_sum_prints_as_a_chain_and_reads_back():
    """SX built in Python prints without recursion, and a left-associative chain prints
    without nesting parentheses, so that hybrid.grammar (nesting bounded at 64) reads it back."""
    x, y = symbols("x y")
    total = x
    for k in range(5000):
        total = total + k * y - x / (k + 1)
    text = to_text(total)
    assert text.count("(") < 3 * 5000  # parentheses only around products and quotients
    back = parse(text, Scope(names={"x": x, "y": y}), "sum")
    assert float(ca.Function("f", [x, y], [back - total])(1.3, 0.7)) == pytest.approx(0.0, abs=1e-6)
    assert to_text(x - (y - x)) == "x-(y-x)" and to_text((x - y) - x) == "x-y-x"
