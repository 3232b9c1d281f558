"""Campaign integrity (issue 11, items 1-6): a campaign folder never mixes or forges runs,
Ctrl-C and SIGKILL leave no worker behind and keep every finished run, a failed write stops
at once, and bad counts or a bad scheduler are one-line errors.

Most tests use the generic runner (hybrid.campaign.run_campaign) with tasks of this module
(cheap, picklable, forked into the workers); the navigation study's own parameters are
tested on a few small environments."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hybrid.campaign import CampaignError, canonical, run_campaign
from models.navigation.campaign import campaign

ROOT = Path(__file__).resolve().parents[1]


def square(k: int) -> dict:
    return {"k": k, "square": k * k}


def square_and_count(k: int, calls: Path) -> dict:
    with open(calls, "a") as handle:
        handle.write(f"{k}\n")
    return square(k)


def quiet(**kwargs):
    problems: list[str] = []
    return run_campaign(report=problems.append, progress=False, **kwargs), problems


# ------------------------------------------------------------------ 1. the manifest
def test_resuming_with_other_parameters_is_refused_naming_the_keys(tmp_path):
    quiet(task=square, n_runs=3, parameters={"obstacles": 10, "seed": 0}, out=tmp_path, workers=1)
    with pytest.raises(CampaignError) as info:
        quiet(task=square, n_runs=3, parameters={"obstacles": 5, "seed": 0}, out=tmp_path, workers=1)
    message = str(info.value)
    assert "obstacles (5 here, 10 there)" in message and "seed" not in message and "--force" in message
    assert "\n" not in message
    # a different package version is a different campaign too
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    manifest["manifest"]["version"] = "0.0.1"
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(CampaignError, match=r"version \('[0-9.]+' here, '0.0.1' there\)"):
        quiet(task=square, n_runs=3, parameters={"obstacles": 10, "seed": 0}, out=tmp_path, workers=1)


def test_force_starts_afresh(tmp_path):
    calls = tmp_path / "calls.txt"
    from functools import partial

    task = partial(square_and_count, calls=calls)
    quiet(task=task, n_runs=3, parameters={"a": 1}, out=tmp_path / "c", workers=1)
    results, _ = quiet(task=task, n_runs=3, parameters={"a": 2}, out=tmp_path / "c", workers=1, force=True)
    assert results == [square(k) for k in range(3)]
    assert calls.read_text().split() == ["0", "1", "2"] * 2  # all computed again
    # and the folder now belongs to the new parameters: resuming with them computes nothing
    quiet(task=task, n_runs=3, parameters={"a": 2}, out=tmp_path / "c", workers=1)
    assert len(calls.read_text().split()) == 6


def test_navigation_campaign_records_its_parameters_and_model(tmp_path):
    rows = campaign(2, n_obstacles=2, seed=3, workers=1, t_final=30.0, out=tmp_path, progress=False)
    manifest = json.loads((tmp_path / "manifest.json").read_text())["manifest"]
    parameters = manifest["parameters"]
    assert parameters["n_obstacles"] == 2 and parameters["seed"] == 3 and parameters["safety"] is True
    assert len(parameters["model"]) == 64  # the automaton's fingerprint
    for change, key in (({"n_obstacles": 3}, "n_obstacles"), ({"seed": 4}, "seed"), ({"safety": False}, "safety"),
                        ({"compare": "planned"}, "compare"), ({"t_final": 31.0}, "t_final")):
        arguments = dict(n_obstacles=2, seed=3, workers=1, t_final=30.0, out=tmp_path, progress=False)
        arguments.update(change)
        with pytest.raises(CampaignError, match=rf"started with other parameters: .*{key} \("):
            campaign(2, **arguments)
    # the same parameters resume without computing (the rows come back equal; NaN included)
    again = campaign(2, n_obstacles=2, seed=3, workers=1, t_final=30.0, out=tmp_path, progress=False)
    assert canonical(again) == canonical(rows)


# ------------------------------------------------------------------ 2. forged run files
FORGERIES = {
    "an empty list": lambda folder: "[]",
    "an empty object": lambda folder: "{}",
    "another run's file": lambda folder: (folder / "run_00000.json").read_text(),
    "a truncated file": lambda folder: (folder / "run_00001.json").read_text()[:25],
    "bytes that are not UTF-8": lambda folder: b"\xff\xfe\x00garbage",
    "an altered result": lambda folder: (folder / "run_00001.json").read_text().replace('"square":1', '"square":7'),
    "a run of another campaign": None,
}


@pytest.mark.parametrize("forgery", sorted(FORGERIES))
def test_forged_run_files_are_reported_and_computed_again(tmp_path, forgery):
    out = tmp_path / "c"
    quiet(task=square, n_runs=4, parameters={"p": 1}, out=out, workers=1)
    runs = out / "runs"
    if forgery == "a run of another campaign":
        other = tmp_path / "other"
        quiet(task=square, n_runs=4, parameters={"p": 2}, out=other, workers=1)
        text = (other / "runs" / "run_00001.json").read_text()
    else:
        text = FORGERIES[forgery](runs)
    target = runs / "run_00001.json"
    if isinstance(text, bytes):
        target.write_bytes(text)
    else:
        target.write_text(text)
    results, problems = quiet(task=square, n_runs=4, parameters={"p": 1}, out=out, workers=1)
    assert results == [square(k) for k in range(4)]
    assert len(problems) == 1 and problems[0].startswith("run_00001.json: ") and "computed again" in problems[0]
    # repaired: a third call finds nothing wrong
    assert quiet(task=square, n_runs=4, parameters={"p": 1}, out=out, workers=1)[1] == []


def test_the_navigation_table_cannot_be_forged_by_copying_a_run(tmp_path):
    rows = campaign(2, n_obstacles=2, seed=5, workers=1, t_final=30.0, out=tmp_path, progress=False)
    runs = tmp_path / "runs"
    shutil.copy(runs / "run_00000.json", runs / "run_00001.json")
    again = campaign(2, n_obstacles=2, seed=5, workers=1, t_final=30.0, out=tmp_path, progress=False)
    assert canonical(again) == canonical(rows) and sorted({r["run"] for r in again}) == [0, 1]


# ------------------------------------------------------------------ 3. one campaign per folder
HOLD_LOCK = """
import sys, time
from filelock import FileLock
lock = FileLock(sys.argv[1]); lock.acquire(); print("held", flush=True); time.sleep(30)
"""


def test_a_second_campaign_into_the_same_folder_is_refused(tmp_path):
    (tmp_path / "c").mkdir()
    holder = subprocess.Popen([sys.executable, "-c", HOLD_LOCK, str(tmp_path / "c" / ".lock")], stdout=subprocess.PIPE,
                              text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(CampaignError, match="another campaign is writing to"):
            quiet(task=square, n_runs=2, parameters={}, out=tmp_path / "c", workers=1)
        assert not (tmp_path / "c" / "runs").exists()  # refused before touching anything
    finally:
        holder.kill()
        holder.wait()
    # released with its holder's death (even a SIGKILL)
    assert quiet(task=square, n_runs=2, parameters={}, out=tmp_path / "c", workers=1)[0] == [square(0), square(1)]


# ------------------------------------------------------------------ 4. Ctrl-C and SIGKILL
SLOW_CAMPAIGN = """
import os, sys, time
sys.path.insert(0, {tests!r})
from hybrid.campaign import run_campaign, CampaignInterrupted

def slow(k):
    with open(os.path.join({out!r}, "pids"), "a") as f:
        f.write(f"{{os.getpid()}}\\n")
    time.sleep(0.4 if k < 2 else 60)
    return {{"k": k, "pid": os.getpid()}}

try:
    run_campaign(slow, 8, parameters={{}}, out={out!r}, workers=2, progress=False)
except CampaignInterrupted as exc:
    print(exc, flush=True)
    sys.exit(130)
"""


def _start(tmp_path):
    out = tmp_path / "c"
    out.mkdir()
    script = SLOW_CAMPAIGN.format(tests=str(ROOT / "tests"), out=str(out))
    process = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, cwd=ROOT)
    deadline = time.monotonic() + 60
    while len(list((out / "runs").glob("run_*.json"))) < 2:  # runs 0 and 1 finish; the others hang
        assert time.monotonic() < deadline and process.poll() is None, process.communicate()
        time.sleep(0.1)
    time.sleep(0.5)  # the workers are now inside the long runs
    return out, process


def _workers(out):
    return {int(line) for line in (out / "pids").read_text().split()}


def _gone(pids, within=5.0):
    deadline = time.monotonic() + within
    alive = set(pids)
    while alive and time.monotonic() < deadline:
        for pid in list(alive):
            try:
                os.kill(pid, 0)
                # a zombie is dead: only its parent has not collected it yet
                with open(f"/proc/{pid}/stat") as handle:
                    if handle.read().split(")")[-1].split()[0] == "Z":
                        alive.discard(pid)
            except (ProcessLookupError, FileNotFoundError):
                alive.discard(pid)
        time.sleep(0.1)
    return not alive


@pytest.mark.skipif(sys.platform != "linux", reason="signals and /proc")
def test_ctrl_c_stops_at_once_keeps_the_finished_runs_and_says_how_to_resume(tmp_path):
    out, process = _start(tmp_path)
    started = time.monotonic()
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=10)
    assert time.monotonic() - started < 3.0, "Ctrl-C must stop within a couple of seconds"
    assert process.returncode == 130, (stdout, stderr)
    assert "Traceback" not in stderr
    assert "interrupted; 2 of 8 runs finished and kept" in stdout and "resume" in stdout
    assert sorted(p.name for p in (out / "runs").glob("*")) == ["run_00000.json", "run_00001.json"]
    assert _gone(_workers(out)), "a worker outlived the campaign"
    # resuming computes only the missing runs
    results, problems = quiet(task=square, n_runs=2, parameters={}, out=out, workers=1)
    assert problems == [] and [r["k"] for r in results] == [0, 1] and "pid" in results[0]


@pytest.mark.skipif(sys.platform != "linux", reason="signals and /proc")
def test_no_worker_outlives_a_killed_parent(tmp_path):
    out, process = _start(tmp_path)
    workers = _workers(out)
    assert len(workers) == 2
    process.kill()
    process.wait()
    assert _gone(workers, within=5.0), "workers of a SIGKILLed campaign are still alive"


# ------------------------------------------------------------------ 5. writes
def test_an_unusable_folder_is_found_before_any_run(tmp_path):
    calls = tmp_path / "calls.txt"
    from functools import partial

    (tmp_path / "a_file").write_text("not a folder")
    with pytest.raises(CampaignError, match="cannot (create|write)"):
        quiet(task=partial(square_and_count, calls=calls), n_runs=3, parameters={}, out=tmp_path / "a_file" / "c")
    assert not calls.exists()


def test_a_failed_write_stops_at_once_keeping_the_finished_runs_and_no_temporary_file(tmp_path, monkeypatch):
    import hybrid.campaign as module

    real, writes = module.os.fsync, []

    def full_disk(fd):
        writes.append(fd)
        if len(writes) > 4:  # the write test and the manifest, then two runs
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd)

    monkeypatch.setattr(module.os, "fsync", full_disk)
    calls = tmp_path / "calls.txt"
    from functools import partial

    with pytest.raises(CampaignError) as info:
        quiet(task=partial(square_and_count, calls=calls), n_runs=10, parameters={}, out=tmp_path / "c", workers=1)
    message = str(info.value)
    assert "No space left on device" in message and "2 of 10 runs finished and kept" in message
    assert len(calls.read_text().split()) == 3  # stopped at the first failed write
    assert sorted(p.name for p in (tmp_path / "c").rglob("*") if p.is_file()) == [
        ".lock", "manifest.json", "run_00000.json", "run_00001.json"]


def vanish(k: int, out: str) -> dict:
    if k == 2:
        shutil.rmtree(out)
    return square(k)


def test_a_vanishing_folder_stops_the_campaign_at_the_next_write(tmp_path):
    from functools import partial

    out = tmp_path / "c"
    with pytest.raises(CampaignError, match="cannot write .*run_00002.json.*2 of 5 runs"):
        quiet(task=partial(vanish, out=str(out)), n_runs=5, parameters={}, out=out, workers=1)


# ------------------------------------------------------------------ 6. counts and schedulers
@pytest.mark.parametrize("n_runs, workers, problem", [(-5, 1, "number of runs"), (0, 1, "number of runs"),
                                                       (2.5, 1, "number of runs"), (3, -1, "workers"),
                                                       (3, 0, "workers")])
def test_bad_counts_are_one_line_errors(tmp_path, n_runs, workers, problem):
    with pytest.raises(CampaignError, match=problem):
        quiet(task=square, n_runs=n_runs, parameters={}, out=tmp_path, workers=workers)
    assert not (tmp_path / "manifest.json").exists()


@pytest.mark.parametrize("arguments, problem", [
    (["--runs", "-5"], "number of runs must be a positive integer, not -5"),
    (["--workers", "-1"], "workers must be a positive integer, not -1"),
    (["--scheduler", "tcp://127.0.0.1:1"], "cannot connect to the Dask scheduler at tcp://127.0.0.1:1"),
    (["--scheduler", "not an address"], "cannot connect to the Dask scheduler"),
    (["--obstacles", "-2"], "n_obstacles must be a non-negative integer"),
    (["--t-final", "nan"], "t_final must be a positive number"),
])
def test_the_campaign_command_gives_one_line_errors(tmp_path, arguments, problem):
    command = [sys.executable, "-m", "hybrid.cli", "campaign", "--runs", "2", "--obstacles", "2",
               "--out", str(tmp_path / "c"), *arguments]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and problem in lines[0], result.stderr
    assert not (tmp_path / "c" / "runs").exists() or not list((tmp_path / "c" / "runs").iterdir())


def test_results_do_not_depend_on_the_number_of_workers(tmp_path):
    one, _ = quiet(task=square, n_runs=6, parameters={}, out=tmp_path / "one", workers=1)
    two, _ = quiet(task=square, n_runs=6, parameters={}, out=tmp_path / "two", workers=2)
    assert one == two == [square(k) for k in range(6)]


def test_prepare_runs_once_in_the_parent_just_before_a_pool_and_messages_carry_the_name(tmp_path):
    """run_campaign(..., prepare=) (what a navigation campaign warms its compiled functions with):
    called once, in this process, before a pool of workers is forked; not for one worker, nor
    when the folder holds every run already.  ``name`` begins every error message."""
    calls = []

    def prepare():
        calls.append(os.getpid())

    assert run_campaign(square, 4, parameters={"t": 1}, workers=2, progress=False, prepare=prepare) == \
        [square(k) for k in range(4)]
    assert calls == [os.getpid()]
    calls.clear()
    run_campaign(square, 4, parameters={"t": 1}, workers=1, progress=False, prepare=prepare)
    assert calls == []
    out = tmp_path / "c"
    run_campaign(square, 4, parameters={"t": 1}, out=out, workers=2, progress=False, prepare=prepare)
    run_campaign(square, 4, parameters={"t": 1}, out=out, workers=2, progress=False, prepare=prepare)  # all kept
    assert calls == [os.getpid()]
    with pytest.raises(CampaignError, match=r"^campaign: workers must be a positive integer"):
        run_campaign(square, 4, parameters={"t": 1}, workers=0)
    with pytest.raises(CampaignError, match=r"^sweep: .* was started with other parameters"):
        run_campaign(square, 4, parameters={"t": 2}, out=out, workers=1, progress=False, name="sweep")
