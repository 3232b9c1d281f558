"""Every Python example in the README and docs/*.md runs, and every whole TOML model loads,
so the documentation cannot rot.  The documentation site builds without warnings."""

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import matplotlib
import pytest

import hybrid

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def blocks(page: Path, language: str) -> list[str]:
    return [code for lang, code in BLOCK.findall(page.read_text()) if lang == language]


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p, "python")], ids=lambda p: p.name)
def test_python_examples_run(page, tmp_path, monkeypatch, capsys):
    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": f"docs_{page.stem}"}
    for number, code in enumerate(blocks(page, "python"), start=1):
        try:
            exec(compile(code, f"{page.name} (python block {number})", "exec"), namespace)
        except Exception as exc:  # pragma: no cover - the message says which block broke
            raise AssertionError(f"{page.name}, python block {number} fails: {exc!r}") from exc


@pytest.mark.parametrize("page", [p for p in PAGES if blocks(p, "toml")], ids=lambda p: p.name)
def test_toml_examples_parse_and_whole_models_load(page):
    for number, code in enumerate(blocks(page, "toml"), start=1):
        data = tomllib.loads(code)
        if {"name", "states", "modes"} <= set(data):
            hybrid.from_dict(data, where=f"{page.name} (toml block {number})")
        elif "components" in data:  # a composition (docs/dsl.md, "Composition")
            from hybrid.compose import composition_from_dict

            composition_from_dict(data, where=f"{page.name} (toml block {number})")


def test_documentation_site_builds_without_warnings(tmp_path):
    if shutil.which("mkdocs") is None and not _has_module("mkdocs"):
        pytest.fail("mkdocs is not installed: pip install -e '.[test]'")
    result = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                            cwd=ROOT, capture_output=True, text=True, timeout=600,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / "site" / "index.html").exists()
    assert (tmp_path / "site" / "api" / "index.html").exists()


def _has_module(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


# Every `hybrid ...` command of a bash block (also after `pip install ... &&`); pip and pytest
# lines are what CI itself runs.
COMMANDS = [(page, part.strip()) for page in PAGES for code in blocks(page, "bash")
            for line in code.splitlines() for part in line.split("&&") if part.strip().startswith("hybrid ")]


@pytest.mark.parametrize("page, command", COMMANDS, ids=[f"{p.name}: {c}" for p, c in COMMANDS])
def test_shell_examples_run(page, command, tmp_path, monkeypatch):
    import shlex

    from hybrid.cli import main

    matplotlib.use("Agg")
    monkeypatch.chdir(tmp_path)
    argv = shlex.split(command.split("#", 1)[0])[1:]
    assert main(argv) == 0, f"{page.name}: `{command}` failed"


def test_accuracy_figures_quoted_in_the_docs_are_what_the_script_prints():
    """docs/scripts/accuracy.py produces the closed-form accuracy figures that
    docs/semantics.md (Zeno times) and docs/models.md (thermostat) quote."""
    script = ROOT / "docs" / "scripts" / "accuracy.py"
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, check=True, cwd=ROOT).stdout
    zeno = dict(((e, method), value) for e, method, value in
                re.findall(r"ball e = ([\d.]+), (\w+)\s*: zeno, Zeno time error (\S+)", out))
    assert len(zeno) == 4
    semantics = (ROOT / "docs" / "semantics.md").read_text()
    # RK45's errors are at the rounding level, where the last digit moves with the machine's
    # floating-point libraries (5.0e-14 on one CI machine, 6.0e-14 on another): the docs
    # quote the bound, which the script's figures must meet.
    assert max(float(zeno[(e, "RK45")]) for e in ("0.8", "0.9")) < 1e-12
    quoted = (f"to under 1e-12 (e = 0.8 and e = 0.9) with RK45, and to "
              f"{zeno[('0.8', 'LSODA')]} (e = 0.8) and {zeno[('0.9', 'LSODA')]} (e = 0.9) with LSODA")
    assert quoted in semantics
    thermostat = re.search(r"thermostat: \d+ switches in 1000 s, largest error (\S+)", out).group(1)
    assert f"({thermostat} at rtol 1e-10" in (ROOT / "docs" / "models.md").read_text()


def test_the_limits_table_is_the_code():
    """docs/dsl.md, "Limits", quotes every constant of hybrid.limits (and the expression depth)."""
    from hybrid import grammar, limits

    text = (ROOT / "docs" / "dsl.md").read_text().split("## Limits", 1)[1]
    quoted = dict(re.findall(r"^\| `(MAX_\w+)` \| (\d+) \|", text, flags=re.MULTILINE))
    actual = {name: getattr(limits, name) for name in dir(limits) if name.startswith("MAX_") and name != "MAX_NUMBER"}
    actual["MAX_DEPTH"] = grammar.MAX_DEPTH
    assert {name: int(value) for name, value in quoted.items()} == actual


def test_proof_figures_quoted_in_the_docs_are_the_benchmark_results():
    """docs/verification.md quotes results/verification.json (python benchmarks/proofs.py --out ...)."""
    import json

    figures = json.loads((ROOT / "results" / "verification.json").read_text())
    text = (ROOT / "docs" / "verification.md").read_text()
    lib, poly, nav1, nav2 = (figures["libraries"], figures["polynomial"], figures["navigation_1_worker"],
                             figures["navigation_2_workers"])
    assert f"the navigation margin, {lib['ops']} operations): {lib['float_arb_us']:.0f} µs per box" in text
    assert f"its margin tape has {lib['ops']} operations" in text
    assert f"{lib['float_arb_us']:.0f} µs per box with floats and arb against" in text
    assert f"{lib['mpmath_iv_us']:.0f} µs with mpmath.iv ({lib['ratio']:.1f}× slower)" in text
    assert f"| {poly['boxes']} | {poly['seconds']:.3f} |" in text
    assert f"| {nav1['boxes']} | {nav1['seconds']:.1f} |" in text and f"| {nav2['boxes']} | {nav2['seconds']:.1f} |" in text
    assert poly["seconds"] <= 1.0 and nav2["seconds"] <= 60.0  # the targets, on the recorded run


def test_the_navigation_study_tables_are_what_the_script_renders_from_results():
    """issue 12: docs/navigation.md's study, gains and safety tables are rendered from results/
    by docs/scripts/study_tables.py; the page must hold exactly that."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("study_tables", ROOT / "docs" / "scripts" / "study_tables.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for page, expected in module.PAGES.items():
        text = (ROOT / "docs" / page).read_text()
        names = [m.group("name") for m in module.BLOCK.finditer(text)]
        assert sorted(names) == sorted(expected), page
        assert module.rewrite(text) == text, f"{page}: run python docs/scripts/study_tables.py --write"


def test_the_safety_summary_matches_the_runs_it_was_computed_from():
    """results/safety_summary.json (docs/scripts/safety_study.py) against the runs.csv files,
    recomputed here with the recorded feasibility (which is the slow part)."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("safety_study", ROOT / "docs" / "scripts" / "safety_study.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    recorded = json.loads((ROOT / "results" / "safety_summary.json").read_text())
    feasible = {int(k): v for k, v in recorded["feasible"].items()}
    assert module.summary(ROOT, feasible) == recorded
    assert recorded["safe"]["with_af"]["collisions"] == 0 == recorded["safe"]["without_af"]["collisions"]
    assert recorded["safe"]["with_af"]["success_among_feasible"] >= 0.99


def test_the_collision_search_figures_quoted_are_the_recorded_output():
    """docs/navigation.md quotes results/falsify_safety.txt (docs/scripts/falsify_safety.py)."""
    import re

    lines = (ROOT / "results" / "falsify_safety.txt").read_text().splitlines()
    safe = next(line for line in lines if line.startswith("safe:"))
    paper = next(line for line in lines if line.startswith("paper:"))
    n_safe = int(re.search(r"not falsified in (\d+) examples", safe).group(1))
    n_paper = int(re.search(r"falsified \(shrunk\) after (\d+) examples", paper).group(1))
    text = (ROOT / "docs" / "navigation.md").read_text()
    assert f"**not falsified in {n_safe} examples**" in text and n_safe >= 2000
    assert f"falsified after {n_paper}\nexamples" in text or f"falsified after {n_paper} examples" in text


def test_the_start_up_table_is_the_benchmark_result():
    """issue 15: docs/performance.md quotes results/startup.json (benchmarks/startup.py);
    `hybrid --help` is under 0.3 s on the recorded run."""
    import json

    figures = json.loads((ROOT / "results" / "startup.json").read_text())
    text = (ROOT / "docs" / "performance.md").read_text()
    for name, values in figures.items():
        assert f"| `{name}` | {values['seconds']:.3f} | {values['over_python']:.2f} |" in text
    assert figures["hybrid --help"]["seconds"] < 0.3


def test_the_tutorial_notebook_executes_and_is_the_page():
    """issue 15: docs/tutorial.ipynb is the cells of docs/scripts/tutorial.py, executed; it runs
    again afresh in an IPython kernel with the same printed results, and docs/tutorial.md (with
    its figures) is what the committed notebook renders to."""
    import importlib.util

    import nbformat

    spec = importlib.util.spec_from_file_location("tutorial", ROOT / "docs" / "scripts" / "tutorial.py")
    tutorial = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tutorial)
    committed = nbformat.read(tutorial.NOTEBOOK, as_version=4)
    fresh = tutorial.execute(tutorial.build_notebook())
    assert [c.source for c in committed.cells] == [c.source for c in fresh.cells]

    def printed(nb):
        return [o.text for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "stream"]

    def images(nb):
        return sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code" for o in c.outputs
                   if o.output_type == "display_data")

    assert printed(fresh) == printed(committed) and all(printed(committed))
    assert images(fresh) == images(committed) == 3  # the trajectory, the sweep, the mode graph
    page, figures = tutorial.render(committed)
    assert page == (ROOT / "docs" / "tutorial.md").read_text()
    for name, data in figures.items():
        assert (ROOT / "docs" / "figures" / name).read_bytes() == data


def test_the_composition_figures_are_the_benchmark_results():
    """issue 14: docs/performance.md, "Composition", quotes results/compose.json
    (benchmarks/compose.py); composed within 5 % of flat on the recorded run."""
    import json

    figures = json.loads((ROOT / "results" / "compose.json").read_text())
    text = (ROOT / "docs" / "performance.md").read_text()
    sim, build = figures["simulation"], figures["building"]
    assert (f"takes {sim['composed_seconds']:.3f} s composed\nand {sim['flat_seconds']:.3f} s written flat by hand, "
            f"a ratio of {sim['ratio']:.3f}") in text
    for key in ("lockstep_10x3", "independent_2x3", "independent_4x3", "independent_6x3"):
        assert f"| {build[key]['modes']} | {build[key]['seconds']:.3f} |" in text
    assert abs(sim["ratio"] - 1.0) <= 0.05 and build["lockstep_10x3"]["modes"] == 3
    nav = figures["navigation"]
    flat_text = " ".join(text.split())
    assert (f"{nav['composed_seconds']:.3f} s against {nav['flat_seconds']:.3f} s flat, a ratio of "
            f"{nav['ratio']:.3f}") in flat_text and f"difference {nav['max_jump_time_difference']:.1f} s" in flat_text
    assert nav["same_jumps"] and nav["max_jump_time_difference"] <= 1e-9 and abs(nav["ratio"] - 1.0) <= 0.05


def test_the_build_times_are_the_benchmark_results():
    """issue 16: docs/performance.md, "Build time", quotes results/build.json
    (benchmarks/build.py) row by row."""
    import json

    rows = json.loads((ROOT / "results" / "build.json").read_text())["rows"]
    text = (ROOT / "docs" / "performance.md").read_text().split("## Build time", 1)[1].split("\n## ", 1)[0]
    for r in rows:
        assert (f"| {r['model']} | {r['transitions']:.0f} | {r['automaton']:.2f} | {r['compiled']:.2f} | "
                f"{r['build']:.2f} | {r['first_run']:.2f} |") in text
    assert {r["model"] for r in rows} >= {f"navigation, {n} obstacles" for n in (10, 30, 100, 300)}


def test_the_compiled_function_figures_are_the_benchmark_results():
    """issue 16: docs/performance.md, "Compiled functions", quotes results/native.json
    (benchmarks/native.py), whose runs are the same bit for bit."""
    import json

    rows = json.loads((ROOT / "results" / "native.json").read_text())["rows"]
    text = (ROOT / "docs" / "performance.md").read_text().split("## Compiled functions", 1)[1].split("\n## ", 1)[0]
    for r in rows:
        assert (f"| {r['model']} | {r['compile_seconds']:.1f} | yes | {r['vm_seconds']:.4f} | {r['c_seconds']:.4f} | "
                f"{r['speedup']:.2f} |") in text
        assert r["same_run"]


def _performance(section: str, results: str):
    """(the section of docs/performance.md, its text joined to one line, results/<results>.json,
    docs/scripts/performance_tables.py): the page is checked against the file with the
    script's own table formats."""
    import importlib.util
    import json

    spec = importlib.util.spec_from_file_location("performance_tables", ROOT / "docs" / "scripts" / "performance_tables.py")
    tables = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tables)
    text = (ROOT / "docs" / "performance.md").read_text().split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    return text, " ".join(text.split()), json.loads((ROOT / "results" / f"{results}.json").read_text()), tables


def test_the_compiled_stepper_figures_are_the_benchmark_results():
    """issue 16: docs/performance.md, "The compiled stepper", quotes results/compiled.json
    (benchmarks/compiled.py): its tables, the command and settings, and which targets are met."""
    text, prose, data, tables = _performance("The compiled stepper", "compiled")
    generated = tables.compiled_tables(data).split("\n\n")
    for line in (generated[1] + "\n" + generated[2]).splitlines():  # the rows of both tables
        assert f"\n{line}\n" in text, line
    for r in data["rows"]:
        # equal accuracy: the compiled stepper is as accurate as the hand loop of its method (both
        # at rounding on the ball), and hand LSODA is timed where it is first as accurate
        assert r["compiled_error"] <= 1.01 * r["hand_RK45_error"] or max(r["compiled_error"], r["hand_RK45_error"]) < 1e-13
        assert r["hand_LSODA_equal_rtol"] is not None, f"{r['problem']}: hand LSODA reached the compiled path's " \
                                                      f"accuracy at no rtol of benchmarks/compiled.py's LADDER"
        assert r["hand_LSODA_equal_error"] <= r["compiled_error"] and r["hand_LSODA_equal_rtol"] <= data["rtol"]
    nav = data["navigation"]
    assert nav["jumps"] == nav["scipy_jumps"] and nav["same_jumps_as_rk45"]
    assert (f"`python benchmarks/compiled.py --repeats {data['repeats']} --out results/compiled.json`" in prose
            and f"run at rtol {data['rtol']:g}, atol {data['atol']:g}" in prose
            and f"each backend timed {nav['repeats']} times" in prose)
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        from compiled import LADDER
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    assert "the ladder 1e-9, 5e-10, 2e-10, 1e-10, …, 1e-14" in prose and LADDER[:4] == (1e-9, 5e-10, 2e-10, 1e-10) \
        and LADDER[-1] == 1e-14
    ball, thermostat = (next(r for r in data["rows"] if r["problem"].startswith(name)) for name in ("ball", "thermostat"))
    # 5x at equal accuracy: against both hand loops of equal accuracy
    met = {name: tables.worst_speedup(r) >= 5.0 for name, r in (("ball", ball), ("thermostat", thermostat))}
    # the margin quoted is the smaller of the two problems'
    closer, margin = min((("ball", tables.margin(ball)), ("thermostat", tables.margin(thermostat))), key=lambda c: c[1])
    assert (f"the thermostat is {thermostat['speedup_vs_hand_RK45']:.1f}× the hand loop of equal accuracy with RK45" in prose
            and f"{thermostat['speedup_vs_hand_LSODA_equal']:.2f}× hand LSODA at equal accuracy "
                f"({thermostat['speedup_vs_hand_LSODA']:.1f}× hand LSODA at the same, looser, tolerances)" in prose
            and f"the ball {ball['speedup_vs_hand_RK45']:.1f}× and {ball['speedup_vs_hand_LSODA_equal']:.1f}× "
                f"({ball['speedup_vs_hand_LSODA']:.1f}×)" in prose
            and (f"The {closer}'s margin is {margin:.0f} % above 5×" in prose if margin >= 0 else
                 f"The {closer} is {-margin:.0f} % below 5×" in prose)
            and f"({ball['steps']} steps for {ball['events']} bounces" in prose)
    assert ("3× the scipy path on navigation is met" in prose) == (nav["speedup_vs_scipy_path"] >= 3.0)
    claim = {(True, True): "is met on the ball and the thermostat",
             (False, True): "is met on the thermostat and **not** on the ball",
             (True, False): "is met on the ball and **not** on the thermostat",
             (False, False): "is **not** met on the ball or the thermostat"}[met["ball"], met["thermostat"]]
    assert f"5× a hand-written `solve_ivp` loop at equal accuracy {claim}" in prose


def test_the_campaign_throughput_figures_are_the_benchmark_results():
    """issue 16: docs/performance.md, "Campaign throughput", quotes results/campaign.json
    (benchmarks/campaign.py): its tables, the command and settings, and whether the study's target
    (45 s) is met by it."""
    text, prose, data, tables = _performance("Campaign throughput", "campaign")
    generated = tables.campaign_tables(data).split("\n\n")
    for line in (generated[1] + "\n" + generated[2]).splitlines():
        assert f"\n{line}\n" in text, line
    study = data["study_seconds"]
    assert data["study_environments"] == 1000 and all(len(runs) == 2 for runs in data["study_runs"].values())
    assert "\n| backend | configuration | seconds | runs / s | runs / s per core | speed-up |\n" in text
    assert (f"`python benchmarks/campaign.py --runs {data['runs']} --repeats {data['repeats']} --study 1000 "
            f"--out results/campaign.json`" in prose and f"the same {data['runs']} environments" in prose
            and f"Medians of {data['repeats']}" in prose)
    verdict = "is **not met**" if study["compiled"] >= 45.0 else "is met"
    assert f"Issue 16's target for the study, under 45 s on 2 cores, {verdict} on this machine" in prose
    assert (f"{study['compiled']:.1f} s, against {study['vm']:.1f} s" in prose
            and f"{data['study_speedup']:.2f}× faster" in prose)


def test_where_each_rule_lives_names_code_that_exists():
    """docs/semantics.md, "Where each rule lives": every file it names exists and every name after
    a file is defined there (a Python attribute path, or a C function), so the table cannot point
    to code that moved (it named Run.flow and Run.record_event after they moved out of run.py)."""
    import importlib
    import inspect
    import re

    table = (ROOT / "docs" / "semantics.md").read_text().split("## Where each rule lives", 1)[1].split("\n## ", 1)[0]
    checked = 0
    for row in table.splitlines()[2:]:
        if not row.startswith("|"):
            continue
        where = row.rstrip().rstrip("|").rsplit("|", 1)[1]
        for part in where.split(";"):
            quoted = re.findall(r"`([^`]+)`", part)
            if not quoted:
                continue
            path, names = ROOT / quoted[0], quoted[1:]
            assert path.is_file(), (row, path)
            for name in names:
                if path.suffix == ".c":
                    assert re.search(rf"^\w[\w\s\*]*\b{name}\(", path.read_text(), re.M), (row, name)
                else:
                    target = importlib.import_module(".".join(path.relative_to(ROOT).with_suffix("").parts))
                    for attribute in name.split("."):
                        target = getattr(target, attribute)  # AttributeError names what is missing
                    # defined in that file, not only reachable from it (a method a mixin brings)
                    assert Path(inspect.getsourcefile(target)).resolve() == path.resolve(), (row, name)
                checked += 1
    assert checked >= 20
