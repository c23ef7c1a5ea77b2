"""The compiled kernels compiled ahead of time: one extension module, loaded without numba.

Loading the just-in-time kernels in a fresh process costs ~0.6 CPU s even with numba's on-disk
cache filled: numba's import (~0.16 s), the ``scipy.linalg`` import its BLAS check makes
(~0.16 s), its target's registries (~0.3 s) and each kernel's cache entry.  The same kernels
built once by ``numba.pycc`` into an extension module (:mod:`meetpoint._ahead_exports` says
which, with which signatures) load in a few milliseconds and import neither numba nor scipy.

The module is a cache: its file name carries a digest of everything its code comes from (the
kernels' sources, the exports, this module, the numba, llvmlite and numpy versions and the
interpreter), so an edited kernel or an upgraded numba is never served by an old build; a
process that finds no build for its digest uses the just-in-time kernels, as before.  Built by
``python -m meetpoint._ahead`` (about 15 CPU s; :func:`build`), into the directory
:func:`directory` names; the simulator starts that in the background the first time it needs
the kernels and finds no build (``launch_scripts.drive.build``).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.metadata
import importlib.util
import os
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

_HERE = Path(__file__).resolve().parent
_SOURCES = ("_ahead.py", "_ahead_exports.py", "_compiled.py", "_compiled_locus.py", "_kernels.py")
_DISTRIBUTIONS = ("numba", "llvmlite", "numpy")
_PREFIX = "meetpoint_kernels_"
DIRECTORY_VARIABLE = "MEETMARKET_KERNEL_DIR"
"""Environment variable naming the directory of the builds (default: :func:`directory`)."""


KERNELS: dict[str, tuple[str, ...]] = {
    name: tuple(kinds.split())
    for name, kinds in {
        "segment_status_compiled": "f2a f2a f2a f",
        "first_seeing": "f2 f2 f2 f2 f2 f i",
        "live_candidates_compiled": "f2 i1 f f i b",
        "pair_bounds_compiled": "f2 f1 f2 f1 f1 f1 f f f f",
        "triple_bounds_compiled": "i1 i1 f1 f2 f1 f2 f1 f2 f1 f1 f1 f f f f f",
        "triple_candidates_compiled": "f2 f1 f2 f1 f2 f1 f f f f f1 f i",
    }.items()
}
"""The exported kernels (their names in :mod:`meetpoint._compiled_locus` / :mod:`meetpoint._compiled`)
and their arguments: ``f``/``i``/``b`` a float64/int64/bool scalar; ``f2`` a C-contiguous float64
array of 2 dimensions, ``i1`` an int64 one of 1, and so on (``a``: any layout).  An extension
module's wrapper trusts its arguments' types (a wrong one reads wrong memory), so every call goes
through :func:`_guarded`, which converts them as numba's dispatcher would and rejects a wrong
dimension; these are the types the just-in-time kernels are called with."""


def digest() -> str:
    """Hex digest of what the build's code comes from (sources, library versions, interpreter)."""
    h = hashlib.sha256()
    for name in _SOURCES:
        h.update(name.encode() + b"\0" + (_HERE / name).read_bytes() + b"\0")
    for dist in _DISTRIBUTIONS:
        try:
            version = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            version = "-"
        h.update(f"{dist}={version}\0".encode())
    h.update(f"{sys.implementation.cache_tag}\0{sys.version}\0".encode())
    return h.hexdigest()


def module_name() -> str:
    """The extension module's name (its init symbol is derived from it): prefix + digest."""
    return _PREFIX + digest()[:24]


def directory() -> Path:
    """Where builds go: ``$MEETMARKET_KERNEL_DIR``, else ``meetpoint/__pycache__`` (beside
    numba's own cache of these kernels), else the user's cache directory where that is read-only."""
    named = os.environ.get(DIRECTORY_VARIABLE)
    if named:
        return Path(named)
    beside = _HERE / "__pycache__"
    if os.access(beside if beside.exists() else _HERE, os.W_OK):
        return beside
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "meetmarket"


def module_path(where: Path | None = None) -> Path:
    """The build's file for this digest (it may not exist)."""
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    return (where or directory()) / (module_name() + suffix)


def _argument(kind: str) -> Callable[[Any], Any]:
    """The conversion of one argument of kind ``kind`` (see :data:`KERNELS`)."""
    if kind == "f":
        return float
    if kind == "i":
        return int
    if kind == "b":
        return bool
    dtype, ndim = (np.float64 if kind[0] == "f" else np.int64), int(kind[1])

    def array(value: Any) -> Any:
        # a copy only where the caller's array is not C-contiguous of this dtype (the same values)
        out = np.ascontiguousarray(value, dtype=dtype)
        if out.ndim != ndim:
            raise TypeError(f"expected an array of {ndim} dimensions, got {out.ndim}")
        return out

    return array


def _guarded(kernel: Callable[..., Any], kinds: tuple[str, ...]) -> Callable[..., Any]:
    """``kernel`` with its arguments converted to the types it was compiled for (:data:`KERNELS`)."""
    conversions = tuple(_argument(kind) for kind in kinds)

    def call(*args: Any) -> Any:
        if len(args) != len(conversions):
            raise TypeError(f"expected {len(conversions)} arguments, got {len(args)}")
        return kernel(*[convert(arg) for convert, arg in zip(conversions, args, strict=True)])

    call.__name__ = call.__qualname__ = getattr(kernel, "__name__", "kernel")
    return call


def load(where: Path | None = None) -> ModuleType | None:
    """The built kernels for this digest, imported now (each call guarded, :data:`KERNELS`); None
    if there is no build (or it will not load)."""
    path = module_path(where)
    if not path.is_file():
        return None
    name = path.name.split(".")[0]
    try:
        loader = importlib.machinery.ExtensionFileLoader(name, str(path))
        spec = importlib.util.spec_from_file_location(name, path, loader=loader)
        if spec is None:
            return None
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
        kernels = ModuleType("meetpoint._ahead_kernels", f"The kernels of {path}, guarded.")
        for kernel, kinds in KERNELS.items():
            setattr(kernels, kernel, _guarded(getattr(module, kernel), kinds))
    except (ImportError, OSError, AttributeError):
        return None  # a build for another platform, or a broken file: the just-in-time kernels
    return kernels


class AheadUnavailable(RuntimeError):
    """This install cannot build the kernels ahead of time (the message says why): processes use
    the just-in-time kernels, which compute the same bits."""


def _no_pycc() -> str:
    try:
        version = importlib.metadata.version("numba")
    except importlib.metadata.PackageNotFoundError:
        version = "(none installed)"
    return (
        f"numba {version} has no numba.pycc (its ahead-of-time compiler): the kernels run just in "
        "time, none is built ahead of time"
    )


def _import_pycc() -> Any:
    """``numba.pycc`` (untyped: taken as Any), or :class:`AheadUnavailable` saying why not."""
    try:
        with warnings.catch_warnings():  # numba marks pycc "pending deprecation" (still in 0.68)
            warnings.simplefilter("ignore", DeprecationWarning)
            warnings.simplefilter("ignore", PendingDeprecationWarning)
            return importlib.import_module("numba.pycc")
    except ImportError:  # a numba that dropped pycc, or no numba at all
        raise AheadUnavailable(_no_pycc()) from None


def unavailable() -> str | None:
    """Why this install cannot build the kernels ahead of time (numba without ``numba.pycc``,
    which numba marks pending deprecation), or None if it may.  Finds ``numba.pycc`` without
    running it (numba itself is imported)."""
    try:
        found = importlib.util.find_spec("numba.pycc") is not None
    except (ImportError, ValueError):
        found = False
    return None if found else _no_pycc()


def build(where: Path | None = None) -> Path:
    """Compile the exports into the module :func:`module_path` names (numba.pycc; ~15 CPU s);
    :class:`AheadUnavailable` where numba has no ``numba.pycc``.

    Compiled in a fresh temporary directory beside the target and moved into place in one
    rename, so a reader never sees half a file; builds of other digests there are removed."""
    pycc = _import_pycc()
    from meetpoint._ahead_exports import exports

    target = module_path(where)
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=".build-") as scratch:
        cc = pycc.CC(module_name())
        cc.output_dir = scratch
        cc.verbose = False
        for name, (function, signature) in exports().items():
            cc.export(name, signature)(function)
        cc.compile()
        (built,) = Path(scratch).glob(module_name() + ".*")
        os.replace(built, target)
    for old in target.parent.glob(_PREFIX + "*" + importlib.machinery.EXTENSION_SUFFIXES[0]):
        if old != target:
            old.unlink(missing_ok=True)
    return target


if __name__ == "__main__":
    try:
        print(build(Path(sys.argv[1]) if len(sys.argv) > 1 else None))
    except AheadUnavailable as exc:
        print(f"python -m meetpoint._ahead: {exc}", file=sys.stderr)
        raise SystemExit(3) from None
