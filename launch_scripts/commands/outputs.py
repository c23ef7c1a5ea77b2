"""Where a command will write, checked before it does its work.

A run (simulated or live) can take minutes; a results, log or plot path that cannot be written
would otherwise be found out only at its end, with the run's output lost.  So each command asks
:func:`output_problem` about every path it was given first, and stops with one line naming the
option and the path.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any


def output_problem(option: str, path: str | Path, *, image: bool = False) -> str | None:
    """Why ``path`` (given with ``option``, e.g. ``--out``) cannot be written, or ``None``.

    The check is the write itself: missing parent folders are made (the writers make them
    too), and the file is opened for appending, then removed again if it did not exist.  With
    ``image`` the file name must also end in an image format matplotlib writes (or in none:
    then it writes a PNG).
    """
    target = Path(path)
    if target.is_dir():
        return f"{option} {path}: is a directory, expected a file name"
    if image:
        problem = _image_format_problem(target)
        if problem is not None:
            return f"{option} {path}: {problem}"
    above = next((p for p in target.absolute().parents if p.exists()), None)
    if above is not None and not above.is_dir():
        return f"{option} {path}: cannot write it ({above} is a file, not a folder)"
    existed = target.exists()
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        with target.open("a", encoding="utf-8"):
            pass
    except OSError as exc:
        return f"{option} {path}: cannot write it ({exc.strerror or exc})"
    if not existed:
        with contextlib.suppress(OSError):
            target.unlink()
    return None


def _image_format_problem(target: Path) -> str | None:
    suffix = target.suffix.lower().removeprefix(".")
    if not suffix:
        return None
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if suffix in formats:
        return None
    return f"{suffix!r} is not an image format (one of {', '.join(formats)})"


def results_kept(error: OSError, out: str | None, results: Mapping[str, Any]) -> str:
    """When writing ``--out`` failed at the end of a run (``error``; a full disk: the path was
    checked before the run), write the results JSON to stdout instead, so the run is not lost;
    what to add to the error line ("" for a failure of another output)."""
    from launch_scripts.evaluation.results import results_text

    if out is None or error.filename != str(out):
        return ""
    sys.stdout.write(results_text(results))
    sys.stdout.flush()
    return "; the results are on stdout"
