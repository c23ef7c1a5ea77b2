"""The test tree's own rule: a test module imports shared helpers only from ``tests.support``
(never another test module or a ``conftest``), so each test file can be read and run alone."""

from __future__ import annotations

import ast
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def _imported_test_modules(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            names = [f"(relative) {node.module or ''}"]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        for name in names:
            inside = name == "tests" or name.startswith(("tests.", "(relative)"))
            if inside and not (name == "tests.support" or name.startswith("tests.support.")):
                found.append(name)
    return found


def test_test_modules_import_helpers_only_from_tests_support() -> None:
    modules = sorted(p for p in TESTS.rglob("*.py") if "support" not in p.relative_to(TESTS).parts)
    assert len(modules) > 30  # the walk found the tree
    offenders = {str(p.relative_to(TESTS)): names for p in modules if (names := _imported_test_modules(p))}
    assert offenders == {}


def test_the_check_catches_imports_of_test_modules(tmp_path: Path) -> None:
    probe = tmp_path / "test_probe.py"
    probe.write_text(
        "import tests.oracle\n"
        "from tests.agents.test_robot import SPEC\n"
        "from tests.integration.conftest import ROOT\n"
        "from .helpers import x\n"
        "from tests.support.agents import Bus\n"
        "import tests.support.oracle\n",
        encoding="utf-8",
    )
    assert _imported_test_modules(probe) == [
        "tests.oracle",
        "tests.agents.test_robot",
        "tests.integration.conftest",
        "(relative) helpers",
    ]
