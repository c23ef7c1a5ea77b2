"""The agent command template: ``--agent "CMD {id} ..."``, one process per robot.

Placeholders, filled in for each robot the runner starts:

- ``{id}``: the robot's id (required);
- ``{connect}``: the hub's endpoint (``tls/127.0.0.1:PORT`` with credentials, a
  ``unixsock-stream/...`` path with ``--insecure``);
- ``{scenario}``: the path of the rule's scenario TOML file;
- ``{keys}``: the folder of the swarm's credentials (``meetmarket keys``; the robot's identity is
  ``{keys}/{id}.json5``); refused with ``--insecure``, where there are none.

The command is split like a POSIX shell would (``shlex``) but never run through one; ``{{`` and
``}}`` stand for literal braces.
"""

from __future__ import annotations

import shlex
import shutil
import string
from collections.abc import Mapping
from dataclasses import dataclass

PLACEHOLDERS = ("id", "connect", "scenario", "keys")
REQUIRED = ("id",)


class TemplateError(ValueError):
    """A command template that cannot be used; the message is one line naming what is wrong."""


@dataclass(frozen=True, slots=True)
class AgentTemplate:
    """A checked command template (see the module docstring)."""

    text: str
    words: tuple[str, ...]

    @classmethod
    def parse(cls, text: str, *, insecure: bool) -> AgentTemplate:
        """Check ``text``: it splits, names only known placeholders, has ``{id}``, no ``{keys}``
        when ``insecure``, and its program exists.  :class:`TemplateError` otherwise."""
        try:
            words = tuple(shlex.split(text))
        except ValueError as error:
            raise TemplateError(f"--agent {text!r}: cannot split it into words: {error}") from None
        if not words:
            raise TemplateError(
                "--agent is empty: give the command that starts one robot, e.g. "
                "'meetmarket agent --keys {keys} --id {id} --scenario {scenario} --stay'"
            )
        used: set[str] = set()
        for word in words:
            try:
                fields = [f for _, f, spec, conv in string.Formatter().parse(word) if f is not None]
                specs = [(spec, conv) for _, f, spec, conv in string.Formatter().parse(word) if f is not None]
            except ValueError as error:
                raise TemplateError(f"--agent {text!r}: bad braces in {word!r}: {error}") from None
            for name in fields:
                if name not in PLACEHOLDERS:
                    raise TemplateError(
                        f"--agent {text!r}: unknown placeholder {{{name}}} (known: "
                        f"{', '.join('{' + p + '}' for p in PLACEHOLDERS)}; write {{{{ }}}} for a brace)"
                    )
            if any(spec or conv for spec, conv in specs):
                raise TemplateError(f"--agent {text!r}: placeholders take no format spec ({word!r})")
            used.update(fields)
        missing = [p for p in REQUIRED if p not in used]
        if missing:
            raise TemplateError(
                f"--agent {text!r} has no {{{missing[0]}}}: each robot it starts must be told its id"
            )
        if insecure and "keys" in used:
            raise TemplateError(f"--agent {text!r} uses {{keys}}, but --insecure runs without credentials")
        program = words[0]
        if "{" not in program and shutil.which(program) is None:
            raise TemplateError(f"--agent {text!r}: program {program!r} not found")
        return cls(text=text, words=words)

    def argv(self, values: Mapping[str, str]) -> list[str]:
        """The command for one robot, its placeholders filled from ``values``."""
        return [word.format(**{p: values.get(p, "") for p in PLACEHOLDERS}) for word in self.words]
