import json
import subprocess
import sys

import pytest

from hybrid.cli import main


def test_simulate_prints_termination_and_final_state(capsys, tmp_path):
    out_json, out_png = tmp_path / "t.json", tmp_path / "t.png"
    assert main(["simulate", "bouncing_ball", "--t-final", "2", "--json", str(out_json), "--plot", str(out_png)]) == 0
    text = capsys.readouterr().out
    assert "termination  t_final" in text and "jumps        3" in text and "final state  x = " in text
    data = json.loads(out_json.read_text())
    assert data["termination"] == "t_final" and len(data["jumps"]) == 3
    assert f"solver       LSODA: {data['stats']['steps']} steps, {data['stats']['nfev']} flow evaluations" in text
    assert data["stats"]["steps"] > 0
    assert out_png.stat().st_size > 1000


def test_simulate_param_override(capsys):
    assert main(["simulate", "thermostat", "--t-final", "100", "--param", "a=0.2"]) == 0
    assert "jumps        49" in capsys.readouterr().out


def test_bad_model_is_one_line_and_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nstates = ["x"]\n[initial]\nmode = "m"\nstate = {x = 0.0}\n'
                   '[[modes]]\nname = "m"\nflow = {x = "os.system(1)"}\n')
    assert main(["simulate", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hybrid: error: ") and "only the whitelisted functions" in err[0] and "column 1" in err[0]
    assert main(["simulate", "no_such_model"]) == 2
    assert "no shipped model" in capsys.readouterr().err
    assert main(["simulate", "thermostat", "--param", "a"]) == 2


def test_graph_outputs(tmp_path, capsys):
    assert main(["graph", "thermostat"]) == 0
    assert capsys.readouterr().out.startswith('digraph "thermostat"')
    assert main(["graph", "thermostat", "--out", str(tmp_path / "g.dot")]) == 0
    assert "->" in (tmp_path / "g.dot").read_text()
    assert main(["graph", "bouncing_ball", "--out", str(tmp_path / "g.png")]) == 0
    assert (tmp_path / "g.png").stat().st_size > 1000
    assert main(["graph", "thermostat", "--out", str(tmp_path / "g.txt")]) == 2


def test_console_entry_point_runs():
    result = subprocess.run([sys.executable, "-m", "hybrid.cli", "simulate", "thermostat", "--t-final", "5"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0 and "termination  t_final" in result.stdout


@pytest.mark.parametrize("command", ["navigate", "campaign", "figures", "simulate", "graph", "verify"])
def test_help_has_examples(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    assert "examples:" in text and f"hybrid {command}" in text


def test_verify_structure_and_lyapunov(tmp_path, capsys):
    assert main(["verify", "thermostat", "--samples", "200"]) == 0
    assert "Structure of 'thermostat'" in capsys.readouterr().out
    model = tmp_path / "lin.toml"
    model.write_text('name = "lin"\nstates = ["x", "y"]\n[initial]\nmode = "m"\nstate = {x = 1.0, y = 0.0}\n'
                     '[[modes]]\nname = "m"\nflow = {x = "0.5*x + y", y = "-x - y"}\n')
    out = tmp_path / "r.json"
    code = main(["verify", str(model), "--lyapunov", "x**2 + y**2", "--region", "x=-1:1", "--region", "y=-1:1",
                 "--starts", "4", "--samples", "100", "--json", str(out)])
    text = capsys.readouterr().out
    assert code == 1 and "[falsified] flow" in text and "counterexample" in text
    assert json.loads(out.read_text())[1]["ok"] is False
    assert main(["verify", str(model), "--lyapunov", "x**2", "--region", "x=oops"]) == 2


def test_navigate_prints_the_outcome_table_and_writes_the_figure(tmp_path, capsys):
    png = tmp_path / "nav.png"
    assert main(["navigate", "--obstacles", "3", "--seed", "7", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    for row in ("outcome", "time to target", "I_v", "I_w", "min clearance", "switches"):
        assert row in out
    assert png.stat().st_size > 10_000


def test_campaign_command_writes_table_and_figures(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["campaign", "--runs", "3", "--obstacles", "2", "--workers", "1", "--out", str(out)]) == 0
    assert "gain I_v" in capsys.readouterr().out
    assert json.loads((out / "table.json").read_text())["runs"] == 3
    assert (out / "histograms.png").stat().st_size > 10_000 and (out / "runs.csv").exists()
    assert (out / "table.csv").read_text().startswith("metric,with_af,without_af")
    assert main(["campaign", "--runs", "3", "--workers", "1", "--scheduler", "tcp://x:1", "--out", str(out)]) == 2


@pytest.mark.slow
def test_figures_command_regenerates_every_docs_figure(tmp_path):
    from pathlib import Path

    assert main(["figures", "--out", str(tmp_path)]) == 0
    wanted = {p.name for p in (Path(__file__).parent.parent / "docs" / "figures").glob("*.png")}
    assert wanted <= {p.name for p in tmp_path.glob("*.png")}


def test_navigate_rules_collisions_and_bad_options():
    """issue 12: a collided run is not reached; the safe rules are the default; bad options
    are one-line errors; --help explains the fields and shows the defaults."""
    paper = subprocess.run(["hybrid", "navigate", "--obstacles", "30", "--seed", "2", "--rules", "paper"],
                           capture_output=True, text=True)
    assert paper.returncode == 0
    assert "outcome              collided" in paper.stdout and "reached              False" in paper.stdout
    safe = subprocess.run(["hybrid", "navigate", "--obstacles", "30", "--seed", "2"], capture_output=True, text=True)
    assert "safe rules" in safe.stdout and "outcome              reached" in safe.stdout
    for args, needle in ((["--t-final", "0"], "--t-final 0.0"), (["--obstacles", "-1"], "--obstacles -1"),
                         (["--plot", "/nonexistent/dir/x.png"], "the folder does not exist")):
        bad = subprocess.run(["hybrid", "navigate", *args], capture_output=True, text=True)
        assert bad.returncode == 2 and needle in bad.stderr and "Traceback" not in bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1
    helptext = subprocess.run(["hybrid", "navigate", "--help"], capture_output=True, text=True).stdout
    assert "(default 10)" in helptext and "(default 200)" in helptext and "a collided run is never reached" in helptext


def test_the_navigation_figure_names_everything_it_draws():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from models.navigation import random_scenario, run
    from models.navigation.plots import draw_run
    from models.navigation.scenario import rules_params

    scenario = random_scenario(30, 2, params=rules_params("paper"))
    result = run(scenario)
    fig, ax = plt.subplots()
    draw_run(ax, scenario, result, title="seed 2, 30 obstacles, paper rules")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    for expected in ("obstacle body", "influence ellipse", "target", "start", "attraction", "avoid_attractive",
                     "planned limit-cycle track"):
        assert expected in labels
    assert any(label.startswith("collision") for label in labels)
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]" and "seed 2" in ax.get_title()
    plt.close(fig)


def test_every_library_model_is_a_shipped_cli_name():
    """issue 15: sampled_data is in the model library, so it is a shipped name too, and its
    file is the automaton its module builds (fingerprints equal)."""
    import hybrid
    from models import available, load_builtin, sampled_data

    assert {"bouncing_ball", "thermostat", "sampled_data"} <= set(available())
    assert hybrid.fingerprint(load_builtin("sampled_data")) == hybrid.fingerprint(sampled_data.build())
    run = subprocess.run(["hybrid", "simulate", "sampled_data", "--t-final", "1"], capture_output=True, text=True)
    assert run.returncode == 0 and "final mode   hold" in run.stdout
