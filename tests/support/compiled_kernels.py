"""Fill numba's on-disk cache of the project's compiled kernels: ``python -m tests.support.compiled_kernels``.

After a clean install (a fresh clone in CI) the first process that uses the compiled box-push
search or segment kernel compiles them (about 9 CPU s; loading them from the cache afterwards
costs about 1 CPU s), and every process that gets there before the first has written the cache
compiles them too: in a whole-suite run both xdist workers did, in their first box-push test.
The suite starts this once in the background at its start (``tests/conftest.py``), so the
workers and the children find the kernels compiled.  One small box push compiles every kernel
the market's tests use (the seven cache entries a push-heavy market simulation writes); then the
build of the same kernels ahead of time starts in the background.
"""

from __future__ import annotations


def compile_kernels() -> None:
    """Load the compiled box-push search and segment kernel and answer one box push with them."""
    from meetpoint import Mover, World, box_push, load_compiled_kernel, load_compiled_search

    load_compiled_search()
    load_compiled_kernel()
    world = World([[(4, 2), (6, 2), (6, 5), (4, 5)]])  # the bundled "small" scenario's obstacle
    box_push(world, Mover((2, 6), 0.25), Mover((9, 7), 1.0), (8, 4), 0.8)


def build_ahead() -> None:
    """Start the build of the kernels ahead of time unless it is built (``meetpoint._ahead``;
    the tests of that build wait for it rather than build it too); it reuses numba's cache just
    filled, and runs on in its own process at low priority."""
    from launch_scripts.drive.ahead_build import start_background_build

    start_background_build()


if __name__ == "__main__":
    compile_kernels()
    build_ahead()
