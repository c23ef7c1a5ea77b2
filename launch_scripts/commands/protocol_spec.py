"""The generated parts of the protocol spec (``docs/PROTOCOL.md``), read from the code itself.

Four tables would go stale if written by hand, so they are generated:

- every key expression, by calling each function of :mod:`protocol.keys` with placeholder ids;
- every message kind, from the union :data:`protocol.messages.Message`;
- every refusal reason the code can emit, by reading the source of :mod:`protocol` and
  :mod:`auctioneer` (the first argument of each ``Refuse``, ``...ProtocolError`` and
  ``TransitionRefused``, followed through helper functions and lookup tables).  A reason the
  reader cannot follow is an error, never a silent gap;
- the conformance rules, from :data:`launch_scripts.testing.conformance.rules.RULES` (what an
  agent must do, the rule's scenario, what the runner does in it).

In the document each table sits between ``<!-- generated: NAME -->`` and
``<!-- end generated: NAME -->``; :func:`update_document` rewrites those blocks and leaves the
prose alone.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from launch_scripts.testing.conformance.rules import RULES, scenario_summary, script_summary
from protocol import keys
from protocol.actions import Rejected
from protocol.messages import PROTOCOL_VERSION
from protocol.schema import message_models, schema_id

SCANNED_PACKAGES = ("protocol", "auctioneer")
"""Where refusal reasons are read from (robots answer with free-text reasons instead)."""
REFUSAL_CALLS = frozenset(
    {
        "Refuse",
        "_refusal",  # the authority gate's: its checks return (reason, detail) pairs
        "ProtocolError",
        "RemoteProtocolError",
        "LocalProtocolError",
        "TransitionRefused",
    }
)
_REJECTED_DEFAULT = str(next(f.default for f in dataclasses.fields(Rejected) if f.name == "code"))
"""The reason a driver gives a frame it could not decode (``Rejected.code``'s default)."""
_KEY_FUNCTION = re.compile(r"(?!.*_from_).*_(key|pattern|prefix|subscriptions)")  # not parsers
_BLOCK = re.compile(
    r"(<!-- generated: (?P<name>[a-z_]+) -->\n)(?P<body>.*?)(<!-- end generated: (?P=name) -->)", re.S
)


class SpecError(RuntimeError):
    """The code could not be read into the spec (names the file, line and what was not understood)."""


# ----------------------------------------------------------------------------- keys


def _placeholder(name: str) -> str:
    return f"__{name}__"


def key_expressions() -> list[tuple[str, str, str]]:
    """``(function, key expression, summary)`` for every key function of :mod:`protocol.keys`.

    Each function is called with the placeholder ``__<parameter>__`` for every parameter and the
    result is shown with ``<parameter>``, so the table is what the code builds.
    """
    rows = []
    for name, function in inspect.getmembers(keys, inspect.isfunction):
        if function.__module__ != keys.__name__ or not _KEY_FUNCTION.fullmatch(name):
            continue
        params = list(inspect.signature(function).parameters)
        result = function(*map(_placeholder, params))
        exprs = result if isinstance(result, tuple) else (result,)
        shown = []
        for expr in exprs:
            for param in params:
                expr = expr.replace(_placeholder(param), f"<{param}>")
            shown.append(expr)
        summary = (inspect.getdoc(function) or "").split("\n\n")[0].replace("\n", " ")
        summary = re.sub(r"^``[^`]*``:\s*", "", summary)  # the key itself is in its own column
        rows.append((f"{name}({', '.join(params)})", ", ".join(shown), summary))
    return rows


# ----------------------------------------------------------------------------- messages


def message_rows() -> list[tuple[str, str, str, str]]:
    """``(kind, model, required fields, summary)`` for every message kind."""
    rows = []
    for kind, model in message_models().items():
        required = [f for f, info in model.model_fields.items() if info.is_required()]
        summary = (inspect.getdoc(model) or "").split("\n\n")[0].replace("\n", " ")
        rows.append((kind, model.__name__, ", ".join(required), summary))
    return rows


# ----------------------------------------------------------------------------- refusal reasons


@dataclass(frozen=True)
class Reason:
    """One refusal reason code and where the code emits it."""

    code: str
    where: str
    """The modules that refuse with it (no line numbers: the spec would go stale on every edit)."""
    detail: str
    """The source of the message that goes with it (an f-string template), or ``""``."""
    local: bool
    """A ``LocalProtocolError``: our own bug, never sent because of a peer."""


def _package_files(package: str) -> Iterator[tuple[str, Path]]:
    root = Path(importlib.import_module(package).__file__ or "").parent
    for path in sorted(root.rglob("*.py")):
        module = ".".join((package, *path.relative_to(root).with_suffix("").parts))
        yield module.removesuffix(".__init__"), path


def _callee(call: ast.Call) -> str:
    func = call.func
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return ""


class _ModuleReader:
    """Follows reason expressions inside one module."""

    def __init__(self, module: str, tree: ast.Module) -> None:
        self.module = module
        self.functions = {
            n.name: n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)
        }
        self.globals: dict[str, ast.expr] = {}
        for node in tree.body:
            if (
                isinstance(node, ast.Assign)
                and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name)
            ):
                self.globals[node.targets[0].id] = node.value
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and node.value:
                self.globals[node.target.id] = node.value
        self.parents: dict[ast.AST, ast.AST] = {}
        for parent in ast.walk(tree):
            for child in ast.iter_child_nodes(parent):
                self.parents[child] = parent

    def enclosing_function(self, node: ast.AST) -> ast.FunctionDef | ast.AsyncFunctionDef | None:
        while node in self.parents:
            node = self.parents[node]
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                return node
        return None

    def strings(self, expr: ast.expr, at: ast.AST) -> list[str] | None:
        """The reason codes ``expr`` can be, ``[]`` for a pass-through, ``None`` if not understood."""
        if isinstance(expr, ast.Constant) and isinstance(expr.value, str):
            return [expr.value]
        if isinstance(expr, ast.IfExp):
            return self._all(expr.body, expr.orelse, at=at)
        if isinstance(expr, ast.Constant) and expr.value is None:
            return []  # a check that found nothing to refuse
        if isinstance(expr, ast.Attribute) and expr.attr == "reason":
            return []  # re-raising a reason refused (and collected) elsewhere
        if isinstance(expr, ast.Attribute) and expr.attr == "code":
            # a driver's Rejected event: the gate's or codec's reason (collected there), or the
            # default for a frame a driver could not decode
            return [_REJECTED_DEFAULT]
        if isinstance(expr, ast.Tuple) and expr.elts:
            return self.strings(expr.elts[0], at)  # a (reason, detail) pair
        if isinstance(expr, ast.Subscript) and isinstance(expr.slice, ast.Constant) and expr.slice.value == 0:
            return self.strings(expr.value, at)  # the reason of a (reason, detail) pair
        if isinstance(expr, ast.Dict):
            values = [v for v in expr.values if v is not None]
            spreads = [v for k, v in zip(expr.keys, expr.values, strict=True) if k is None]
            return self._all(*values, *spreads, at=at)
        if isinstance(expr, ast.DictComp):
            return self.strings(expr.value, at)
        if isinstance(expr, ast.Call):
            name = _callee(expr)
            if name == "get" and isinstance(expr.func, ast.Attribute):
                return self._all(expr.func.value, *expr.args[1:], at=at)
            if name in self.functions:
                returns = [
                    r.value for r in ast.walk(self.functions[name]) if isinstance(r, ast.Return) and r.value
                ]
                return self._all(*returns, at=at)
            return None
        if isinstance(expr, ast.Name):
            function = self.enclosing_function(at)
            if function is not None:
                if expr.id in {a.arg for a in function.args.args + function.args.kwonlyargs}:
                    return []  # a parameter: its callers are read instead
                for node in ast.walk(function):
                    if isinstance(node, ast.Assign) and any(
                        isinstance(t, ast.Name) and t.id == expr.id for t in node.targets
                    ):
                        return self.strings(node.value, node)
            if expr.id in self.globals:
                return self.strings(self.globals[expr.id], at)
        return None

    def _all(self, *exprs: ast.expr, at: ast.AST) -> list[str] | None:
        out: list[str] = []
        for expr in exprs:
            found = self.strings(expr, at)
            if found is None:
                return None
            out.extend(found)
        return out


def _refusal_classes(tree: ast.Module) -> dict[str, bool]:
    """Classes of the module raising a refusal through ``super().__init__``: name -> is local."""
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            bases = {b.id if isinstance(b, ast.Name) else getattr(b, "attr", "") for b in node.bases}
            if bases & REFUSAL_CALLS:
                out[node.name] = "LocalProtocolError" in bases
    return out


def reasons_in_source(module: str, source: str, filename: str = "<source>") -> list[Reason]:
    """The refusal reasons one module's ``source`` emits, in source order.

    Raises :class:`SpecError` naming the line of a refusal whose reason cannot be followed.
    """
    tree = ast.parse(source, filename=filename)
    reader = _ModuleReader(module, tree)
    classes = _refusal_classes(tree)
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call) or not node.args:
            continue
        name = _callee(node)
        if name == "__init__" and isinstance(node.func, ast.Attribute):
            owner = reader.enclosing_function(node)
            cls = reader.parents.get(owner) if owner is not None else None
            if not isinstance(cls, ast.ClassDef) or cls.name not in classes:
                continue
            local = classes[cls.name]
        elif name in REFUSAL_CALLS:
            local = name == "LocalProtocolError"
        else:
            continue
        codes = reader.strings(node.args[0], node)
        if codes is None:
            raise SpecError(
                f"{filename}:{node.lineno}: cannot tell which reason {ast.unparse(node.args[0])!r} is;"
                " use a string literal or a module-level constant"
            )
        if name == "TransitionRefused":  # the message is built from the state table
            detail = "'<machine> in state <state> does not accept <event>'"
        else:
            detail = ast.unparse(node.args[1]) if len(node.args) > 1 else ""
        out += [Reason(code, module, detail, local) for code in codes]
    return out


def refusal_reasons() -> list[Reason]:
    """Every refusal reason code :mod:`protocol` and :mod:`auctioneer` can emit, sorted by code.

    Raises :class:`SpecError` naming the line of a refusal whose reason cannot be followed.
    """
    found: dict[tuple[str, bool], Reason] = {}
    for package in SCANNED_PACKAGES:
        for module, path in _package_files(package):
            for reason in reasons_in_source(module, path.read_text(encoding="utf-8"), str(path)):
                key = (reason.code, reason.local)
                known = found.get(key)
                if known is None:
                    found[key] = reason
                elif module not in known.where.split(", "):
                    found[key] = Reason(reason.code, f"{known.where}, {module}", known.detail, reason.local)
    return sorted(found.values(), key=lambda r: (r.local, r.code, r.where))


# ----------------------------------------------------------------------------- the document


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _code(text: str) -> str:
    return f"`{text}`" if text else ""


def generated_sections() -> dict[str, str]:
    """The body of every generated block of ``docs/PROTOCOL.md``, by block name."""
    reasons = refusal_reasons()
    return {
        "version": f"Protocol version: **{PROTOCOL_VERSION}** (the envelope field `v`).\n",
        "keys": _table(
            ("function in `protocol.keys`", "key expression", "what it carries"),
            [(_code(f), _code(k), s) for f, k, s in key_expressions()],
        ),
        "messages": _table(
            ("`kind`", "model", "required fields (besides the envelope)", "schema", "what it says"),
            [
                (
                    _code(kind),
                    _code(model),
                    ", ".join(
                        _code(f) for f in required.split(", ") if f and f not in ("swarm", "sender", "msg_id")
                    ),
                    _code(schema_id(kind)),
                    summary,
                )
                for kind, model, required, summary in message_rows()
            ],
        ),
        "reasons": _table(
            ("reason", "refused by", "detail (its source)"),
            [(_code(r.code), _code(r.where), _code(r.detail)) for r in reasons if not r.local],
        ),
        "conformance": _table(
            ("rule", "an agent must", "scenario", "the runner"),
            [
                (_code(rule.id), rule.description, scenario_summary(rule), script_summary(rule))
                for rule in RULES
            ],
        ),
        "local_reasons": _table(
            ("reason", "refused by", "detail (its source)"),
            [(_code(r.code), _code(r.where), _code(r.detail)) for r in reasons if r.local],
        ),
    }


def update_document(text: str, sections: dict[str, str] | None = None) -> str:
    """``text`` with every generated block rewritten; :class:`SpecError` for an unknown block name."""
    sections = generated_sections() if sections is None else sections
    seen = set()

    def replace(match: re.Match[str]) -> str:
        name = match["name"]
        if name not in sections:
            raise SpecError(f"unknown generated block {name!r} (known: {', '.join(sorted(sections))})")
        seen.add(name)
        return match[1] + sections[name] + match[4]

    out = _BLOCK.sub(replace, text)
    missing = sorted(set(sections) - seen)
    if missing:
        raise SpecError(f"no generated block for {', '.join(missing)}")
    return out


def check_document(path: Path, render: Callable[[str], str] = update_document) -> bool:
    """Whether the generated blocks of the document at ``path`` are up to date."""
    text = path.read_text(encoding="utf-8")
    return render(text) == text
