"""The drivers' own rule: no ``Any`` in a public signature of ``launch_scripts.drive`` or
``launch_scripts.runtime``.

Every public module-level function, public class (its fields and attributes) and public method
(properties, static and class methods, ``__init__`` included) is resolved with
:func:`typing.get_type_hints`, and each parameter and return type is searched for ``Any`` through
its generic arguments (``dict[str, Any]``, ``Callable[[Any], bytes]``, aliases, TypedDicts).
Names imported only under ``if TYPE_CHECKING:`` are imported here, so those annotations resolve too.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import sys
import types
import typing
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypedDict, get_args, get_origin, get_type_hints

import launch_scripts.drive
import launch_scripts.runtime

PACKAGES = (launch_scripts.drive, launch_scripts.runtime)


def _modules(package: types.ModuleType) -> list[types.ModuleType]:
    names = [package.__name__]
    names += [m.name for m in pkgutil.walk_packages(package.__path__, prefix=package.__name__ + ".")]
    return [importlib.import_module(name) for name in sorted(names)]


def _type_checking_names(module: types.ModuleType) -> dict[str, object]:
    """The module's namespace plus what its ``if TYPE_CHECKING:`` blocks import."""
    namespace = dict(vars(module))
    source = Path(inspect.getfile(module)).read_text(encoding="utf-8")
    for node in ast.parse(source).body:
        if isinstance(node, ast.If) and ast.unparse(node.test) in {"TYPE_CHECKING", "typing.TYPE_CHECKING"}:
            block = ast.Module(body=node.body, type_ignores=[])
            exec(compile(block, inspect.getfile(module), "exec"), namespace)
    return namespace


def _contains_any(hint: object, seen: frozenset[int] = frozenset()) -> bool:
    """Whether ``hint`` is ``Any`` or has ``Any`` somewhere inside it."""
    if hint is Any:
        return True
    if id(hint) in seen:  # a recursive alias: already being searched
        return False
    seen = seen | {id(hint)}
    value = getattr(hint, "__value__", None)  # a TypeAliasType (pydantic's JsonValue is one)
    if value is not None and _contains_any(value, seen):
        return True
    if isinstance(hint, typing.ForwardRef):
        return False
    if typing.is_typeddict(hint):
        return any(_contains_any(h, seen) for h in get_type_hints(hint, include_extras=True).values())
    if isinstance(hint, list):  # the parameter list of a Callable
        return any(_contains_any(h, seen) for h in hint)
    return get_origin(hint) is not None and any(_contains_any(h, seen) for h in get_args(hint))


def _callables(module: types.ModuleType) -> Iterator[tuple[str, Callable[..., object] | type]]:
    """``(qualified name, object)`` for every public function, class and method ``module`` defines."""
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj):
            yield f"{module.__name__}.{name}", obj
        elif inspect.isclass(obj):
            yield f"{module.__name__}.{name}", obj
            for attr, member in vars(obj).items():
                public = not attr.startswith("_") or attr == "__init__"
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if isinstance(member, property):
                    member = member.fget
                if public and inspect.isfunction(member):
                    yield f"{module.__name__}.{name}.{attr}", member


def any_in_signatures(module: types.ModuleType) -> list[str]:
    """``"module.function: parameter"`` for every public annotation of ``module`` that holds ``Any``."""
    namespace = _type_checking_names(module)
    found = []
    for where, obj in _callables(module):
        if inspect.isclass(obj) and issubclass(obj, Exception):
            continue
        globalns = namespace if inspect.isclass(obj) else {**namespace, **obj.__globals__}
        hints = get_type_hints(obj, globalns=globalns, localns=namespace, include_extras=True)
        found += [f"{where}: {param}" for param, hint in hints.items() if _contains_any(hint)]
    return found


def test_drivers_public_signatures_have_no_any() -> None:
    modules = [m for package in PACKAGES for m in _modules(package)]
    assert {"launch_scripts.drive.sim", "launch_scripts.runtime.live"} <= {m.__name__ for m in modules}
    assert sum(1 for m in modules for _ in _callables(m)) > 50  # the walk found the drivers
    found = [where for m in modules for where in any_in_signatures(m)]
    assert found == [], "Any in public driver signatures (give them real types):\n" + "\n".join(found)


class _Shape(TypedDict):
    size: dict[str, Any]


def test_the_check_finds_any_wherever_it_hides(tmp_path: Path) -> None:
    source = (
        "from __future__ import annotations\n"
        "from collections.abc import Callable, Mapping\n"
        "from dataclasses import dataclass\n"
        "from typing import TYPE_CHECKING, Any\n"
        "if TYPE_CHECKING:\n"
        "    from pathlib import Path\n"
        "def clean(path: Path, n: int | None = None) -> list[str]: ...\n"
        "def keywords(**more: Any) -> None: ...\n"
        "def nested(x: Mapping[str, list[tuple[int, Any]]]) -> None: ...\n"
        "def callback(f: Callable[[Any], bytes]) -> None: ...\n"
        "def returns() -> dict[str, Any] | None: ...\n"
        "def _private(x: Any) -> Any: ...\n"
        "@dataclass\n"
        "class Result:\n"
        "    results: dict[str, Any]\n"
        "    path: Path\n"
        "    def as_dict(self) -> dict[str, Any]: ...\n"
        "    @property\n"
        "    def value(self) -> Any: ...\n"
        "    @staticmethod\n"
        "    def make(x: Any) -> Result: ...\n"
        "    def _hidden(self) -> Any: ...\n"
    )
    (tmp_path / "anyprobe.py").write_text(source, encoding="utf-8")
    sys.path.insert(0, str(tmp_path))
    try:
        probe = importlib.import_module("anyprobe")
        assert sorted(any_in_signatures(probe)) == sorted(
            [
                "anyprobe.keywords: more",
                "anyprobe.nested: x",
                "anyprobe.callback: f",
                "anyprobe.returns: return",
                "anyprobe.Result: results",
                "anyprobe.Result.__init__: results",
                "anyprobe.Result.as_dict: return",
                "anyprobe.Result.value: return",
                "anyprobe.Result.make: x",
            ]
        )
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("anyprobe", None)
    assert _contains_any(_Shape)
