"""Fault injection: drop, duplicate and delay a seeded fraction of the frames a driver sends.

The injector sits between the kernel and the transport: the kernel hands a driver each ``Send``
(:func:`launch_scripts.drive.kernel.perform`), the driver encodes it and, before the frame goes
on its bus (the simulator's queue, a zenoh ``put``), asks :meth:`FaultInjector.fate` what
happens to it.  The simulator asks once per delivery (each robot a broadcast reaches draws its
own fate), a live process once per ``put``.  The market clock is not a frame of the market and
is never touched (a robot that misses it asks again).

The option's grammar (``--faults`` of ``meetmarket simulate``, ``run``, ``auctioneer``,
``agent``)::

    FAULTS  = ITEM ("," ITEM)*
    ITEM    = "drop=" FRACTION | "duplicate=" FRACTION | "delay=" FRACTION [":" DURATION]
            | "seed=" INTEGER
    DURATION = NUMBER ("ms" | "s")          (default 100ms)

e.g. ``drop=0.1,duplicate=0.1,delay=0.05:200ms,seed=7``.  Fractions lie in [0, 1] and add up to
at most 1: a frame is dropped, duplicated (two copies, back to back), delayed (by a uniform
draw in ``[0, DURATION]``) or delivered, each with its fraction.  Durations are market seconds in
the simulator and wall seconds live.  The same seed gives the same fates in the same order.
"""

from __future__ import annotations

import random
import re
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

DEFAULT_DELAY_BOUND = 0.1
"""Seconds a delayed frame waits at most when ``delay=`` names no bound."""

MAX_DELAY_BOUND = 60.0
"""Largest accepted delay bound (s): longer only tests patience, not delivery."""

_DURATION = re.compile(r"(?P<value>[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?P<unit>ms|s)")


class FaultSpecError(ValueError):
    """A ``--faults`` value that is not in the grammar; the message names the item and value."""


@dataclass(frozen=True, slots=True)
class FaultPlan:
    """Fractions of frames (0..1) dropped, duplicated and delayed; ``delay_bound`` in seconds."""

    drop: float = 0.0
    duplicate: float = 0.0
    delay: float = 0.0
    delay_bound: float = DEFAULT_DELAY_BOUND
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("drop", "duplicate", "delay"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise FaultSpecError(f"{name}={value!r} is not a fraction between 0 and 1")
        if self.drop + self.duplicate + self.delay > 1.0 + 1e-12:
            raise FaultSpecError(
                f"drop + duplicate + delay = {self.drop + self.duplicate + self.delay:g} is over 1"
            )
        if not 0.0 <= self.delay_bound <= MAX_DELAY_BOUND:
            raise FaultSpecError(
                f"delay bound {self.delay_bound!r} s is not between 0 and {MAX_DELAY_BOUND:g} s"
            )

    @property
    def active(self) -> bool:
        """Whether any frame can be touched."""
        return self.drop > 0 or self.duplicate > 0 or self.delay > 0

    def describe(self) -> str:
        """The plan in the option's grammar (what :func:`parse_faults` reads back)."""
        delay = f"{self.delay:g}:{self.delay_bound * 1000:g}ms"
        return f"drop={self.drop:g},duplicate={self.duplicate:g},delay={delay},seed={self.seed}"


def _fraction(item: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise FaultSpecError(f"{item}: {text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:  # also refuses nan
        raise FaultSpecError(f"{item}: {text!r} is not a fraction between 0 and 1")
    return value


def _duration(item: str, text: str) -> float:
    match = _DURATION.fullmatch(text.strip())
    if match is None:
        raise FaultSpecError(f"{item}: {text!r} is not a duration such as 200ms or 0.5s")
    value = float(match["value"])
    return value / 1000.0 if match["unit"] == "ms" else value


def parse_faults(text: str) -> FaultPlan:
    """The :class:`FaultPlan` of a ``--faults`` value (grammar in the module docstring).

    Raises :class:`FaultSpecError` naming the offending item and value.
    """
    fields: dict[str, float | int] = {}
    if not text.strip():
        raise FaultSpecError("empty; expected e.g. drop=0.1,duplicate=0.1,seed=7")
    seen: set[str] = set()
    for item in (item.strip() for item in text.split(",")):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not value.strip():
            raise FaultSpecError(f"{item!r} is not NAME=VALUE (names: drop, duplicate, delay, seed)")
        if name in seen:
            raise FaultSpecError(f"{name!r} is given twice")
        seen.add(name)
        if name in ("drop", "duplicate"):
            fields[name] = _fraction(item, value)
        elif name == "delay":
            fraction, colon, bound = value.partition(":")
            fields["delay"] = _fraction(item, fraction)
            if colon:
                fields["delay_bound"] = _duration(item, bound)
        elif name == "seed":
            try:
                seed = int(value)
            except ValueError:
                raise FaultSpecError(f"{item}: {value!r} is not an integer") from None
            if seed < 0:
                raise FaultSpecError(f"{item}: the seed must be >= 0")
            fields["seed"] = seed
        else:
            raise FaultSpecError(f"unknown item {name!r} (names: drop, duplicate, delay, seed)")
    return FaultPlan(
        drop=float(fields.get("drop", 0.0)),
        duplicate=float(fields.get("duplicate", 0.0)),
        delay=float(fields.get("delay", 0.0)),
        delay_bound=float(fields.get("delay_bound", DEFAULT_DELAY_BOUND)),
        seed=int(fields.get("seed", 0)),
    )


Fate = tuple[float, ...]
"""What becomes of one frame: the delay (s) of each copy delivered; ``()`` is dropped."""

DELIVERED: Fate = (0.0,)


@dataclass
class FaultInjector:
    """Draws each frame's :data:`Fate` from ``plan``, seeded by the plan's seed and ``stream``
    (one stream per sending process, so two processes of one run draw differently)."""

    plan: FaultPlan
    stream: str = ""
    counts: Counter[str] = field(default_factory=Counter)
    """Frames by fate: ``delivered``, ``dropped``, ``duplicated``, ``delayed``."""

    def __post_init__(self) -> None:
        self._random = random.Random(f"{self.plan.seed}:{self.stream}")

    def fate(self) -> Fate:
        """The next frame's fate (one draw, two for a delay)."""
        plan = self.plan
        if not plan.active:
            self.counts["delivered"] += 1
            return DELIVERED
        draw = self._random.random()
        if draw < plan.drop:
            self.counts["dropped"] += 1
            return ()
        if draw < plan.drop + plan.duplicate:
            self.counts["duplicated"] += 1
            return (0.0, 0.0)
        if draw < plan.drop + plan.duplicate + plan.delay:
            self.counts["delayed"] += 1
            return (self._random.uniform(0.0, plan.delay_bound),)
        self.counts["delivered"] += 1
        return DELIVERED


Put = Callable[[str, bytes], None]
Later = Callable[[float, Callable[[], None]], None]


def faulty_sender(put: Put, injector: FaultInjector, later: Later) -> Put:
    """``put(key, data)`` through ``injector``: each frame is dropped, put twice, put after its
    delay (``later(seconds, action)``), or put, as its fate says."""

    def send(key: str, data: bytes) -> None:
        for delay in injector.fate():
            if delay > 0.0:
                later(delay, lambda: put(key, data))
            else:
                put(key, data)

    return send
