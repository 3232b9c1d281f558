"""Issue 15, the front door: CLI flags named as the API, exports, sweeps, figures, the
mode-graph image, import time.  CLI tests go through the installed ``hybrid`` entry point;
figures are checked through matplotlib's objects."""

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import hybrid
from models import bouncing_ball, thermostat

G = 9.81

COUNTER = """
name = "counter"
states = ["x"]
discrete = ["n"]
[params]
rate = 1.0
[initial]
mode = "up"
state = { x = 0.0, n = 0 }
[[modes]]
name = "up"
flow = { x = "rate" }
outputs = { twice = "2*x", count = "n" }
[[transitions]]
source = "up"
target = "up"
guard = "x >= 1"
reset = { x = "0", n = "n + 1" }
label = "tick"
"""


def cli(*args, check=True):
    result = subprocess.run(["hybrid", *map(str, args)], capture_output=True, text=True, timeout=300)
    if check:
        assert result.returncode == 0, result.stderr
    return result


def _fields(stdout: str) -> dict[str, str]:
    return {line[:13].strip(): line[13:].strip() for line in stdout.splitlines() if len(line) > 13}


# ------------------------------------------------------------------ simulate's flags


def test_x0_and_mode_set_the_initial_state_and_mode(tmp_path):
    """--x0 x=2 --x0 v=0: the first impact at sqrt(2 h / g) (closed form); --mode idle."""
    out = tmp_path / "ball.json"
    cli("simulate", "bouncing_ball", "--x0", "x=2", "--x0", "v=0", "--t-final", "1", "--rtol", "1e-10",
        "--atol", "1e-12", "--json", out)
    data = json.loads(out.read_text())
    assert data["x"][0] == [2.0, 0.0]
    assert data["jumps"][0]["t"] == pytest.approx(math.sqrt(2 * 2.0 / G), rel=1e-9)
    out = tmp_path / "thermo.json"
    cli("simulate", "thermostat", "--mode", "idle", "--t-final", "1", "--json", out)
    assert json.loads(out.read_text())["mode"][0] == "idle"
    bad = cli("simulate", "bouncing_ball", "--x0", "height=2", check=False)
    assert bad.returncode == 2 and "height" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_t_eval_chooses_the_flow_samples_and_dense_keeps_the_interpolants(tmp_path):
    out = tmp_path / "t.json"
    run = cli("simulate", "thermostat", "--t-final", "1", "--t-eval", "0:1:5", "--dense", "--json", out)
    assert json.loads(out.read_text())["t"] == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert "dense output kept for 1 flow intervals" in run.stdout
    listed = cli("simulate", "thermostat", "--t-final", "1", "--t-eval", "0.5,1", "--json", out)
    assert listed.returncode == 0 and json.loads(out.read_text())["t"] == [0.0, 0.5, 1.0]  # the start is kept
    assert "dense output" not in listed.stdout
    bad = cli("simulate", "thermostat", "--t-eval", "0:1:x", check=False)
    assert bad.returncode == 2 and "--t-eval" in bad.stderr


def test_tolerances_jacobian_and_max_jumps_reach_the_solver():
    import re

    def solver(*args):
        fields = _fields(cli("simulate", "thermostat", "--t-final", "50", *args).stdout)
        steps, njev, exact = (int(v) for v in re.match(r"\w+: (\d+) steps, \d+ flow evaluations, (\d+) Jacobians "
                                                       r"\((\d+) exact\)", fields["solver"]).groups())
        return fields, steps, njev, exact

    loose = solver("--rtol", "1e-4", "--atol", "1e-6")[1]
    tight = solver("--rtol", "1e-11", "--atol", "1e-13")[1]
    assert tight > 2 * loose
    # Radau asks for Jacobians: CasADi's exact one, or scipy's finite differences (no exact one then).
    _, _, njev, exact = solver("--method", "Radau", "--jacobian", "exact")
    assert njev > 0 and exact >= njev
    _, _, njev, exact = solver("--method", "Radau", "--jacobian", "finite-difference")
    assert njev > 0 and exact == 0
    fields = solver("--max-jumps", "3")[0]
    assert fields["jumps"] == "3" and fields["termination"].startswith("max_jumps")


def test_every_option_shows_its_default():
    """In each command's rendered help, the text of every option that has a default names it."""
    from hybrid.cli import parser

    (sub,) = [a for a in parser()._actions if a.dest == "command"]
    for name, command in sub.choices.items():
        text = command.format_help()
        for action in command._actions:
            unset = action.default is None or action.default is False or action.default == []
            if not action.option_strings or unset or action.default == "==SUPPRESS==":
                continue
            formatter = command._get_formatter()  # the command's own formatter, as --help renders it
            formatter.add_argument(action)
            own = " ".join(formatter.format_help().split())
            shown = {str(action.default)} | ({f"{action.default:g}"} if isinstance(action.default, float) else set())
            assert "default" in own and any(v in own for v in shown), (name, own)
        assert "examples:" in text


def test_outputs_go_to_the_folder_checked_before_the_run():
    for flag in ("--plot", "--json", "--csv"):
        bad = cli("simulate", "thermostat", flag, "/nonexistent/dir/x.out", check=False)
        assert bad.returncode == 2 and "the folder does not exist" in bad.stderr and "termination" not in bad.stdout


# ------------------------------------------------------------------ exports


def test_json_and_csv_carry_outputs_and_integer_discrete_states(tmp_path):
    model = tmp_path / "counter.toml"
    model.write_text(COUNTER)
    out_json, out_csv = tmp_path / "c.json", tmp_path / "c.csv"
    cli("simulate", model, "--t-final", "3.5", "--json", out_json, "--csv", out_csv)
    data = json.loads(out_json.read_text())
    n = data["states"].index("n")
    assert data["discrete"] == ["n"] and all(type(row[n]) is int for row in data["x"])
    assert data["x"][-1][n] == 3 and data["jumps"][0]["post"]["n"] == 1 and type(data["jumps"][0]["pre"]["n"]) is int
    x = np.array([row[0] for row in data["x"]])
    assert np.allclose(data["outputs"]["twice"], 2 * x) and data["outputs"]["count"][-1] == 3
    with open(out_csv, newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == ["t", "j", "mode", "x", "n", "twice", "count"]
    assert len(rows) - 1 == len(data["t"])
    assert [r[4] for r in rows[1:]] == [str(row[n]) for row in data["x"]]  # "3", never "3.0"
    assert [float(r[0]) for r in rows[1:]] == data["t"] and [int(r[1]) for r in rows[1:]] == data["j"]
    dumped = hybrid.dumps(hybrid.load(model))
    assert "n = 0\n" in dumped and "n = 0.0" not in dumped


def test_outputs_missing_in_a_mode_are_empty_in_csv_and_null_in_json(tmp_path):
    model = hybrid.Automaton("two", ["x"], {}, [hybrid.Mode("a", {"x": "1"}, outputs={"y": "x"}),
                                               hybrid.Mode("b", {"x": "-1"})],
                             [hybrid.Transition("a", "b", "x >= 1")], {"mode": "a", "state": {"x": 0.0}})
    traj = hybrid.simulate(model, 2.0)
    data = traj.to_dict()
    in_b = [k for k, m in enumerate(data["mode"]) if m == "b"]
    assert in_b and all(data["outputs"]["y"][k] is None for k in in_b)
    json.dumps(data, allow_nan=False)  # strict JSON: no NaN
    traj.to_csv(tmp_path / "t.csv")
    with open(tmp_path / "t.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert all(rows[k]["y"] == "" for k in in_b)


# ------------------------------------------------------------------ sweep


def test_sweep_runs_the_grid_into_one_table_and_resumes(tmp_path):
    """Zeno times of the ball against the closed form t1 (1 + e)/(1 - e), t1 = sqrt(2 h/g)."""
    out = tmp_path / "sweep"
    run = cli("sweep", "bouncing_ball", "--param", "e=0.5:0.8:4", "--t-final", "10", "--rtol", "1e-10",
              "--atol", "1e-12", "--method", "RK45", "--workers", "2", "--out", out)
    assert "4 runs over e (4 values)" in run.stdout and "zeno 4" in run.stdout
    with open(out / "table.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["e"]) for r in rows] == pytest.approx([0.5, 0.6, 0.7, 0.8], abs=1e-15)
    t1 = math.sqrt(2 * 1.0 / G)
    for row in rows:
        e = float(row["e"])
        assert float(row["zeno_time"]) == pytest.approx(t1 * (1 + e) / (1 - e), abs=1e-8)
    assert len(list((out / "runs").glob("run_*.json"))) == 4
    again = cli("sweep", "bouncing_ball", "--param", "e=0.5:0.8:4", "--t-final", "10", "--rtol", "1e-10",
                "--atol", "1e-12", "--method", "RK45", "--workers", "2", "--out", out)
    assert again.stdout == run.stdout
    other = cli("sweep", "bouncing_ball", "--param", "e=0.5:0.8:3", "--t-final", "10", "--out", out, check=False)
    assert other.returncode == 2 and "grid" in other.stderr
    # the sweep's own name on its errors, not the campaign's it runs on
    assert "sweep: " in other.stderr and "campaign:" not in other.stderr


def test_sweep_grids_are_cartesian_and_bad_names_are_named(tmp_path):
    from hybrid.sweep import grid_points, parse_grid

    assert grid_points(parse_grid(["a=1,2", "b=0:1:3"])) == [
        {"a": a, "b": b} for a in (1.0, 2.0) for b in (0.0, 0.5, 1.0)]
    bad = cli("sweep", "thermostat", "--param", "nope=1,2", "--table", tmp_path / "t.csv", check=False)
    assert bad.returncode == 2 and "nope" in bad.stderr and "parameters: " in bad.stderr
    bad = cli("sweep", "thermostat", "--param", "a=1:2", check=False)
    assert bad.returncode == 2 and "LOW:HIGH:N" in bad.stderr


# ------------------------------------------------------------------ figures


def _plot(traj):
    import matplotlib

    matplotlib.use("Agg")
    return traj.plot()


def test_the_plot_is_drawn_from_the_dense_output():
    """The apex after the first bounce is e^2 h (closed form); the solver's samples alone
    (LSODA takes long steps on a parabola) miss it, the dense output does not."""
    import matplotlib.pyplot as plt

    ball = bouncing_ball.build(e=0.8, height=1.0)
    for dense, tolerance in ((True, 1e-4), (False, None)):
        traj = hybrid.simulate(ball, 1.5, dense_output=dense)
        ax = _plot(traj)
        t1 = traj.jumps[0].t
        x_lines = [line for line in ax.lines if line.get_color() == "C0"]
        second = [line for line in x_lines if line.get_xdata()[0] >= t1 - 1e-12][0]
        apex = max(second.get_ydata())
        if dense:
            assert apex == pytest.approx(0.64, abs=tolerance)
        else:
            assert abs(apex - 0.64) > 1e-4  # the samples' polyline: flat stretches below the apex
        plt.close(ax.figure)


def test_the_plot_names_states_modes_and_jumps_once():
    import matplotlib.pyplot as plt

    traj = hybrid.simulate(thermostat.build(), 60.0, dense_output=True)
    ax = _plot(traj)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    # x is continuous across the switches: the modes' shading shows them, no jump entry
    assert labels == ["mode heating", "mode idle", "x"]
    assert ax.get_ylabel() == "x" and ax.get_xlabel() == "t"
    spans = [p for p in ax.patches]
    assert len(spans) == len(traj.jumps) + 1  # one shaded stretch per mode visit
    ax.figure.canvas.draw()
    legend_box = ax.get_legend().get_window_extent()
    assert legend_box.x0 >= ax.get_window_extent().x1  # outside the curves
    plt.close(ax.figure)
    ball = hybrid.simulate(bouncing_ball.build(), 10.0, method="RK45", rtol=1e-10, atol=1e-12)
    ax = _plot(ball)
    assert ball.termination == "zeno" and len(ball.jumps) > 30
    # Jumps drawn once: one collection of steps for v (x is continuous), no line per jump.
    assert len(ax.collections) == 1 and len(ax.collections[0].get_segments()) == len(ball.jumps)
    zeno = [line for line in ax.lines if line.get_label().startswith("Zeno time")]
    assert len(zeno) == 1 and len(ax.lines) == 2 * (len(ball.jumps) + 1) + 1  # a curve per state and interval
    assert ax.get_ylabel() == "x, v"
    plt.close(ax.figure)


def test_the_mode_graph_image_carries_what_the_dot_carries():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hybrid.graph import draw_figure, mode_text, transition_text

    for model in (thermostat.build(), bouncing_ball.build(), hybrid.load(_write_counter())):
        fig = draw_figure(model)
        ax = fig.axes[0]
        texts = {t.get_text(): t for t in ax.texts}
        dot = hybrid.to_dot(model)
        for mode in model.modes:
            assert mode_text(mode) in texts
            assert all(f"{s}' = {e}" in dot for s, e in mode.flow.items())
        for tr in model.transitions:
            assert any(transition_text(tr) in text for text in texts)
            for s, e in tr.reset.items():
                assert any(f"{s} := {e}" in text for text in texts)
        assert [a for a in ax.texts if a.get_gid() == "initial"]  # the initial-mode arrow
        fig.canvas.draw()
        boxes = [t.get_bbox_patch().get_window_extent() for t in ax.texts if t.get_gid() == "mode"]
        labels = [t.get_bbox_patch().get_window_extent() for t in ax.texts if t.get_gid() == "transition"]
        for label in labels:
            assert not any(label.overlaps(box) for box in boxes), model.name  # labels clear of the boxes
        plt.close(fig)


def _write_counter():
    import tempfile
    from pathlib import Path

    path = Path(tempfile.mkdtemp()) / "counter.toml"
    path.write_text(COUNTER)
    return path


def test_the_graph_engine_is_graphviz_when_installed_and_networkx_otherwise(tmp_path, monkeypatch):
    import shutil

    assert hybrid.draw(thermostat.build(), str(tmp_path / "n.png"), engine="networkx") == "networkx"
    assert (tmp_path / "n.png").stat().st_size > 1000
    if shutil.which("dot") is None:
        assert hybrid.draw(thermostat.build(), str(tmp_path / "a.png")) == "networkx"
        with pytest.raises(FileNotFoundError, match="Graphviz"):
            hybrid.draw(thermostat.build(), str(tmp_path / "g.png"), engine="graphviz")
    else:
        assert hybrid.draw(thermostat.build(), str(tmp_path / "g.png")) == "graphviz"
        assert (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"


def test_figures_are_made_without_warnings(tmp_path):
    """`hybrid figures` used to print "Tight layout not applied"; the model library's figures
    and the CLI's plots are made with warnings turned into errors."""
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    from models import figures
    from models.navigation import figures as navigation_figures

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        figures.make_all(tmp_path)
        # Fig. 6 (two equal-aspect panels, a legend beside them) is where the layout warned.
        navigation_figures.fig6_and_7(tmp_path)
    assert list(tmp_path.glob("*.png"))
    run = cli("simulate", "thermostat", "--plot", tmp_path / "t.png")
    assert "Warning" not in run.stderr


# ------------------------------------------------------------------ import time


def test_the_command_line_loads_no_heavy_module_before_it_needs_one():
    """hybrid --help under 0.3 s (benchmarks/startup.py measures it): `import hybrid` and the
    parser load neither scipy, CasADi, networkx nor matplotlib."""
    code = ("import sys, hybrid, hybrid.cli; hybrid.cli.parser().format_help(); "
            "print(sorted(m for m in ('scipy', 'casadi', 'networkx', 'matplotlib', 'tqdm') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "[]"
    code = "import sys, hybrid; hybrid.Automaton; print('casadi' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "True"
    assert callable(hybrid.simulate) and callable(hybrid.symbolic)
    code = "import hybrid, hybrid.simulate, hybrid.symbolic; print(callable(hybrid.simulate), callable(hybrid.symbolic))"
    # importing the submodules must not replace the package's functions of the same name
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "True True"


def test_the_readme_shows_only_flags_that_exist():
    """The README's command-line block: every --flag it shows is an option of its command,
    and the new simulate flags and sweep are shown."""
    import re
    from pathlib import Path

    from hybrid.cli import parser

    (sub,) = [a for a in parser()._actions if a.dest == "command"]
    text = (Path(__file__).parent.parent / "README.md").read_text()
    block = text.split("## Command line", 1)[1].split("```text", 1)[1].split("```", 1)[0]
    command, shown = None, {}
    for line in block.splitlines():
        if line.startswith("hybrid "):
            command = line.split()[1]
        if command:
            shown.setdefault(command, set()).update(re.findall(r"(--[a-z][a-z0-9-]*)", line))
    for command, flags in shown.items():
        known = {s for a in sub.choices[command]._actions for s in a.option_strings}
        assert flags <= known, (command, flags - known)
    assert {"--x0", "--mode", "--t-eval", "--dense", "--jacobian", "--rtol", "--atol", "--max-jumps",
            "--csv"} <= shown["simulate"] and "sweep" in shown


# ------------------------------------------------------------------ found by a new user's test


@pytest.mark.parametrize("method", ["LSODA", "RK45", "Radau"])
def test_every_requested_time_is_kept_up_to_each_jump(method):
    """--t-eval 0:5:501 on the ball from x = 2 kept 337 of the 501 times: the step that held
    a jump returned before recording the requested times before it."""
    grid = np.linspace(0.0, 5.0, 501)
    traj = hybrid.simulate(bouncing_ball.build().with_initial(x=2.0), 5.0, t_eval=grid, method=method)
    assert traj.termination == "t_final"
    kept = set(traj.t.tolist())
    assert all(t in kept for t in grid)
    assert len(traj.t) == len(grid) + 2 * len(traj.jumps)  # plus each jump's pre and post samples


def test_two_unlabelled_loops_are_not_reported_overlapping():
    """Both loops are named 'm -> m'; their guards x >= 1 and x <= -1 never hold together."""
    from verification import check_structure

    model = hybrid.Automaton("loops", ["x"], {}, [hybrid.Mode("m", {"x": "1"})],
                             [hybrid.Transition("m", "m", "x >= 1", reset={"x": "0"}),
                              hybrid.Transition("m", "m", "x <= -1", reset={"x": "0"})],
                             {"mode": "m", "state": {"x": 0.0}})
    report = check_structure(model)
    assert not [f for f in report.findings if f.check == "overlap" and f.outcome == "falsified"]


def test_new_user_findings_at_the_command_line(tmp_path):
    """A new user's test: a plot to .txt, a repeated --x0, a folder as --json, a sweep into a
    missing folder, negative --max-jumps and --atol 0 are one-line errors before any run; --ties
    reaches the simulator; a resumed sweep writes the same table; grid values read as typed."""
    for args, needle in ((["--plot", tmp_path / "p.txt"], "use an image file"),
                         (["--x0", "x=1", "--x0", "x=2"], "'x' is given twice"),
                         (["--json", tmp_path], "is a folder"),
                         (["--max-jumps", "-1"], "max_jumps must be an integer >= 0"),
                         (["--atol", "0"], "atol must be > 0")):
        bad = cli("simulate", "thermostat", *args, check=False)
        assert bad.returncode == 2 and needle in bad.stderr and "Traceback" not in bad.stderr, args
        assert len(bad.stderr.strip().splitlines()) == 1 and "termination" not in bad.stdout
    bad = cli("sweep", "thermostat", "--param", "a=1,2", "--out", tmp_path / "missing" / "x", check=False)
    assert bad.returncode == 2 and "does not exist" in bad.stderr and not (tmp_path / "missing").exists()
    from hybrid.campaign import CampaignError
    from hybrid.sweep import sweep

    with pytest.raises(CampaignError, match=r"^sweep: run 0 failed: ModelError: simulate: unknown method 'nope'"):
        sweep(thermostat.build(), {"a": [0.1]}, 1.0, workers=1, progress=False, method="nope")
    two_clocks = hybrid.Automaton("clocks", ["c", "d"], {}, [hybrid.Mode("m", {"c": "1", "d": "1"})],
                                  [hybrid.Transition("m", "m", "c >= 1", reset={"c": "0"}),
                                   hybrid.Transition("m", "m", "d >= 1", reset={"d": "0"})],
                                  {"mode": "m", "state": {"c": 0.0, "d": 0.0}})
    hybrid.dump(two_clocks, tmp_path / "clocks.toml")
    tie = cli("simulate", tmp_path / "clocks.toml", "--t-final", "2", check=False)
    assert tie.returncode == 1 and "(guard c >= 1)" in tie.stdout + tie.stderr
    assert "jumps        4" in cli("simulate", tmp_path / "clocks.toml", "--t-final", "2.5", "--ties",
                                   "declaration").stdout
    out = tmp_path / "sw"
    cli("sweep", "thermostat", "--param", "a=0.05:0.2:4", "--t-final", "50", "--out", out)
    first = (out / "table.csv").read_text()
    cli("sweep", "thermostat", "--param", "a=0.05:0.2:4", "--t-final", "50", "--out", out)
    assert (out / "table.csv").read_text() == first
    assert [line.split(",")[9] for line in first.splitlines()[1:]] == ["0.05", "0.1", "0.15", "0.2"]
