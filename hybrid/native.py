"""The per-step functions compiled to machine code: CasADi's C code generation, compiled by the
system's C compiler and loaded back (``ca.external``), for ``simulate(..., backend="c")``.

CasADi evaluates an ``SXFunction`` on its virtual machine, one instruction at a time; a large
function (the navigation model's per-step check) runs several times faster compiled with
``cc -O1``, and its outputs are bit for bit the same: the generated C performs the same
operations in the same order, and no fast-math flag is given (benchmarks/native.py measures
whole runs).  The functions a run calls at every solver step (the flow, the step check, the
relation states, the conditions) are generated into one C file per automaton structure,
compiled once and kept in a cache folder keyed by a hash of their serialisation (so a changed
model never loads stale code); later runs, and a campaign's workers, load the library.

The compiler is ``$CC`` or ``cc``; the cache folder ``$HYBRID_CACHE`` or
``~/.cache/hybrid``.  Where there is no compiler, or it fails, :func:`native` raises
:class:`NativeUnavailable` with the reason, and ``simulate`` falls back to CasADi's virtual
machine with a warning naming it.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from . import crossing

FLAGS = ("-O1", "-shared", "-fPIC")
_FAILED: dict[str, str] = {}


def _renamed(function: ca.Function, name: str) -> ca.Function:
    """The same SX function under another name (calling it on its own symbols inlines it)."""
    inputs = function.sx_in()
    return ca.Function(name, inputs, function.call(inputs))


class NativeUnavailable(RuntimeError):
    """No C compiler, or the compilation failed (the message says which)."""


def cache_folder() -> Path:
    return Path(os.environ.get("HYBRID_CACHE") or Path.home() / ".cache" / "hybrid")


def compiler() -> str:
    return os.environ.get("CC") or "cc"


#: The functions a run calls at every solver step, compiled for every mode.
KINDS = ("flow", "step_check", "relation_state", "step_state", "relation_values", "conditions")


class NativeView:
    """A Compiled (hybrid.compile) whose per-step functions are machine code; everything else
    (resets and Jacobians built on first use, the scans of small modes) is the Compiled's own."""

    def __init__(self, comp, functions: dict[str, ca.Function], library: Path, symbols: dict[str, str]) -> None:
        self._comp = comp
        # the library file and each function's symbol in it ("kind:mode"), for hybrid.stepper
        self.library, self.symbols = library, symbols
        for kind in KINDS:
            setattr(self, kind, {mode: functions[f"{kind}:{mode}"] for mode in comp.flow})
        self._intervals = {mode: functions[f"scan_interval:{mode}"] for mode in comp.flow
                           if f"scan_interval:{mode}" in functions}
        self._scans: dict[tuple[str, int], ca.Function] = {}

    def __getattr__(self, name: str):
        return getattr(self._comp, name)

    def step_scan(self, mode: str, points: int) -> ca.Function:
        """In a mode of many relations, the scan of the compiled relation state and interval
        tests (hybrid.crossing.step_scan); else the Compiled's own."""
        if mode not in self._intervals:
            return self._comp.step_scan(mode, points)
        if (mode, points) not in self._scans:
            self._scans[mode, points] = crossing.step_scan(self.relation_state[mode], self.condition_sets[mode],
                                                           self.analysis.z.shape[0], points, self._intervals[mode])
        return self._scans[mode, points]


def native_view(comp) -> NativeView:
    """The per-step functions of a Compiled, compiled into one library and loaded.  A mode of many
    relations (hybrid.crossing.split) also gets its interval tests compiled: its scan maps them
    and the compiled relation state.  A small mode's scan stays on the virtual machine (one flat
    function over all its points, it tripled a small model's compile time for a few per cent of
    its run; a 10-obstacle navigation model's took two minutes)."""
    from .compile import densified

    functions = {f"{kind}:{mode}": densified(getattr(comp, kind)[mode]) for kind in KINDS for mode in comp.flow}
    functions.update({f"scan_interval:{mode}": crossing.scan_interval(comp.relation_state[mode],
                                                                     comp.condition_sets[mode])
                      for mode in comp.flow if crossing.split(len(comp.analysis.modes[mode].relations))})
    return NativeView(comp, *native(functions))


def native(functions: dict[str, ca.Function]) -> tuple[dict[str, ca.Function], Path, dict[str, str]]:
    """The same functions (name -> Function), compiled to one shared library and loaded; the
    library and the functions' symbols in it."""
    digest = hashlib.sha256()
    digest.update(ca.__version__.encode())
    for name in sorted(functions):
        digest.update(name.encode())
        digest.update(functions[name].serialize().encode())
    key = digest.hexdigest()[:24]
    # one symbol per function in the library: the names CasADi gave them repeat across modes
    symbols = {name: f"f{k}_{key}" for k, name in enumerate(sorted(functions))}

    def generate(work: str) -> Path:
        generator = ca.CodeGenerator(f"hybrid_{key}.c", {"with_header": False})
        for name, function in functions.items():
            generator.add(_renamed(function, symbols[name]))
        generator.generate(work + os.sep)
        return Path(work) / f"hybrid_{key}.c"

    library = _cached_library(f"hybrid_{key}", generate)
    try:
        return {name: ca.external(symbols[name], str(library)) for name in functions}, library, symbols
    except RuntimeError as exc:
        raise NativeUnavailable(f"the compiled library {library} could not be loaded: {exc}") from None


def source_library(source: Path) -> Path:
    """A C source file of this package compiled into a shared library (cached by its text)."""
    text = source.read_text()

    def generate(work: str) -> Path:
        target = Path(work) / source.name
        target.write_text(text)
        return target

    return _cached_library(f"{source.stem}_{hashlib.sha256(text.encode()).hexdigest()[:24]}", generate)


def _cached_library(stem: str, generate) -> Path:
    """The library ``stem`` (a name that hashes what it is built from) in the cache folder,
    built on first use by compiling ``generate(folder)``; a failure is remembered for the
    process and raised as NativeUnavailable."""
    cc = _compiler()
    # the compiler and its flags are part of what the library is built from
    stem = f"{stem}_{hashlib.sha256((cc + ' '.join(FLAGS)).encode()).hexdigest()[:8]}"
    if stem in _FAILED:
        raise NativeUnavailable(_FAILED[stem])
    library = cache_folder() / f"{stem}.so"
    if not library.exists():
        try:
            _build(generate, library, cc)
        except NativeUnavailable as exc:
            _FAILED[stem] = str(exc)  # not tried again in this process
            raise
    return library


def _compiler() -> str:
    cc = shutil.which(compiler())
    if cc is None:
        raise NativeUnavailable(f"no C compiler: '{compiler()}' is not on PATH (set CC)")
    return cc


def _build(generate, library: Path, cc: str) -> None:
    """Write the C file (``generate(folder) -> path``) in a temporary folder of the cache,
    compile it and move the library into place."""
    folder = library.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise NativeUnavailable(f"cannot create the cache folder {folder}: {exc.strerror or exc}") from None
    with tempfile.TemporaryDirectory(dir=folder) as work:
        source = generate(work)
        target = Path(work) / library.name
        try:
            run = subprocess.run([cc, *FLAGS, "-o", str(target), str(source), "-lm"],
                                 capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise NativeUnavailable(f"the C compiler '{cc}' did not run: {exc}") from None
        if run.returncode != 0:
            raise NativeUnavailable(f"the C compiler '{cc}' failed: {run.stderr.strip()[:300]}")
        # several processes may build the same library: each renames its own, complete, file
        os.replace(target, library)
