"""Sound proofs: interval enclosures, branch and bound, certificates (docs/verification.md, "Proofs")."""

import copy
import json
import math

import casadi as ca
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from mpmath import iv

import hybrid
from models import bouncing_ball, thermostat
from verification import check_certificate, check_lyapunov, prove_invariant, prove_lyapunov
from verification.lyapunov import lie_derivative
from verification.certificate import _evaluate as mp_evaluate
from verification.intervals import evaluate
from verification.points import point_value
from verification.tape import compile_tape

LIN = hybrid.Automaton("lin", ["x", "y"], {}, [hybrid.Mode("m", {"x": "-x + y", "y": "-x - y**3"})], [],
                       {"mode": "m", "state": {"x": 1.0, "y": 0.0}})
UNSTABLE = hybrid.Automaton("unstable", ["x", "y"], {}, [hybrid.Mode("m", {"x": "x + y", "y": "-x + 0.1*y"})], [],
                            {"mode": "m", "state": {"x": 1.0, "y": 0.0}})

# Every elementary function of the DSL, with boxes inside its domain.
EXPRESSIONS = [
    ("x*y - x/y", (0.5, 3.0)), ("sin(x) + cos(y) + tan(x/4)", (-3.0, 3.0)), ("exp(x) - log(y)", (0.1, 3.0)),
    ("sqrt(x) + sqrt(max(y, 0))", (0.0, 3.0)), ("asin(x/3) + acos(y/3) + atan(x*y)", (-3.0, 3.0)),
    ("atan2(y, x)", (0.1, 3.0)), ("atan2(y, x)", (-3.0, 3.0)), ("sinh(x) + cosh(y) - tanh(x*y)", (-3.0, 3.0)),
    ("abs(x - y) + sign(x) + floor(y) + ceil(x)", (-3.0, 3.0)), ("min(x, y) * max(x, 2*y)", (-3.0, 3.0)),
    ("hypot(x, y) + x**2 + y**3 - x**4", (-3.0, 3.0)), ("x**2.5 + y**-2 + x**y", (0.2, 3.0)),
    ("(x if x > y else y**2) + (1 if x >= 0 and y < 1 else -1)", (-3.0, 3.0)), ("x**2 - 2*x*y + y**2", (-3.0, 3.0)),
]


def _compiled(text):
    model = hybrid.Automaton("e", ["x", "y"], {}, [hybrid.Mode("m", {"x": "0", "y": "0"})], [],
                             {"mode": "m", "state": {"x": 0.0, "y": 0.0}})
    view = hybrid.symbolic(model)
    expr = view.expression("m", text)
    xs = [view.symbols["x"], view.symbols["y"]]
    return compile_tape(xs, [expr]), ca.Function("f", [ca.vertcat(*xs)], [expr])


@settings(max_examples=40, deadline=None)
@given(case=st.sampled_from(EXPRESSIONS), data=st.data())
def test_every_enclosure_holds_the_exact_value_of_every_point_of_its_box(case, data):
    """The search's float-and-arb enclosure and the checker's mpmath one both contain the
    value at points of the box, computed at 200 bits by the checker's evaluator."""
    text, (low, high) = case
    tape, _ = _compiled(text)
    corners = [sorted(data.draw(st.tuples(st.floats(low, high), st.floats(low, high)))) for _ in range(2)]
    lo, hi = [c[0] for c in corners], [c[1] for c in corners]
    out_lo, out_hi, _ = evaluate(tape, lo, hi)
    old = iv.prec
    iv.prec = 200
    try:
        box_mp, _ = mp_evaluate(tape, [iv.mpf([a, b]) for a, b in zip(lo, hi)])
        for _ in range(5):
            point = [data.draw(st.floats(a, b)) for a, b in zip(lo, hi)]
            (exact,), _ = mp_evaluate(tape, [iv.mpf(p) for p in point])
            if exact is None:  # undefined at the point (a jump's own edge, say): then not finite on the box
                assert out_lo[0] != out_lo[0] or exact is None
                continue
            value = exact.mid  # the reference is a 200-bit interval around the exact value
            if out_lo[0] == out_lo[0]:
                assert out_lo[0] <= value <= out_hi[0], (text, lo, hi, point)
            if box_mp[0] is not None:
                assert box_mp[0].a <= value <= box_mp[0].b, (text, lo, hi, point)
    finally:
        iv.prec = old


def test_an_enclosure_is_nan_where_the_float_function_is_undefined_somewhere():
    tape, _ = _compiled("sqrt(x) + log(y)")
    assert math.isnan(evaluate(tape, [-1.0, 1.0], [1.0, 2.0])[0][0])
    assert math.isnan(evaluate(tape, [1.0, -1.0], [2.0, 2.0])[0][0])
    assert not math.isnan(evaluate(tape, [0.0, 1.0], [1.0, 2.0])[0][0])


def test_exact_identities_stay_exact_at_a_point():
    tape, _ = _compiled("9.81*x*y - y*x*9.81")
    (value,) = point_value(tape, [0.3, -1.7])
    assert value.is_zero()


def test_a_stable_linear_system_is_proved_and_its_certificate_checks():
    report = prove_lyapunov(LIN, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, exclude=0.1)
    assert report.proved
    assert check_certificate(LIN, json.loads(json.dumps(report.certificate))).ok


def test_an_unstable_system_is_falsified_at_a_point_checked_in_floats():
    report = prove_lyapunov(UNSTABLE, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, exclude=0.1)
    (finding,) = report.findings
    assert finding.outcome == "falsified"
    x, y = finding.counterexample["x"], finding.counterexample["y"]
    assert 2 * x * (x + y) + 2 * y * (-x + 0.1 * y) >= 0 and x * x + y * y >= 0.01


def test_a_budget_too_small_leaves_the_proof_undecided_with_the_volume_left():
    report = prove_lyapunov(LIN, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, exclude=0.1, max_boxes=9)
    (finding,) = report.findings
    assert finding.outcome == "undecided"
    assert 0 < finding.volume_left <= 1 and finding.undecided_boxes
    assert not check_certificate(LIN, report.certificate).conditions[0]["status"] == "verified"


def test_the_ball_conserves_energy_in_flight_and_loses_it_at_a_bounce():
    ball = bouncing_ball.build()
    region = {"x": (0, 10), "v": (-15, 15)}
    report = prove_lyapunov(ball, "g*x + v**2/2", region, strict=False)
    assert [f.outcome for f in report.findings] == ["proved", "proved"]
    assert check_certificate(ball, report.certificate).ok
    strict = prove_lyapunov(ball, "g*x + v**2/2", region, jumps=False)
    assert strict.findings[0].outcome == "falsified"  # V' = 0: conserved, not decreasing
    bouncy = ball.with_params(e=1.2)
    grows = prove_lyapunov(bouncy, "g*x + v**2/2", region, strict=False)
    assert [f.outcome for f in grows.findings] == ["proved", "falsified"]
    ce = grows.findings[1].counterexample
    assert ce["x"] <= 0 and ce["v"] < 0  # on the guard


def test_the_thermostat_band_is_invariant_and_a_band_inside_the_hysteresis_is_not():
    model = thermostat.build()
    low, high, delta = model.params["low"], model.params["high"], 0.5
    mid, half = (low + high) / 2, (high - low) / 2 + delta
    # The jump conditions are ties (h(reset(x)) = h(x) = 0 where the band ends, and the
    # domain h <= 0 meets a box beyond the band in one point): the region is the band.
    report = prove_invariant(model, None, f"abs(x - {mid}) - {half}", {"x": (mid - half, mid + half)})
    assert report.proved and len(report.findings) == 4
    assert check_certificate(model, report.certificate).ok
    inside = prove_invariant(model, None, f"abs(x - {mid}) - {half - 1}", {"x": (mid - half, mid + half)})
    flows = [f for f in inside.findings if f.check == "invariance"]
    assert [f.outcome for f in flows] == ["falsified", "falsified"]
    assert sorted(f.counterexample["x"] for f in flows) == [mid - half + 1, mid + half - 1]


def _proved_ball():
    ball = bouncing_ball.build()
    report = prove_lyapunov(ball, "g*x + v**2/2", {"x": (0, 10), "v": (-15, 15)}, strict=False)
    lin = prove_lyapunov(LIN, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, exclude=0.1)
    return ball, report.certificate, lin.certificate


def test_a_corrupted_certificate_is_rejected():
    ball, good, lin = _proved_ball()
    assert check_certificate(ball, good).ok and check_certificate(LIN, lin).ok

    def broken(change, base=lin):
        cert = copy.deepcopy(base)
        change(cert)
        return cert

    cases = {
        "a box removed": broken(lambda c: c["conditions"][0]["leaves"].pop(3)),
        "a box listed twice": broken(lambda c: c["conditions"][0]["leaves"].append(c["conditions"][0]["leaves"][0])),
        "a box's claim changed": broken(lambda c: c["conditions"][0]["leaves"][0].__setitem__(1, "excluded")),
        "a box moved": broken(lambda c: c["conditions"][0]["leaves"][0].__setitem__(0, c["conditions"][0]["leaves"][0][0][:-1] + ("L" if c["conditions"][0]["leaves"][0][0][-1] == "R" else "R"))),
        "a stricter claim": broken(lambda c: c["conditions"][0]["spec"].__setitem__("strict", True), good),
        "a wider region": broken(lambda c: c["conditions"][0]["spec"]["region"].__setitem__("x", [-3.0, 3.0])),
        "no exclusion": broken(lambda c: c["conditions"][0]["spec"].__setitem__("exclude", 0.0)),
    }
    for name, cert in cases.items():
        model = ball if cert["automaton"] == "bouncing_ball" else LIN
        assert not check_certificate(model, cert).ok, name
    assert not check_certificate(ball.with_params(e=1.2), good).ok  # another model
    assert not check_certificate(ball, {"format": "other"}).ok


def test_the_cli_proves_writes_and_rechecks_a_certificate(tmp_path):
    import subprocess

    out = tmp_path / "ball.json"
    run = subprocess.run(["hybrid", "verify", "bouncing_ball", "--lyapunov", "g*x + v**2/2", "--non-strict",
                          "--region", "x=0:10", "--region", "v=-15:15", "--prove", "--certificate", str(out)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "2 proved" in run.stdout and out.exists()
    check = subprocess.run(["hybrid", "verify", "bouncing_ball", "--check-certificate", str(out)],
                           capture_output=True, text=True)
    assert check.returncode == 0 and "2 of 2 conditions verified" in check.stdout
    cert = json.loads(out.read_text())
    cert["conditions"][1]["spec"]["strict"] = True
    cert["conditions"][0]["spec"]["strict"] = True
    out.write_text(json.dumps(cert))
    bad = subprocess.run(["hybrid", "verify", "bouncing_ball", "--check-certificate", str(out)],
                         capture_output=True, text=True)
    assert bad.returncode == 1 and "REJECTED" in bad.stdout
    undecided = subprocess.run(["hybrid", "verify", "thermostat", "--invariant", "abs(x - 20) - 2.5", "--region",
                                "x=15:25", "--prove", "--max-boxes", "3"], capture_output=True, text=True)
    assert undecided.returncode == 3 and "undecided" in undecided.stdout


def test_a_pure_ode_is_not_a_dead_end_and_non_strict_decrease_can_be_asked_for(tmp_path):
    import subprocess

    model = tmp_path / "ode.toml"
    model.write_text('name = "ode"\nstates = ["x", "y"]\n[initial]\nmode = "m"\nstate = { x = 1.0, y = 0.0 }\n'
                     '[[modes]]\nname = "m"\nflow = { x = "y", y = "-x" }\n')
    run = subprocess.run(["hybrid", "verify", str(model), "--lyapunov", "x**2 + y**2", "--non-strict",
                          "--region", "x=-1:1", "--region", "y=-1:1", "--samples", "50", "--starts", "3"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stdout
    assert "[proved] dead ends" in run.stdout and "flow forever" in run.stdout
    strict = subprocess.run(["hybrid", "verify", str(model), "--lyapunov", "x**2 + y**2", "--alpha", "0",
                             "--region", "x=-1:1", "--region", "y=-1:1", "--samples", "50", "--starts", "3"],
                            capture_output=True, text=True)
    assert strict.returncode == 1 and "V' < 0" in strict.stdout


def test_a_counterexample_is_quoted_with_its_own_margin():
    report = check_lyapunov(UNSTABLE, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, starts=3, samples=50)
    finding = report.falsified[0]
    x, y = finding.counterexample["x"], finding.counterexample["y"]
    value = 2 * x * (x + y) + 2 * y * (-x + 0.1 * y)
    assert f"{value:.6g} at the counterexample" in finding.detail


def test_bad_regions_are_named():
    with pytest.raises(hybrid.ModelError, match="unbounded"):
        prove_lyapunov(LIN, "x**2", {"x": (-math.inf, 1), "y": (0, 1)})
    with pytest.raises(hybrid.ModelError, match="'z' is not a state"):
        prove_lyapunov(LIN, "x**2", {"z": (0, 1)})
    with pytest.raises(hybrid.ModelError, match="low 2.0 above high 1.0"):
        prove_lyapunov(LIN, "x**2", {"x": (2, 1)})


@settings(max_examples=300, deadline=None)
@given(a=st.floats(-1e6, 1e6, allow_subnormal=False), b=st.floats(-1e6, 1e6, allow_subnormal=False),
       op=st.sampled_from(["+", "-", "*", "/", "sqrt"]))
@example(a=4.0, b=2.2250738585072014e-308, op="/")  # overflows: found by Hypothesis
def test_the_rounded_operations_enclose_the_exact_rational_result(a, b, op):
    """IEEE rounding to nearest can land on either side of the exact result: the
    enclosure of an operation on two floats must hold the exact rational value."""
    from fractions import Fraction

    from verification.intervals import _add, _div, _mul, _sqrt, _sub

    fa, fb = Fraction(a), Fraction(b)
    if op == "sqrt":
        lo, hi = _sqrt(abs(a), abs(a))
        assert Fraction(lo) ** 2 <= abs(fa) <= Fraction(hi) ** 2
        return
    if op == "/" and b == 0:
        return
    f = {"+": _add, "-": _sub, "*": _mul, "/": _div}[op]
    exact = {"+": fa + fb, "-": fa - fb, "*": fa * fb, "/": fa / fb if b else None}[op]
    lo, hi = f(a, a, b, b)
    # An overflow rounds out to an infinite end (which evaluate() then reports as undefined).
    assert lo == -math.inf or Fraction(lo) <= exact
    assert hi == math.inf or exact <= Fraction(hi)


def test_a_jump_in_the_margin_is_not_smoothed_over_by_the_mean_value_form():
    """V = x with x' = 1 for x > 0 and -1 otherwise: V' < 0 fails on (0, 1].  The
    derivative of the if-else is 0 everywhere, so a mean-value form taken across the
    jump (at the centre 0, where V' = -1) would 'prove' it."""
    model = hybrid.Automaton("jump", ["x"], {}, [hybrid.Mode("m", {"x": "1 if x > 0 else -1"})], [],
                             {"mode": "m", "state": {"x": 0.0}})
    report = prove_lyapunov(model, "x", {"x": (-1, 1)})
    (finding,) = report.findings
    assert finding.outcome == "falsified" and finding.counterexample["x"] > 0


def _one_state(flow: str, region: dict, states=("x", "z")):
    model = hybrid.Automaton("c", list(states), {}, [hybrid.Mode("m", {"z": flow})], [],
                             {"mode": "m", "state": {s: 0.0 for s in states}})
    return model, prove_lyapunov(model, "z", region)


@pytest.mark.parametrize("flow, region", [
    ("abs(x) - 0.6*x - 1", {"x": (-1, 2), "z": (0, 0)}),        # gradient sign(x): no Hessian refinement across it
    ("max(x, 0.5*x) - 0.75*x - 0.2", {"x": (-2, 2), "z": (0, 0)}),
    ("floor(1/x) - 3", {"x": (-1, 2), "z": (0, 0)}),             # undefined at 0: jumps may hide there
    ("sign(tan(x)) - 0.5", {"x": (1, 2), "z": (0, 0)}),          # tan's pole
])
def test_false_claims_found_by_review_are_not_proved(flow, region):
    """An independent review found these false claims reported "proved" (the mean-value form,
    its Hessian refinement or the face rule used across a jump or an undefined point); each
    holds false somewhere on its region."""
    model, report = _one_state(flow, region)
    (finding,) = report.findings
    assert finding.outcome != "proved", flow
    assert not check_certificate(model, report.certificate).conditions[0]["status"] == "verified"


@pytest.mark.parametrize("flow, region, leaves", [
    ("3 - atan2(y, x)", {"x": (-1, 1), "y": (0, 0), "z": (0, 0)}, [["", "bound", None, []]]),
    ("atan2(y, x) + 3", {"x": (-2, -1), "y": (-0.1, 0), "z": (0, 0)}, [["", "bound", None, []]]),
    ("sign(x) - 0.5", {"x": (-1, 1), "z": (0, 0)}, [["", "bound", None, [[[0, "L"]]]]]),
])
def test_forged_certificates_found_by_review_are_rejected(flow, region, leaves):
    """Hand-made certificates that mpmath.iv's atan2 (wrong on its branch cut) or a face claim
    on a jumping margin let through: the checker must reject them."""
    states = tuple(region)
    model, report = _one_state(flow, region, states)
    forged = copy.deepcopy(report.certificate)
    forged["conditions"][0]["outcome"] = "proved"
    forged["conditions"][0]["leaves"] = leaves
    assert not check_certificate(model, forged).ok


def test_a_product_that_underflows_is_not_taken_as_exact():
    x = ca.SX.sym("x")
    tape = compile_tape([x], [x * x * 2.0 ** 600 * 2.0 ** 600 - 0.5])
    lo, hi, _ = evaluate(tape, [2.0 ** -601], [2.0 ** -600])
    assert hi[0] != hi[0] or hi[0] >= 0.5  # NaN (not certifiable) or an enclosure of the true 0.5


def test_a_margin_within_rounding_of_zero_is_not_proved():
    model, report = _one_state("x/3 - 0.3333333333333333*x - 1e-30 - abs(y)",
                               {"x": (-1, 1), "y": (0, 0), "z": (0, 0)}, ("x", "y", "z"))
    assert report.findings[0].outcome != "proved"


def test_a_lie_derivative_within_rounding_of_zero_is_not_proved():
    """V = x/3 - 0.3333333333333333 x along x' = 1: V' = 1/3 - 0.3333333333333333 = +1.85e-17,
    which CasADi's symbolic derivative folds to exactly 0 (so V' <= 0 was "proved")."""
    model = hybrid.Automaton("c", ["x"], {}, [hybrid.Mode("m", {"x": "1"})], [],
                             {"mode": "m", "state": {"x": 0.0}})
    v = "x/3 - 0.3333333333333333*x"
    assert float(ca.Function("d", [hybrid.symbolic(model).x], [lie_derivative(model, "m", v)])(0.5)) == 0.0
    report = prove_lyapunov(model, v, {"x": (0, 1)}, strict=False, max_boxes=300)
    assert report.findings[0].outcome == "undecided"  # plain floats see 0 too: no counterexample


def test_parameters_enter_the_proof_unfolded():
    """(p/3) x - q x with p = 1, q = 0.3333333333333333 is +1.85e-17 x; substituting the
    parameters into CasADi folds p/3 to q and the margin to 0."""
    model = hybrid.Automaton("c", ["x", "z"], {"p": 1.0, "q": 0.3333333333333333},
                             [hybrid.Mode("m", {"z": "(p/3)*x - q*x"})], [],
                             {"mode": "m", "state": {"x": 0.0, "z": 0.0}})
    view = hybrid.symbolic(model)
    folded = view.numeric(view.expression("m", "(p/3)*x - q*x"))
    assert float(ca.Function("f", [view.x], [folded])([1.0, 0.0])) == 0.0
    report = prove_lyapunov(model, "z", {"x": (0.5, 1), "z": (0, 0)}, strict=False, max_boxes=300)
    assert report.findings[0].outcome == "undecided"


@pytest.mark.parametrize("text", ["x*y + sin(x)", "sqrt(x*x + 1)*exp(-y)", "atan2(y, x + 3)", "hypot(x, y + 2)",
                                  "min(x, y)*abs(x)", "x**2.5 + (x + 2)**y", "tanh(x)/cosh(y)",
                                  "x*x if x < y else y**3",
                                  "log(x + 3)*asin(y/2) + acos(x/3) + atan(x*y) + tan(x/2) + sinh(y)"])
def test_the_derivative_tapes_agree_with_casadi_away_from_rounding(text):
    """verification.derivatives against CasADi's own jacobian and hessian at points where
    nothing cancels: the two agree to 1e-12; the interval enclosure of the tape on a point
    holds CasADi's value to within rounding."""
    import numpy as np

    from verification.derivatives import jacobian_tape
    from verification.intervals import evaluate
    from verification.tape import compile_tape

    model = hybrid.Automaton("c", ["x", "y"], {}, [hybrid.Mode("m", {"x": "0", "y": "0"})], [],
                             {"mode": "m", "state": {"x": 0.0, "y": 0.0}})
    view = hybrid.symbolic(model)
    e = view.expression("m", text)
    x = view.x
    gradient = jacobian_tape(compile_tape([x[0], x[1]], [e]))
    hessian = jacobian_tape(gradient)
    reference = ca.Function("r", [x], [ca.jacobian(e, x).T, ca.vec(ca.hessian(e, x)[0])])
    for point in [(0.3, 0.7), (1.1, -0.4), (0.5, 1.2)]:
        g_ref, h_ref = (np.asarray(v).ravel() for v in reference(point))
        for tape, ref in ((gradient, g_ref), (hessian, h_ref)):
            lo, hi, _ = evaluate(tape, list(point), list(point))
            assert np.allclose(lo, ref, rtol=1e-12, atol=1e-14) and np.allclose(hi, ref, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("build, kind", [
    # h = max(x, y) on the slice x = 0: the flow (-1, 1) leaves {h <= 0} at once (h = t), but
    # the max's derivative took its first argument at the tie (h' = x' = -1).
    (lambda: (hybrid.Automaton("k2", ["x", "y"], {}, [hybrid.Mode("m", {"x": "-1", "y": "1"})], [],
                               {"mode": "m", "state": {"x": 0.0, "y": 0.0}}),
              "max(x, y)", {"x": (0, 0), "y": (-1, 0)}), "invariant"),
    (lambda: (hybrid.Automaton("k3", ["x", "y"], {}, [hybrid.Mode("m", {"x": "-1", "y": "1"})], [],
                               {"mode": "m", "state": {"x": 0.0, "y": 0.0}}),
              "max(y, x)", {"x": (0, 0), "y": (-1, 0)}), "invariant"),
])
def test_a_slice_through_a_tie_is_not_proved_by_one_branch(build, kind):
    """Found by a second review: on a region flat in one dimension a comparison is settled
    exactly at its tie, and min/max/abs/if-else took one branch's derivative; now the hull of
    both (the rate along the flow may be either)."""
    model, h, region = build()
    report = prove_invariant(model, "m", h, region, max_boxes=2000, time_limit=20)
    assert not report.proved


@pytest.mark.parametrize("V, strict", [("max(-x, x) + y**2", True), ("(x if x > 0 else -x) + y**2", True),
                                       ("abs(x) + y**2", False), ("sqrt(x**2) + y**2", False)])
def test_lyapunov_on_a_slice_through_a_kink_is_not_proved(V, strict):
    """x' = 1, y' = -y on the slice x = 0: V = |x| + y^2 = t + y0^2 e^(-2t) first grows where
    2 y0^2 < 1, so neither V' < 0 nor V' <= 0 holds there."""
    model = hybrid.Automaton("kink", ["x", "y"], {}, [hybrid.Mode("m", {"x": "1", "y": "-y"})], [],
                             {"mode": "m", "state": {"x": 0.0, "y": 0.0}})
    report = prove_lyapunov(model, V, {"x": (0, 0), "y": (-1, 1)}, strict=strict, max_boxes=2000, time_limit=20)
    assert not report.proved


def test_a_certificate_of_no_proof_is_not_verified_and_claims_are_stated_from_the_spec():
    """Found by the second review: a falsified condition or an empty list gave ok = True, and a
    spec edited to a weaker claim was shown under the file's old subject text."""
    unstable = hybrid.Automaton("u", ["x"], {}, [hybrid.Mode("m", {"x": "x"})], [], {"mode": "m", "state": {"x": 1.0}})
    report = prove_lyapunov(unstable, "x**2", {"x": (0.5, 1.0)})
    assert report.findings[0].outcome == "falsified"
    assert not check_certificate(unstable, report.certificate).ok
    empty = dict(report.certificate, conditions=[])
    assert not check_certificate(unstable, empty).ok
    forged = copy.deepcopy(report.certificate)
    (condition,) = forged["conditions"]
    condition["spec"]["where"] = "x > 5"
    condition["outcome"] = "proved"
    condition["leaves"] = [["", "outside", None, []]]
    result = check_certificate(unstable, forged)
    assert result.ok  # the weaker claim holds (nothing is left where x > 5 on [0.5, 1]) ...
    assert "where x > 5" in result.conditions[0]["subject"]  # ... and is what the check says it verified
    assert "where x > 5" in str(result)


def test_malformed_certificates_are_rejected_not_crashes():
    """The second review crashed the checker with alpha = inf and a face dimension out of range."""
    ball, certificate, _ = _proved_ball()
    bad_alpha = copy.deepcopy(certificate)
    bad_alpha["conditions"][0]["spec"]["alpha"] = float("inf")
    assert not check_certificate(ball, bad_alpha).ok
    bad_face = copy.deepcopy(certificate)
    leaf = next(leaf for c in bad_face["conditions"] for leaf in c["leaves"] if leaf[1] == "bound")
    leaf[3] = [[[7, "R"]]]
    result = check_certificate(ball, bad_face)
    assert not result.ok and "REJECTED" in str(result)
    with pytest.raises(hybrid.ModelError, match="alpha must be a finite number"):
        prove_lyapunov(LIN, "x**2 + y**2", {"x": (-1, 1), "y": (-1, 1)}, alpha=float("inf"))
