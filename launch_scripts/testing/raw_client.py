"""A raw robot client for protocol tests: a separate process with its own zenoh session
(:mod:`launch_scripts.runtime.raw_peer`), driven from the test, that sends exactly the bytes the
test gives it and records every frame it receives.

:class:`RawPeer` is the remote control (tokens, subscriptions, raw puts); :class:`RobotClient`
speaks the protocol as one robot on top of it: :meth:`~RobotClient.send` a message,
:meth:`~RobotClient.expect` one, and read :attr:`~RobotClient.frames`.
"""

from __future__ import annotations

import base64
import contextlib
import json
import queue
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from launch_scripts.testing.processes import Proc
from protocol import keys
from protocol.actions import Send
from protocol.authority import message_id
from protocol.codec import ProtocolError, decode, encode
from protocol.messages import AUCTIONEER_ID, Message

if TYPE_CHECKING:
    from launch_scripts.runtime.live import MarketClock

COMMAND_TIMEOUT = 20.0
"""Seconds the peer process may take to answer a command."""


class RawPeer:
    """Drives a ``raw_peer`` process: tokens, subscriptions, queries and raw puts; samples read
    back.

    If its session could not be opened (the hub refused its credentials, or it has none),
    :attr:`refused` says why; that is an error unless ``expect_refusal``.
    """

    def __init__(self, proc: Proc, *, expect_refusal: bool = False) -> None:
        self.proc = proc
        self.samples: list[tuple[str, bytes]] = []
        self.sample_times: list[float] = []
        """When the peer process received each of :attr:`samples` (Unix s)."""
        self.tokens: list[tuple[float, str, bool]] = []
        """Liveliness changes seen by :meth:`watch`: (Unix s, key, up)."""
        self._events: queue.SimpleQueue[dict[str, Any]] = queue.SimpleQueue()
        self._n = 0
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        # Opening a session that the hub refuses takes the connect timeout, hence the longer wait.
        first = self._expect(lambda e: e["event"] in ("ready", "refused"), 30.0)
        self.refused: str | None = str(first.get("error")) if first["event"] == "refused" else None
        """Why the session could not be opened (``None``: it is open)."""
        if self.refused is not None and not expect_refusal:
            raise RuntimeError(f"raw peer could not connect: {self.refused}\n{self.proc.log()}")

    def _read(self) -> None:
        assert self.proc.popen.stdout is not None
        for line in self.proc.popen.stdout:
            self._events.put(json.loads(line))

    def _expect(self, match: Callable[[dict[str, Any]], bool], timeout: float) -> dict[str, Any]:
        deadline = time.monotonic() + timeout
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"raw peer: nothing matching within {timeout:g} s\n{self.proc.log()}")
            try:
                event = self._events.get(timeout=min(remaining, 0.5))
            except queue.Empty:
                # Exited, and its last words (a "refused" event, say) are all read.
                if not self._reader.is_alive() and self._events.empty():
                    self.proc.process.wait(timeout=5)
                    raise RuntimeError(
                        f"raw peer exited ({self.proc.process.returncode})\n{self.proc.log()}"
                    ) from None
                continue
            self._record(event)
            if match(event):
                return event

    def _command(self, **command: Any) -> None:
        self._commands([command])

    def _commands(self, commands: Sequence[dict[str, Any]]) -> None:
        """Send ``commands`` at once and wait for the last one's answer: the peer handles its
        commands in order, so then every one of them is done (one round trip, not one each)."""
        if not commands:
            return
        assert self.proc.popen.stdin is not None
        for command in commands:
            self.proc.popen.stdin.write((json.dumps(command) + "\n").encode())
        self.proc.popen.stdin.flush()
        self._n += len(commands)
        last = self._n - 1
        self._expect(lambda e: e["event"] == "ok" and e["n"] == last, COMMAND_TIMEOUT)

    def token(self, key: str) -> None:
        """Declare a liveliness token on ``key``."""
        self._command(op="token", key=key)

    def subscribe(self, key: str, *, in_link_order: bool = False) -> None:
        """Subscribe to ``key``: :attr:`samples`.  ``in_link_order``: as the market's processes
        do (:func:`~launch_scripts.runtime.callbacks.in_link_order`)."""
        self._command(op="sub", key=key, **({"in_link_order": True} if in_link_order else {}))

    def watch(self, key: str) -> None:
        """Watch the liveliness tokens matching ``key`` (those already up too): :attr:`tokens`."""
        self._command(op="watch", key=key)

    def get(self, key: str) -> None:
        """Query ``key``; the replies become samples."""
        self._command(op="get", key=key)

    def drain(self) -> list[tuple[str, bytes]]:
        """Every sample received so far (those not yet read are read now)."""
        self.poll()
        return self.samples

    def put(self, key: str, data: bytes) -> None:
        """Put ``data``, exactly these bytes, on ``key``."""
        self.put_all([(key, data)])

    def put_all(self, frames: Iterable[tuple[str, bytes]]) -> None:
        """Put each ``(key, data)`` in order, as one batch of commands: a thousand frames take
        one round trip to the peer process, not a thousand (which on a loaded machine can take
        longer than the market they are meant for)."""
        self._commands([{"op": "put", "key": k, "data": base64.b64encode(d).decode()} for k, d in frames])

    def wait_for_sample(
        self, match: Callable[[str, bytes], bool], timeout: float = 20.0
    ) -> tuple[str, bytes]:
        """The first sample (already seen or arriving within ``timeout`` s) that ``match``es."""
        for key, data in self.samples:
            if match(key, data):
                return key, data
        event = self._expect(
            lambda e: e["event"] == "sample" and match(e["key"], base64.b64decode(e["data"])),
            timeout,
        )
        return event["key"], base64.b64decode(event["data"])

    def next_sample(self, timeout: float) -> None:
        """Wait at most ``timeout`` s for one more sample (``TimeoutError`` if none came)."""
        self._expect(lambda e: e["event"] == "sample", timeout)

    def poll(self) -> None:
        """Record the samples that arrived so far, without waiting."""
        while True:
            try:
                event = self._events.get_nowait()
            except queue.Empty:
                return
            self._record(event)

    def _record(self, event: dict[str, Any]) -> None:
        if event["event"] == "sample":
            self.samples.append((event["key"], base64.b64decode(event["data"])))
            self.sample_times.append(float(event.get("t", time.time())))
        elif event["event"] == "token":
            self.tokens.append((float(event["t"]), event["key"], bool(event["up"])))


@dataclass(frozen=True)
class Frame:
    """One sample received: its key, its bytes and the message (``None`` if it does not decode)."""

    key: str
    data: bytes
    message: Message | None


def _kind_of(kind: str | type[Any]) -> str:
    if isinstance(kind, str):
        return kind
    return str(kind.model_fields["kind"].default)


class RobotClient:
    """One robot of ``swarm`` speaking raw protocol: it listens where a robot listens (its inbox,
    the broadcast, and the market clock) and holds the robot's liveliness token if ``alive``."""

    def __init__(self, peer: RawPeer, swarm: str, robot_id: str, *, alive: bool = True) -> None:
        self.peer = peer
        self.swarm = swarm
        self.robot_id = robot_id
        self._taken: set[int] = set()
        self._incarnation: int | None = None
        self._seq = 0
        for key in (*keys.robot_subscriptions(swarm, robot_id), keys.clock_key(swarm)):
            peer.subscribe(key)
        if alive:
            self.go_alive()

    def go_alive(self) -> None:
        """Declare the robot's liveliness token (the auctioneer counts it as joined)."""
        self.peer.token(keys.robot_alive_key(self.swarm, self.robot_id))

    def clock(self, timeout: float = 30.0) -> MarketClock:
        """The market clock, once the auctioneer published it (waiting at most ``timeout`` s).

        The auctioneer publishes it after it subscribed and every expected robot's liveliness
        token is up: send ``robot_state`` only after it, as a robot does.
        """
        from launch_scripts.runtime.live import MarketClock

        key = keys.clock_key(self.swarm)
        _, data = self.peer.wait_for_sample(lambda k, _d: k == key, timeout=timeout)
        clock = MarketClock.from_bytes(data, self.swarm)
        if self._incarnation is None:  # this run's: ids from before its epoch are stale
            self._incarnation = max(int(time.time() * 1000), int(clock.epoch * 1000))
        return clock

    def envelope(self) -> dict[str, Any]:
        """``swarm``, ``sender`` and a fresh ``msg_id`` for this robot's next message.

        The ids are of one incarnation (Unix ms, stamped when :meth:`clock` first returned, or
        now): the auctioneer refuses ids from before the run's epoch (``stale``) and repeats
        (``replayed``).
        """
        if self._incarnation is None:
            self._incarnation = int(time.time() * 1000)
        self._seq += 1
        return {
            "swarm": self.swarm,
            "sender": self.robot_id,
            "msg_id": message_id(self._incarnation, self._seq),
        }

    def send(self, message: Message, to: str = AUCTIONEER_ID, *, key: str | None = None) -> None:
        """Encode ``message`` and put it where a robot sends it to ``to`` (the auctioneer, a robot
        id, or ``"*"``), or on ``key`` if given (e.g. to test a frame on the wrong key)."""
        self.peer.put(key or keys.key_for_send(self.swarm, Send(to=to, message=message)), encode(message))

    def put(self, key: str, data: bytes) -> None:
        """Put raw bytes (a malformed frame, say) on ``key``."""
        self.peer.put(key, data)

    @property
    def frames(self) -> list[Frame]:
        """Every frame received so far, in arrival order."""
        self.peer.poll()
        return [self._frame(key, data) for key, data in self.peer.samples]

    @staticmethod
    def _frame(key: str, data: bytes) -> Frame:
        try:
            message: Message | None = decode(data)
        except ProtocolError:
            message = None
        return Frame(key, data, message)

    def expect(self, kind: str | type[Any], timeout: float = 30.0, **fields: Any) -> Any:
        """The earliest message of ``kind`` (a kind string such as ``"award"`` or a message class)
        with these field values that no earlier :meth:`expect` returned, waiting at most
        ``timeout`` seconds; ``TimeoutError`` lists what did arrive."""
        wanted = _kind_of(kind)

        def match(index: int, data: bytes) -> bool:
            if index in self._taken:
                return False
            message = self._frame("", data).message
            return (
                message is not None
                and message.kind == wanted
                and all(getattr(message, k, object()) == v for k, v in fields.items())
            )

        deadline = time.monotonic() + timeout
        while True:
            self.peer.poll()
            for index, (_, data) in enumerate(self.peer.samples):
                if match(index, data):
                    self._taken.add(index)
                    return decode(data)
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                seen = [f.message.kind if f.message else f.key for f in self.frames]
                raise TimeoutError(
                    f"{self.robot_id}: no {wanted} {fields or ''} within {timeout:g} s; got {seen}"
                )
            with contextlib.suppress(TimeoutError):
                self.peer.next_sample(timeout=min(remaining, 0.5))
