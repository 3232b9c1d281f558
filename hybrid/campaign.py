"""Campaigns: many independent runs of one task, on all cores or a Dask cluster, streamed
to a folder as they finish, resumable, and never mixed with runs of another campaign.

A campaign folder holds

* ``manifest.json``: what the campaign was started with (the caller's parameters, e.g. a
  model's :func:`hybrid.io.fingerprint`, and this package's version) and its digest;
* ``runs/run_<k>.json``: one finished run, ``{"run": k, "manifest": digest, "result": ...,
  "checksum": ...}``, the checksum a SHA-256 of the rest;
* ``.lock``: held (``filelock``) while a campaign writes to the folder.

Resuming into a folder started with other parameters is a :class:`CampaignError` naming
the keys that differ (``force=True`` starts afresh).  A run file that is undecodable,
truncated, of another run or another campaign, or altered, is reported and computed again.
Ctrl-C stops the workers at once and keeps every finished run; so does a failed write,
found at the first one (the folder is tried before any run starts).  Workers ignore Ctrl-C
(the parent stops them) and end themselves when the parent dies, even by SIGKILL.

>>> import tempfile
>>> folder = tempfile.mkdtemp()
>>> run_campaign(abs, 3, parameters={"task": "abs"}, out=folder, workers=1, progress=False)
[0, 1, 2]
>>> run_campaign(abs, 3, parameters={"task": "neg"}, out=folder, workers=1, progress=False)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
hybrid.campaign.CampaignError: ... was started with other parameters: task ('neg' here, 'abs' there); ...
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import sys
import threading
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from tqdm import tqdm

from .errors import ModelError

MANIFEST_FORMAT = 1
# how often a worker looks whether its parent is still alive
PARENT_POLL_SECONDS = 0.5


class CampaignError(ModelError):
    """A campaign cannot start or go on; the message says why and what was kept."""


class CampaignInterrupted(CampaignError):
    """Ctrl-C: the finished runs are kept; the same call resumes."""


def canonical(value: Any) -> str:
    """The JSON text that checksums are taken over: sorted keys, no spaces, floats as
    Python writes them (they read back equal)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=True)


def digest(value: Any) -> str:
    return hashlib.sha256(canonical(value).encode()).hexdigest()


def atomic_write(path: Path, text: str) -> None:
    """Write next to the target, then rename: a kill leaves the old file or the new one,
    never half of one, and a failed write (a full disk) leaves no temporary file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def _short(text: str, limit: int = 60) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, dict) and value:
        out: dict[str, Any] = {}
        for key, item in value.items():
            out.update(_flatten(item, f"{prefix}{key}."))
        return out
    return {prefix[:-1]: value}


def _differences(here: Mapping[str, Any], there: Mapping[str, Any]) -> list[str]:
    """The keys (dotted, the caller's parameters without a prefix) whose values differ."""
    a, b = _flatten({**here["parameters"], **{k: v for k, v in here.items() if k != "parameters"}}), \
        _flatten({**there.get("parameters", {}), **{k: v for k, v in there.items() if k != "parameters"}})
    out = []
    for key in sorted(set(a) | set(b)):
        if key not in b:
            out.append(f"{key} ({_short(repr(a[key]))} here, absent there)")
        elif key not in a:
            out.append(f"{key} (absent here, {_short(repr(b[key]))} there)")
        elif canonical(a[key]) != canonical(b[key]):
            out.append(f"{key} ({_short(repr(a[key]))} here, {_short(repr(b[key]))} there)")
    return out or ["the manifest's text"]


class _Folder:
    """The campaign folder: manifest, run files, lock."""

    def __init__(self, out: Path, manifest: dict[str, Any], force: bool) -> None:
        self.out, self.runs = out, out / "runs"
        self.manifest = manifest
        self.digest = digest(manifest)
        self.force = force
        self.problems: list[str] = []

    def open(self) -> None:
        try:
            self.runs.mkdir(parents=True, exist_ok=True)
            # Try a write now, not after hours of runs: an unwritable folder or a full disk.
            atomic_write(self.out / ".write-test", "ok\n")
            (self.out / ".write-test").unlink()
        except OSError as exc:
            raise CampaignError(f"cannot write to {self.out}: {exc.strerror or exc}") from None
        path = self.out / "manifest.json"
        if path.exists() and not self.force:
            try:
                stored = json.loads(path.read_text(encoding="utf-8"))
                parameters = stored["manifest"]
                if not isinstance(parameters, dict) or not isinstance(parameters.get("parameters", {}), dict):
                    raise TypeError
            except (OSError, ValueError, KeyError, TypeError, UnicodeDecodeError):
                raise CampaignError(f"{path} is not a campaign manifest; use --force (force=True) "
                                    f"to start afresh, or another output folder") from None
            if digest(parameters) != self.digest:
                raise CampaignError(f"{self.out} was started with other parameters: "
                                    f"{'; '.join(_differences(self.manifest, parameters))}; use --force "
                                    f"(force=True) to start afresh, or another output folder")
        elif path.exists() or self.force:
            shutil.rmtree(self.runs, ignore_errors=True)
            self.runs.mkdir(parents=True, exist_ok=True)
        if not path.exists() or self.force:
            self.write(path, json.dumps({"format": MANIFEST_FORMAT, "digest": self.digest, "manifest": self.manifest},
                                        indent=2, allow_nan=True) + "\n")

    def write(self, path: Path, text: str) -> None:
        try:
            atomic_write(path, text)
        except OSError as exc:
            raise CampaignError(f"cannot write {path}: {exc.strerror or exc}") from None

    def path(self, k: int) -> Path:
        return self.runs / f"run_{k:05d}.json"

    def save(self, k: int, result: Any) -> None:
        record = {"run": k, "manifest": self.digest, "result": result}
        record["checksum"] = digest(record)
        self.write(self.path(k), canonical(record) + "\n")

    def finished(self, n_runs: int) -> dict[int, Any]:
        """The valid runs already in the folder; each invalid one is noted in ``problems``."""
        done: dict[int, Any] = {}
        for path in sorted(self.runs.glob("run_*.json")):
            try:
                k = int(path.stem.split("_", 1)[1])
            except ValueError:
                self.problems.append(f"{path.name}: not a run file name")
                continue
            if not 0 <= k < n_runs:
                continue
            why = self._check(path, k)
            if why is None:
                done[k] = json.loads(path.read_text(encoding="utf-8"))["result"]
            else:
                self.problems.append(f"{path.name}: {why}; computed again")
        return done

    def _check(self, path: Path, k: int) -> str | None:
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError):
            return "unreadable"
        except ValueError:
            return "not valid JSON (truncated?)"
        if not isinstance(record, dict) or set(record) != {"run", "manifest", "result", "checksum"}:
            return "not a run record"
        if record["run"] != k:
            return f"holds run {_short(repr(record['run']))}, not {k}"
        if record["manifest"] != self.digest:
            return "from another campaign"
        checksum = record.pop("checksum")
        if checksum != digest(record):
            return "checksum mismatch (altered)"
        return None


def _watch_parent(parent: int) -> None:
    """In a worker: end when the parent is gone (a SIGKILLed parent cannot stop its pool)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            # PR_SET_PDEATHSIG: the kernel sends SIGKILL when the parent thread dies.
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)
        except (OSError, AttributeError):
            pass

    def poll() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            threading.Event().wait(PARENT_POLL_SECONDS)

    threading.Thread(target=poll, daemon=True).start()
    if os.getppid() != parent:
        os._exit(1)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    processes = list(getattr(pool, "_processes", {}).values())
    for process in processes:
        if process.is_alive():
            process.kill()
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.join(timeout=2.0)


def _check_counts(n_runs: Any, workers: Any) -> None:
    if isinstance(n_runs, bool) or not isinstance(n_runs, int) or n_runs < 1:
        raise CampaignError(f"the number of runs must be a positive integer, not {_short(repr(n_runs))}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise CampaignError(f"workers must be a positive integer, not {_short(repr(workers))}")


def run_campaign(task: Callable[[int], Any], n_runs: int, *, parameters: Mapping[str, Any],
                 out: str | Path | None = None, workers: int | None = None, scheduler: Any = None,
                 progress: bool = True, force: bool = False, desc: str = "runs",
                 report: Callable[[str], None] | None = None, name: str = "campaign",
                 prepare: Callable[[], None] | None = None) -> list[Any]:
    """``[task(0), ..., task(n_runs - 1)]``, computed on ``workers`` processes (default: all
    cores), or on a Dask scheduler (an address or a ``Client``).  ``task`` must be picklable
    (a module-level function or a ``functools.partial`` of one) and return JSON data.

    With ``out``, every finished run is written to the folder at once and a later call with
    the same ``parameters`` computes only the runs missing (see the module docstring).
    ``report`` receives one line per invalid run file found (default: printed to stderr).
    Raises :class:`CampaignError` (a ``ModelError``) on bad counts, an unusable folder,
    another campaign holding the folder, a failed write, a failed run, or Ctrl-C, each time
    with every finished run kept on disk.  ``name`` begins every message (``hybrid.sweep``
    runs its grid as a campaign named "sweep").  ``prepare()`` is called once in this process
    just before it forks a pool of workers, which inherit what it built (it is not called when
    the runs go to a Dask scheduler or to one worker, or are all in the folder already)."""
    report = report or (lambda line: print(f"{name}: {line}", file=sys.stderr))
    try:
        return _run(task, n_runs, parameters, out, workers, scheduler, progress, force, desc, report, prepare)
    except CampaignError as exc:
        raise type(exc)(f"{name}: {exc}") from None  # every message below is the campaign's own


def _run(task, n_runs, parameters, out, workers, scheduler, progress, force, desc, report, prepare) -> list[Any]:
    _check_counts(n_runs, workers)
    from . import __version__

    manifest = {"parameters": dict(parameters), "runs_format": MANIFEST_FORMAT, "version": __version__}
    canonical(manifest)  # parameters must be JSON data; a TypeError here names the culprit
    client, own = _connect(scheduler)  # before any file is touched: a bad address fails first
    try:
        return _in_folder(task, n_runs, manifest, out, workers, client, progress, force, desc, report, prepare)
    finally:
        if own:
            client.close()


def _in_folder(task, n_runs, manifest, out, workers, client, progress, force, desc, report, prepare) -> list[Any]:
    if out is None:
        return _compute(task, n_runs, {}, None, workers, client, progress, desc, prepare)
    from filelock import FileLock, Timeout

    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CampaignError(f"cannot create {out}: {exc.strerror or exc}") from None
    lock = FileLock(str(out / ".lock"), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        raise CampaignError(f"another campaign is writing to {out} (it holds {out / '.lock'}); wait for "
                            f"it to finish or use another output folder") from None
    except OSError as exc:
        raise CampaignError(f"cannot lock {out}: {exc.strerror or exc}") from None
    try:
        folder = _Folder(out, manifest, force)
        folder.open()
        done = folder.finished(n_runs)
        for line in folder.problems:
            report(line)
        return _compute(task, n_runs, done, folder, workers, client, progress, desc, prepare)
    finally:
        lock.release()


def _compute(task, n_runs, done, folder, workers, client, progress, desc, prepare) -> list[Any]:
    results = dict(done)
    todo = [k for k in range(n_runs) if k not in results]
    bar = tqdm(total=n_runs, initial=n_runs - len(todo), unit="run", disable=not progress, desc=desc)

    def finished(k: int, result: Any) -> None:
        if folder is not None:
            folder.save(k, result)
        results[k] = result
        bar.update(1)

    def kept() -> str:
        where = f" in {folder.runs}" if folder is not None else ""
        return f"{len(results)} of {n_runs} runs finished and kept{where}"

    try:
        if not todo:
            pass
        elif client is not None:
            _on_dask(task, todo, client, finished)
        elif (workers or os.cpu_count() or 1) == 1 or len(todo) == 1:
            for k in todo:
                finished(k, _call(task, k))
        else:
            if prepare is not None:
                prepare()
            _on_pool(task, todo, min(workers or os.cpu_count() or 1, len(todo)), finished)
    except KeyboardInterrupt:
        resume = " (run the same command again to resume)" if folder is not None else ""
        raise CampaignInterrupted(f"interrupted; {kept()}{resume}") from None
    except CampaignError as exc:
        raise CampaignError(f"{exc}; {kept()}") from None
    finally:
        bar.close()
    return [results[k] for k in range(n_runs)]


def _call(task, k):
    try:
        return task(k)
    except (KeyboardInterrupt, CampaignError):
        raise
    except Exception as exc:  # a failed run ends the campaign, reported in one line
        raise CampaignError(f"run {k} failed: {type(exc).__name__}: {exc}") from None


def _on_pool(task, todo, workers, finished) -> None:
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_watch_parent, initargs=(os.getpid(),))
    try:
        futures = {pool.submit(_call, task, k): k for k in todo}
        pending = set(futures)
        while pending:
            # A timeout, so that Ctrl-C is seen within a second even while every run is long.
            ready, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
            for future in ready:
                finished(futures[future], future.result())
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)


def _connect(scheduler: Any) -> tuple[Any, bool]:
    """(client, whether we opened it) for a scheduler address or Client; (None, False) without."""
    if scheduler is None:
        return None, False
    try:
        from dask.distributed import Client
    except ImportError:
        raise CampaignError("a scheduler needs dask.distributed (pip install 'dask[distributed]')") from None
    if isinstance(scheduler, Client):
        return scheduler, False
    try:
        return Client(scheduler, timeout="5s"), True
    except Exception as exc:  # OSError, TimeoutError, ValueError: a bad or unreachable address
        raise CampaignError(f"cannot connect to the Dask scheduler at {_short(str(scheduler))}: "
                            f"{type(exc).__name__}: {_short(str(exc), 120)}") from None


def _on_dask(task, todo, client, finished) -> None:
    from dask.distributed import as_completed

    futures = []
    try:
        futures = client.map(_call, [task] * len(todo), todo, pure=False)
        index = {future.key: k for future, k in zip(futures, todo)}
        for future in as_completed(futures):
            finished(index[future.key], future.result())
    except BaseException:
        if futures:
            client.cancel(futures)
        raise
