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


def native(functions: dict[str, ca.Function]) -> tuple[dict[str, ca.Function], Path, dict[str, str]]:
    """The same functions (name -> Function), compiled to one shared library and loaded; the
    library and the functions' symbols in it (:func:`native_library`)."""
    library, symbols = native_library(functions)
    try:
        return {name: ca.external(symbols[name], str(library)) for name in functions}, library, symbols
    except RuntimeError as exc:
        raise NativeUnavailable(f"the compiled library {library} could not be loaded: {exc}") from None


def native_library(functions: dict[str, ca.Function]) -> tuple[Path, dict[str, str]]:
    """The shared library holding the functions (built on first use, cached), and the symbol
    of each function in it (hybrid.stepper calls them from C)."""
    cc = _compiler()
    digest = hashlib.sha256()
    digest.update(ca.__version__.encode())
    digest.update(" ".join(FLAGS).encode())
    for name in sorted(functions):
        digest.update(name.encode())
        digest.update(functions[name].serialize().encode())
    key = digest.hexdigest()[:24]
    if key in _FAILED:
        raise NativeUnavailable(_FAILED[key])
    # one symbol per function in the library: the names CasADi gave them repeat across modes
    symbols = {name: f"f{k}_{key}" for k, name in enumerate(sorted(functions))}
    library = cache_folder() / f"hybrid_{key}.so"
    if not library.exists():
        renamed = {name: _renamed(functions[name], symbols[name]) for name in functions}

        def generate(work: str) -> Path:
            generator = ca.CodeGenerator(f"hybrid_{key}.c", {"with_header": False})
            for f in renamed.values():
                generator.add(f)
            generator.generate(work + os.sep)
            return Path(work) / f"hybrid_{key}.c"

        try:
            _build(generate, library, cc)
        except NativeUnavailable as exc:
            _FAILED[key] = str(exc)  # not tried again in this process
            raise
    return library, symbols


def source_library(source: Path) -> Path:
    """A C source file of this package compiled into a shared library (cached by its text)."""
    cc = _compiler()
    text = source.read_text()
    key = hashlib.sha256((text + " ".join(FLAGS) + cc).encode()).hexdigest()[:24]
    if key in _FAILED:
        raise NativeUnavailable(_FAILED[key])
    library = cache_folder() / f"{source.stem}_{key}.so"
    if not library.exists():
        def generate(work: str) -> Path:
            target = Path(work) / source.name
            target.write_text(text)
            return target

        try:
            _build(generate, library, cc)
        except NativeUnavailable as exc:
            _FAILED[key] = str(exc)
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
