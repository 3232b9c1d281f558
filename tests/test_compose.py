"""Issue 14, composition: hybrid.compose against the components simulated alone (closed
forms where there are), synchronisation by shared labels, ownership clashes, lazy products,
and model files."""

import math

import pytest

import hybrid
from hybrid import Automaton, Mode, Transition
from models import thermostat


def clock(period: float = 1.0, label: str = "tick", name: str = "clock", state: str = "c") -> Automaton:
    return Automaton(name, [state], {}, [Mode("wait", {state: "1"})],
                     [Transition("wait", "wait", f"{state} >= {period!r}", reset={state: "0"}, label=label)],
                     {"mode": "wait", "state": {state: 0.0}})


def test_interleaved_components_jump_as_they_do_alone():
    """thermostat || clock: the thermostat's switch times are its closed-form ones (to 2e-7, the
    solver's error at rtol 1e-10 that docs/models.md quotes, the clock's ticks restarting the
    steps), and the clock ticks at 1, 2, 3, ... (closed form)."""
    alone = hybrid.simulate(thermostat.build(), 30.0, rtol=1e-10, atol=1e-12)
    both = hybrid.compose(thermostat.build(), clock())
    assert [m.name for m in both.modes] == ["heating|wait", "idle|wait"]
    traj = hybrid.simulate(both, 30.0, rtol=1e-10, atol=1e-12)
    switches = [jp.t for jp in traj.jumps if jp.label != "tick"]
    ticks = [jp.t for jp in traj.jumps if jp.label == "tick"]
    exact = thermostat.switch_times(thermostat.build(), len(switches))
    assert switches == pytest.approx(exact, abs=2e-7) and len(switches) == len(alone.jumps) == 7
    assert ticks == pytest.approx([float(k) for k in range(1, 31)][:len(ticks)], abs=1e-9) and len(ticks) >= 29
    assert traj.state("x")[-1] == pytest.approx(alone.state("x")[-1], abs=1e-6)  # both within the solver error


def test_a_shared_label_fires_in_every_component_at_once():
    """A waits for x >= 1, B for y >= 2 (x' = y' = 1), both on label 'go': the product jumps
    once, at t = 2 (the conjunction), moving both and applying both resets."""
    a = Automaton("A", ["x"], {}, [Mode("a0", {"x": "1"}), Mode("a1", {})],
                  [Transition("a0", "a1", "x >= 1", reset={"x": "10"}, label="go")], {"mode": "a0", "state": {"x": 0.0}})
    b = Automaton("B", ["y"], {}, [Mode("b0", {"y": "1"}), Mode("b1", {})],
                  [Transition("b0", "b1", "y >= 2", reset={"y": "20"}, label="go")], {"mode": "b0", "state": {"y": 0.0}})
    both = hybrid.compose(a, b)
    assert len(both.transitions) == 1 and both.transitions[0].guard == "(x >= 1) and (y >= 2)"
    traj = hybrid.simulate(both, 3.0)
    (jump,) = traj.jumps
    assert jump.t == pytest.approx(2.0, abs=1e-12) and jump.target == "a1|b1"
    assert jump.post == {"x": 10.0, "y": 20.0}
    # A component with no transition of the label out of its mode blocks it.
    c = Automaton("C", ["z"], {}, [Mode("c0", {"z": "1"}), Mode("c1", {})],
                  [Transition("c1", "c0", "z >= 0", label="go")], {"mode": "c0", "state": {"z": 0.0}})
    blocked = hybrid.compose(a, b, c)
    assert blocked.transitions == () and hybrid.simulate(blocked, 3.0).jumps == []


def test_ownership_parameters_and_initial_values_clash_by_name():
    flows_x = Automaton("P", ["x"], {"k": 1.0}, [Mode("m", {"x": "-k*x"})], [], {"mode": "m", "state": {"x": 1.0}})
    also = Automaton("Q", ["x"], {"k": 1.0}, [Mode("n", {"x": "1"})], [], {"mode": "n", "state": {"x": 1.0}})
    with pytest.raises(hybrid.ModelError, match="state 'x' is flowed by both 'P' and 'Q'"):
        hybrid.compose(flows_x, also)
    resets = Automaton("R", ["x"], {}, [Mode("n", {})], [Transition("n", "n", "x >= 5", reset={"x": "0"})],
                       {"mode": "n", "state": {"x": 1.0}})
    with pytest.raises(hybrid.ModelError, match="flowed by 'P' but reset by 'R'"):
        hybrid.compose(flows_x, resets)
    other_k = Automaton("S", ["y"], {"k": 2.0}, [Mode("s", {"y": "k"})], [], {"mode": "s", "state": {"y": 0.0}})
    with pytest.raises(hybrid.ModelError, match=r"parameter 'k' differs between components: 1.0 in 'P', 2.0 in 'S'"):
        hybrid.compose(flows_x, other_k)
    reader = Automaton("T", ["x", "y"], {}, [Mode("t", {"y": "x"})], [], {"mode": "t", "state": {"x": 2.0, "y": 0.0}})
    with pytest.raises(hybrid.ModelError, match=r"initial value of 'x' differs between components: 1.0 in 'P', 2.0 in 'T'"):
        hybrid.compose(flows_x, reader)
    # Reading another component's state is allowed: y' = x with x = e^-t gives y = 1 - e^-t.
    reads = Automaton("T", ["x", "y"], {}, [Mode("t", {"y": "x"})], [], {"mode": "t", "state": {"x": 1.0, "y": 0.0}})
    traj = hybrid.simulate(hybrid.compose(flows_x, reads), 1.0, rtol=1e-11, atol=1e-13)
    assert traj.final_state["y"] == pytest.approx(1 - math.exp(-1.0), abs=1e-9)
    with pytest.raises(hybrid.ModelError, match="component names must differ"):
        hybrid.compose(flows_x, flows_x)


def _cycle(k: int, label: str | None, guard: str = "True") -> Automaton:
    """A 3-mode cycle m0 -> m1 -> m2 -> m0 with its own state s<k>."""
    state = f"s{k}"
    modes = [Mode(f"m{i}", {state: "1"}) for i in range(3)]
    transitions = [Transition(f"m{i}", f"m{(i + 1) % 3}", guard.replace("S", state), reset={state: "0"}, label=label)
                   for i in range(3)]
    return Automaton(f"C{k}", [state], {}, modes, transitions, {"mode": "m0", "state": {state: 0.0}})


def test_the_product_builds_only_reachable_modes():
    """10 components of 3 modes: 59,049 mode tuples.  In lockstep (all on label 'step') 3 are
    reachable and built; independent, the product passes hybrid.limits.MAX_MODES and is
    refused at that count, without enumerating the rest."""
    from hybrid import limits

    lockstep = hybrid.compose(*[_cycle(k, "step", "S >= 1" if k == 0 else "True") for k in range(10)])
    assert len(lockstep.modes) == 3 and len(lockstep.transitions) == 3  # (timings: benchmarks/compose.py)
    traj = hybrid.simulate(lockstep, 3.5)
    assert [round(jp.t, 9) for jp in traj.jumps] == [1.0, 2.0, 3.0]
    assert traj.final_mode == "|".join(["m0"] * 10)
    with pytest.raises(hybrid.ModelError, match=f"more than {limits.MAX_MODES} modes"):
        hybrid.compose(*[_cycle(k, None, "S >= 1") for k in range(10)])


def test_terminal_priorities_and_families_keep_their_meaning():
    stop = Automaton("stop", ["c"], {}, [Mode("run", {"c": "1"}), Mode("done", {}, terminal=True)],
                     [Transition("run", "done", "c >= 1.5", label="halt")], {"mode": "run", "state": {"c": 0.0}})
    traj = hybrid.simulate(hybrid.compose(thermostat.build(), stop), 100.0)
    assert traj.termination == "terminal" and traj.t_final == pytest.approx(1.5, abs=1e-9)
    prio = Automaton("prio", ["p"], {}, [Mode("a", {"p": "1"}), Mode("hi", {}), Mode("lo", {})],
                     [Transition("a", "lo", "p >= 1", priority=0), Transition("a", "hi", "p >= 1", priority=5)],
                     {"mode": "a", "state": {"p": 0.0}})
    traj = hybrid.simulate(hybrid.compose(prio, clock(10.0)), 2.0)
    assert traj.jumps[0].target == "hi|wait"
    family = Automaton("fam", ["q"], {"h": [1.0, 2.0, 3.0]}, [Mode("m", {"q": "1"})],
                       [Transition("m", "m", "q >= h[j] and i < j + 1", reset={"i": "j + 1"}, foreach={"j": "h"})],
                       {"mode": "m", "state": {"q": 0.0, "i": 0}}, discrete=["i"])
    traj = hybrid.simulate(hybrid.compose(family, clock(10.0)), 3.5)
    assert [round(jp.t, 9) for jp in traj.jumps] == [1.0, 2.0, 3.0] and traj.final_state["i"] == 3


def test_the_product_is_an_ordinary_automaton_and_compositions_are_model_files(tmp_path):
    """The product dumps and loads back equal; a model file holding components loads as their
    composition; verification and the mode graph take it like any other automaton."""
    from verification import check_structure

    parts = (thermostat.build(), clock())
    both = hybrid.compose(*parts, name="heated_clock")
    hybrid.dump(both, tmp_path / "flat.toml")
    assert hybrid.load(tmp_path / "flat.toml") == both
    for suffix in ("toml", "json"):
        hybrid.dump_composition(parts, tmp_path / f"parts.{suffix}", name="heated_clock")
        assert hybrid.load(tmp_path / f"parts.{suffix}") == both
    # Independent components' transitions can be enabled at once: the structural check says so
    # (the simulator's ties= option decides such a tie; "error" by default).
    report = check_structure(both)
    assert {f.check for f in report.findings if f.outcome == "falsified"} == {"overlap"}
    assert all("'tick'" in f.subject for f in report.findings if f.outcome == "falsified")
    assert both.graph().number_of_nodes() == 2 and "heating|wait" in hybrid.to_dot(both)
    (tmp_path / "bad.toml").write_text('name = "x"\ncomponents = []\n')
    with pytest.raises(hybrid.ModelError, match="bad.toml: components must be a non-empty list"):
        hybrid.load(tmp_path / "bad.toml")
    cli = __import__("subprocess").run(["hybrid", "simulate", str(tmp_path / "parts.toml"), "--t-final", "3"],
                                       capture_output=True, text=True)
    assert cli.returncode == 0 and "final mode   idle|wait" in cli.stdout  # switched off at 2.23 s


# ------------------------------------------------------------------ reading outputs (issue 14, navigation)


def _drive(k: float = 2.0) -> Automaton:
    """A proportional drive: reads the cart's position x (a state), outputs u = k (1 - x)."""
    return Automaton("drive", ["x"], {"k": k}, [Mode("on", {}, outputs={"u": "k*(1 - x)"})], [],
                     {"mode": "on", "state": {"x": 0.0}})


def _cart(u0: float = 0.0) -> Automaton:
    """x' = u, u read from another component (alone: held at its initial value)."""
    return Automaton("cart", ["x", "u"], {}, [Mode("go", {"x": "u"})], [], {"mode": "go", "state": {"x": 0.0, "u": u0}})


def test_a_component_reads_another_components_output():
    """cart || drive: x' = k (1 - x), x(0) = 0, so x = 1 - e^(-k t) (closed form); u is the
    drive's output, no state of the product; alone, the cart holds u at its initial value."""
    loop = hybrid.compose(_cart(u0=5.0), _drive())
    assert loop.states == ("x",) and "u" not in loop.initial["state"]
    traj = hybrid.simulate(loop, 1.5, rtol=1e-11, atol=1e-13)
    assert traj.final_state["x"] == pytest.approx(1 - math.exp(-3.0), abs=1e-9)
    assert traj.output("u")[-1] == pytest.approx(2 * math.exp(-3.0), abs=1e-9)
    alone = hybrid.simulate(_cart(u0=5.0), 1.5)
    assert alone.final_state["x"] == pytest.approx(7.5, abs=1e-9)
    # The same with the components the other way round, and through a model file.
    assert hybrid.compose(_drive(), _cart()).states == ("x",)


def test_outputs_read_both_ways_are_ordered_by_use_and_a_cycle_is_named():
    """A outputs y = 2x and flows x' = u; B outputs u = -y (an output using A's output):
    x' = -2x, x = e^(-2t).  Whichever component comes first, the product orders the outputs."""
    a = Automaton("A", ["x", "u"], {}, [Mode("a", {"x": "u"}, outputs={"y": "2*x"})], [],
                  {"mode": "a", "state": {"x": 1.0, "u": 0.0}})
    b = Automaton("B", ["y"], {}, [Mode("b", {}, outputs={"u": "-y"})], [], {"mode": "b", "state": {"y": 0.0}})
    for parts in ((a, b), (b, a)):
        traj = hybrid.simulate(hybrid.compose(*parts), 1.0, rtol=1e-11, atol=1e-13)
        assert traj.final_state["x"] == pytest.approx(math.exp(-2.0), abs=1e-9)
    loop = Automaton("A", ["x", "u"], {}, [Mode("a", {"x": "u"}, outputs={"y": "u"})], [],
                     {"mode": "a", "state": {"x": 1.0, "u": 0.0}})
    with pytest.raises(hybrid.ModelError, match="depend on each other in a cycle"):
        hybrid.compose(loop, b)


def test_reading_an_output_wrongly_is_a_named_error():
    flows_u = Automaton("cart", ["x", "u"], {}, [Mode("go", {"x": "u", "u": "1"})], [],
                        {"mode": "go", "state": {"x": 0.0, "u": 0.0}})
    with pytest.raises(hybrid.ModelError, match="'u' is an output of 'drive' but 'cart' flows it"):
        hybrid.compose(flows_u, _drive())
    resets_u = Automaton("cart", ["x", "u"], {}, [Mode("go", {"x": "u"})],
                         [Transition("go", "go", "x >= 0.5", reset={"u": "0"})], {"mode": "go", "state": {"x": 0.0, "u": 0.0}})
    with pytest.raises(hybrid.ModelError, match="'u' is an output of 'drive' but 'cart' resets it"):
        hybrid.compose(resets_u, _drive())
    discrete_u = Automaton("cart", ["x"], {}, [Mode("go", {"x": "u"})], [], {"mode": "go", "state": {"x": 0.0, "u": 0}},
                           discrete=["u"])
    with pytest.raises(hybrid.ModelError, match="'u' is an output of 'drive' and a discrete state of 'cart'"):
        hybrid.compose(discrete_u, _drive())
    # The drive stops (label 'halt') and no longer outputs u, but the cart goes on reading it.
    stopping = Automaton("drive", ["x"], {"k": 2.0}, [Mode("on", {}, outputs={"u": "k*(1 - x)"}), Mode("off", {})],
                         [Transition("on", "off", "x >= 0.5", label="halt")], {"mode": "on", "state": {"x": 0.0}})
    with pytest.raises(hybrid.ModelError, match="in mode 'go\\|off', 'cart' reads 'u' \\(its mode 'go'\\) but no "
                                                "component's mode there defines it \\(an output of 'drive'\\)"):
        hybrid.compose(_cart(), stopping)
    # ... unless it stops with it: then the product mode where u is gone does not read it.
    halts = Automaton("cart", ["x", "u"], {}, [Mode("go", {"x": "u"}), Mode("parked", {})],
                      [Transition("go", "parked", "True", label="halt")], {"mode": "go", "state": {"x": 0.0, "u": 0.0}})
    both = hybrid.compose(halts, stopping)
    assert [m.name for m in both.modes] == ["go|on", "parked|off"]
    assert both.transitions[0].guard == "x >= 0.5"  # the cart's "True" adds nothing to the guard
    traj = hybrid.simulate(both, 2.0, rtol=1e-11, atol=1e-13)
    assert traj.jumps[0].t == pytest.approx(math.log(2) / 2, abs=1e-9) and traj.final_mode == "parked|off"


def test_an_input_reads_an_output_or_stays_an_input_of_the_product():
    """The cart may declare u a bounded input: alone a signal drives it (x = t for u = 1), in
    the product the drive's output does (the closed form above); an input nobody outputs stays
    one, a shared one once (ranges must agree)."""
    cart = Automaton("cart", ["x"], {}, [Mode("go", {"x": "u + d"})], [], {"mode": "go", "state": {"x": 0.0}},
                     inputs={"u": (-5.0, 5.0), "d": (-0.1, 0.1)})
    assert hybrid.simulate(cart, 1.0, inputs={"u": 1.0, "d": 0.0}).final_state["x"] == pytest.approx(1.0, abs=1e-12)
    loop = hybrid.compose(cart, _drive())
    assert dict(loop.inputs) == {"d": (-0.1, 0.1)} and loop.states == ("x",)
    traj = hybrid.simulate(loop, 1.5, rtol=1e-11, atol=1e-13, inputs={"d": 0.0})
    assert traj.final_state["x"] == pytest.approx(1 - math.exp(-3.0), abs=1e-9)
    also_d = Automaton("gauge", ["g"], {}, [Mode("m", {"g": "d"})], [], {"mode": "m", "state": {"g": 0.0}},
                       inputs={"d": (-0.1, 0.1)})
    assert dict(hybrid.compose(cart, _drive(), also_d).inputs) == {"d": (-0.1, 0.1)}
    other_d = Automaton("gauge", ["g"], {}, [Mode("m", {"g": "d"})], [], {"mode": "m", "state": {"g": 0.0}},
                        inputs={"d": (-1.0, 1.0)})
    with pytest.raises(hybrid.ModelError, match=r"range of input 'd' differs between components: \(-0.1, 0.1\) in 'cart', \(-1.0, 1.0\) in 'gauge'"):
        hybrid.compose(cart, other_d)
    # An input that another component holds as a state reads that state.
    source = Automaton("source", ["d"], {}, [Mode("m", {"d": "0.05"})], [], {"mode": "m", "state": {"d": 0.0}})
    fed = hybrid.compose(cart, _drive(), source)
    assert fed.inputs == {} and fed.states == ("x", "d")


def test_urgency_survives_composition():
    """An interleaved may transition stays one; a synchronised transition is urgent when one
    of its parts is."""
    may = Automaton("may", ["x"], {}, [Mode("a", {"x": "1"}), Mode("b", {})],
                    [Transition("a", "b", "x >= 1", label="go", urgent=False),
                     Transition("a", "a", "x >= 5", reset={"x": "0"}, label="alone", urgent=False)],
                    {"mode": "a", "state": {"x": 0.0}})
    must = Automaton("must", ["c"], {}, [Mode("p", {"c": "1"}), Mode("q", {})],
                     [Transition("p", "q", "True", label="go")], {"mode": "p", "state": {"c": 0.0}})
    product = hybrid.compose(may, must)
    urgency = {tr.label: tr.urgent for tr in product.transitions}
    assert urgency == {"go": True, "alone": False}
    traj = hybrid.simulate(product, 3.0, policy="lazy")
    assert traj.jumps[0].t == pytest.approx(1.0, abs=1e-9) and traj.final_mode == "b|q"  # urgent: at x = 1
    lazy = Automaton("must", ["c"], {}, [Mode("p", {"c": "1"}), Mode("q", {})],
                     [Transition("p", "q", "True", label="go", urgent=False)], {"mode": "p", "state": {"c": 0.0}})
    assert all(not tr.urgent for tr in hybrid.compose(may, lazy).transitions)


def test_the_product_states_may_follow_a_given_order(tmp_path):
    parts = (thermostat.build(), clock())
    both = hybrid.compose(*parts, order=["c", "x"])
    assert both.states == ("c", "x")
    assert hybrid.simulate(both, 3.0).final_state == hybrid.simulate(hybrid.compose(*parts), 3.0).final_state
    for order, message in ((["x"], "misses c"), (["x", "c", "u"], "names u, not states of it"),
                           (["x", "c", "x"], "repeats a name"), ("xc", "must be a list")):
        with pytest.raises(hybrid.ModelError, match=message):
            hybrid.compose(*parts, order=order)
    # Components reading outputs are model files like any others.
    hybrid.dump_composition((_cart(), _drive()), tmp_path / "loop.toml", name="loop")
    assert hybrid.load(tmp_path / "loop.toml") == hybrid.compose(_cart(), _drive(), name="loop")


@pytest.mark.parametrize("method", ["LSODA", "RK45", "Radau", "BDF", "DOP853"])
def test_a_jump_landing_ulps_before_t_final_ends_the_run_cleanly(method):
    """Found composing the docs' sampled loop: ten samples of 0.5 summed in floats put the last
    jump at 4.999999999999999, and scipy's LSODA refused the 1-ulp flow left to t_final = 5
    ("illegal input"), so the run ended in a SimulationError.  The last flow is one Euler step."""
    plant = Automaton("plant", ["x"], {"a": 1.0}, [Mode("run", {"x": "-a*x + u"})], [],
                      {"mode": "run", "state": {"x": 1.0, "u": 0}}, discrete=["u"])
    controller = Automaton("controller", ["c", "x"], {}, [Mode("wait", {"c": "1"})],
                           [Transition("wait", "wait", "c >= 0.5", reset={"c": "0", "u": "1 if x < 0.5 else 0"},
                                       label="sample")],
                           {"mode": "wait", "state": {"c": 0.0, "x": 1.0, "u": 0}}, discrete=["u"])
    traj = hybrid.simulate(hybrid.compose(plant, controller), 5.0, method=method, rtol=1e-10, atol=1e-12)
    assert traj.termination == "t_final" and traj.t_final == 5.0 and len(traj.jumps) == 10
    # Closed form: on each 0.5 s hold x -> u + (x - u) e^-0.5, u set at the sample to (x < 0.5).
    x, u = 1.0, 0
    for _ in range(10):
        x = u + (x - u) * math.exp(-0.5)
        u = 1 if x < 0.5 else 0
    assert traj.final_state["x"] == pytest.approx(x, abs=1e-8) and traj.final_state["u"] == u
    assert traj.final_state["c"] < 1e-12


# ------------------------------------------------------------------ initial sets (issue 14, nondeterminism)

BALL_SET = """
name = "ball_set"
states = ["x", "v"]
params = { g = 9.81, e = 0.8 }
initial = { mode = "flight", state = { x = [0.9, 1.1], v = 0 } }
modes = [{ name = "flight", flow = { x = "v", v = "-g" }, invariant = "x >= 0" }]
transitions = [{ source = "flight", target = "flight", guard = "x <= 0 and v < 0", reset = { v = "-e*v" }, label = "bounce" }]
"""


def test_an_initial_set_is_a_box_simulated_from_its_centre_and_written_back(tmp_path):
    (tmp_path / "ball.toml").write_text(BALL_SET)
    ball = hybrid.load(tmp_path / "ball.toml")
    assert ball.initial_set == {"x": (0.9, 1.1), "v": (0.0, 0.0)} and ball.initial["state"]["x"] == 1.0
    traj = hybrid.simulate(ball, 1.0, rtol=1e-10, atol=1e-12)
    assert traj.jumps[0].t == pytest.approx(math.sqrt(2 * 1.0 / 9.81), rel=1e-9)  # from the centre, x = 1
    assert hybrid.simulate(ball, 1.0, x0={"x": 1.1}).x[0][0] == 1.1  # a point of the set, by x0
    for suffix in ("toml", "json"):
        hybrid.dump(ball, tmp_path / f"again.{suffix}")
        assert hybrid.load(tmp_path / f"again.{suffix}") == ball
    assert "x = [\n    0.9,\n    1.1,\n]" in hybrid.dumps(ball)
    assert ball.with_params(g=1.0).initial_set["x"] == (0.9, 1.1)       # still the same set
    assert ball.with_initial(x=2.0).initial_set["x"] == (2.0, 2.0)      # a point given instead
    both = hybrid.compose(ball, clock())
    assert both.initial_set["x"] == (0.9, 1.1)


@pytest.mark.parametrize("value, message", [("[1.0]", "a range is \\[low, high\\]"),
                                            ("[2.0, 1.0]", "the range \\[2.0, 1.0\\] must be finite with low <= high"),
                                            ('["a", 1]', "a range is \\[low, high\\]")])
def test_bad_initial_ranges_are_named(tmp_path, value, message):
    (tmp_path / "bad.toml").write_text(BALL_SET.replace("x = [0.9, 1.1]", f"x = {value}"))
    with pytest.raises(hybrid.ModelError, match=f"bad.toml: initial.state 'x': {message}"):
        hybrid.load(tmp_path / "bad.toml")
    with pytest.raises(hybrid.ModelError, match="a discrete state starts at one integer"):
        Automaton("k", ["x"], {}, [Mode("m", {"x": "1"})], [], {"mode": "m", "state": {"x": 0.0, "n": [0, 2]}},
                  discrete=["n"])


def test_falsification_draws_from_the_initial_set():
    """'The first impact comes before 0.46 s' fails from x >= g 0.46^2 / 2 = 1.0379 (closed
    form); the search over the initial set finds it and shrinks towards that boundary."""
    from verification import falsify
    from verification.strategies import initial_states

    ball = hybrid.from_dict(__import__("tomllib").loads(BALL_SET))

    def early(state):
        traj = hybrid.simulate(ball, 1.0, x0=state, rtol=1e-10, atol=1e-12)
        return traj.jumps[0].t < 0.46

    result = falsify(early, initial_states(ball), max_examples=100)
    assert result.falsified
    x = result.counterexample["x"]
    assert 9.81 * 0.46 ** 2 / 2 <= x <= 1.1 and result.counterexample["v"] == 0.0


# ------------------------------------------------------------------ lookup tables (issue 14, data in expressions)


def test_a_1d_table_integrates_to_its_closed_form_with_exact_derivatives():
    """x' = interp(ts, vs, t), a triangle 0 -> 1 -> 0 on [0, 2]: x(1) = 1/2, x(2) = 1 (areas),
    with Radau's exact Jacobian; a guard on a table fires where the table says."""
    model = Automaton("tab", ["x"], {"ts": [0.0, 1.0, 2.0], "vs": [0.0, 1.0, 0.0]},
                      [Mode("m", {"x": "interp(ts, vs, t)"}), Mode("done", {})],
                      [Transition("m", "done", "t > 1 and interp(ts, vs, t) <= 0.25", label="low")],
                      {"mode": "m", "state": {"x": 0.0}})
    for method in ("LSODA", "Radau"):
        traj = hybrid.simulate(model, 2.0, method=method, rtol=1e-10, atol=1e-12, t_eval=[1.0])
        assert traj.at(1.0)["x"] == pytest.approx(0.5, abs=1e-9)
        assert traj.jumps[0].t == pytest.approx(1.75, abs=1e-9)  # 2 - t = 0.25
        assert traj.jumps[0].pre["x"] == pytest.approx(1.0 - 0.25 ** 2 / 2, abs=1e-9)
    assert hybrid.simulate(model, 2.0, method="Radau").stats["exact_jacobians"] > 0
    # The table is data: with_params changes it without a new model text.
    steeper = model.with_params(vs=[0.0, 2.0, 0.0])
    assert hybrid.simulate(steeper, 1.0, rtol=1e-10, atol=1e-12).final_state["x"] == pytest.approx(1.0, abs=1e-9)


def test_a_2d_table_is_bilinear_with_x_varying_fastest(tmp_path):
    text = """
name = "map2"
states = ["z"]
params = { xs = [0.0, 1.0], ys = [0.0, 10.0, 20.0], zs = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0] }
initial = { mode = "m", state = { z = 0.0 } }
modes = [{ name = "m", flow = { z = "interp2(xs, ys, zs, 0.5, 15.0)" } }]
"""
    (tmp_path / "map.toml").write_text(text)
    model = hybrid.load(tmp_path / "map.toml")
    # (0.5, 15): the mean of the four corners 3, 4, 5, 6 = 4.5
    assert hybrid.simulate(model, 2.0).final_state["z"] == pytest.approx(9.0, abs=1e-9)
    assert hybrid.load(tmp_path / "map.toml") == model


@pytest.mark.parametrize("flow, params, message", [
    ("interp(ts, vs, t)", {"ts": [0.0, 2.0, 1.0], "vs": [0.0, 1.0, 0.0]}, "grid of a lookup table must increase"),
    ("interp(ts, vs, t)", {"ts": [0.0, 1.0, 2.0], "vs": [0.0, 1.0]}, "needs 3 values for its 3 grid, got 2"),
    ("interp(ts, 3, t)", {"ts": [0.0, 1.0, 2.0]}, "the grids and values of 'interp' are parameter arrays"),
    ("interp(ts, vs)", {"ts": [0.0, 1.0], "vs": [0.0, 1.0]}, "'interp' takes 3 arguments"),
    ("interp2(ts, ts, vs, t, t)", {"ts": [0.0, 1.0], "vs": [0.0, 1.0, 2.0]}, "needs 4 values for its 2 x 2 grid"),
])
def test_bad_tables_are_named(flow, params, message):
    with pytest.raises(hybrid.ModelError, match=message):
        Automaton("tab", ["x"], params, [Mode("m", {"x": flow})], [], {"mode": "m", "state": {"x": 0.0}})


def test_a_proof_through_a_table_is_skipped_not_claimed():
    from verification import prove_lyapunov

    model = Automaton("tab", ["x"], {"ts": [0.0, 1.0], "vs": [-1.0, -2.0]}, [Mode("m", {"x": "interp(ts, vs, x)"})],
                      [], {"mode": "m", "state": {"x": 0.0}})
    (finding,) = prove_lyapunov(model, "x", {"x": (0.0, 1.0)}).findings
    assert finding.outcome == "skipped" and "no interval enclosure" in finding.detail


def test_an_observer_does_not_change_the_observed_run():
    """Found by a review: the ball's bounce (guard x <= 0, reset v := -e v, held back while x = 0)
    fired again at once when another component's jump changed the product mode, and the product
    went Zeno at the first impact.  The held-back transition is now the same transition out of
    the new product mode too.  Closed form: first impact at sqrt(2/g), the next after 2 e v1 / g."""
    ball = Automaton("ball", ["x", "v"], {"g": 9.81, "e": 0.8}, [Mode("fly", {"x": "v", "v": "-g"}, invariant="x >= 0")],
                     [Transition("fly", "fly", "x <= 0", reset={"v": "-e*v"}, label="bounce")],
                     {"mode": "fly", "state": {"x": 1.0, "v": 0.0}})
    watcher = Automaton("watch", ["v"], {}, [Mode("falling", {}), Mode("rising", {})],
                        [Transition("falling", "rising", "v > 0"), Transition("rising", "falling", "v < 0")],
                        {"mode": "falling", "state": {"v": 0.0}})
    parity = Automaton("parity", [], {}, [Mode("even", {}), Mode("odd", {})],
                       [Transition("even", "odd", "True", label="bounce", urgent=False),
                        Transition("odd", "even", "True", label="bounce", urgent=False)], {"mode": "even", "state": {}})
    t1 = math.sqrt(2 / 9.81)
    expected = [t1, t1 + 2 * 0.8 * 9.81 * t1 / 9.81]
    for other in (watcher, parity):
        traj = hybrid.simulate(hybrid.compose(ball, other), 1.5)
        assert traj.termination == "t_final"
        assert [jp.t for jp in traj.jumps if jp.label == "bounce"] == pytest.approx(expected, abs=1e-9)
    # the watcher turns at each impact and at each apex (after e v1 / g = 0.8 t1)
    jumps = hybrid.simulate(hybrid.compose(ball, watcher), 1.5).jumps
    assert [jp.target for jp in jumps] == ["fly|falling", "fly|rising", "fly|falling", "fly|falling", "fly|rising",
                                           "fly|falling"]
    assert [jp.t for jp in jumps][:3] == pytest.approx([t1, t1, t1 + 0.8 * t1], abs=1e-9)


def test_a_transitions_twin_is_looked_up_per_product_mode(monkeypatch):
    """The run holds back the transition just taken in the mode a jump lands in (its twin
    there, hybrid.run.Run.twin).  The clock's tick in thermostat || clock || clock is a
    different transition in each product mode: a lookup remembered per transition alone (the
    cache's key without the mode, a mutant that survived the suite) returns the twin of the mode
    asked first.  Every (transition, mode) pair, asked in one run in turn, is checked against a
    fresh lookup."""
    from hybrid.run import Run

    product = hybrid.compose(thermostat.build(), clock(), clock(0.7, "tock", "other", "d"))
    monkeypatch.setattr(Run, "run", lambda self: self)
    runner, fresh = hybrid.simulate(product, 1.0), hybrid.simulate(product, 1.0)
    modes = [m.name for m in product.modes]
    assert len(modes) == 2
    found = {}
    for tr in runner.analysis.transitions:
        for mode in modes:
            fresh._twin_of.clear()
            expected = fresh.twin(tr, mode)
            assert runner.twin(tr, mode) == expected
            found[tr.number, mode] = expected
    # some transition has a twin in both modes, and they are different transitions
    assert any(found[n, modes[0]] is not None and found[n, modes[1]] is not None
               and found[n, modes[0]] != found[n, modes[1]] for n, _ in found)
