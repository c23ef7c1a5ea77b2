"""Telling a peer's departure from the hub's (``Presence``), and what is held and sent again
across a hub outage (``Outbox``), on synthetic event times.  The live behaviour (real hub killed
and restarted) is in ``tests/integration/test_hub_restart.py``."""

from __future__ import annotations

from launch_scripts.runtime.hub_link import HubLink
from launch_scripts.runtime.outbox import Outbox
from launch_scripts.runtime.presence import LOSS_GRACE, REJOIN_GRACE, SETTLE, Change, Presence


def connected_presence() -> tuple[HubLink, Presence]:
    link = HubLink()
    link.router(True, wall=0.0)
    presence = Presence(link)
    assert presence.token("r1", True, 0.0) == [Change("r1", True, 0.0)]
    assert presence.token("r2", True, 0.0) == [Change("r2", True, 0.0)]
    return link, presence


def test_a_token_that_vanishes_while_the_hub_stays_is_a_loss_after_the_grace() -> None:
    _, presence = connected_presence()
    presence.token("r1", False, 10.0)
    assert presence.due(10.0 + LOSS_GRACE / 2) == []
    assert presence.due(10.0 + LOSS_GRACE) == [Change("r1", False, 10.0)]
    assert presence.present == {"r2"}


def test_tokens_that_vanish_just_before_the_hub_link_closes_are_away_not_lost() -> None:
    link, presence = connected_presence()
    presence.token("r1", False, 10.0)  # zenoh reports the tokens first, then the transport
    presence.token("r2", False, 10.0)
    link.router(False, wall=10.001)
    assert presence.due(11.0) == [] and presence.away == {"r1", "r2"}
    assert presence.settling(11.0) and not presence.ready_to_flush(11.0)
    link.router(True, wall=12.0)
    assert presence.token("r1", True, 12.3) == [] and presence.token("r2", True, 12.5) == []
    assert presence.due(12.0 + REJOIN_GRACE + 1) == []
    assert presence.present == {"r1", "r2"}
    assert not presence.ready_to_flush(12.6) and presence.ready_to_flush(12.8)
    assert presence.settling(12.5 + SETTLE / 2) and not presence.settling(12.5 + SETTLE)


def test_a_peer_that_does_not_come_back_with_the_hub_is_lost_as_of_the_outage() -> None:
    link, presence = connected_presence()
    link.router(False, wall=10.0)
    presence.token("r1", False, 10.001)  # after the transport event: away at once
    presence.token("r2", False, 10.001)
    link.router(True, wall=12.0)
    presence.token("r2", True, 12.4)
    assert presence.due(12.0 + REJOIN_GRACE - 0.1) == []
    assert presence.due(12.0 + REJOIN_GRACE) == [Change("r1", False, 10.0)]
    assert presence.present == {"r2"}


def test_without_any_router_nothing_is_ever_put_down_to_a_hub_outage() -> None:
    presence = Presence(HubLink())  # peers among themselves
    presence.token("r1", True, 0.0)
    presence.token("r1", False, 1.0)
    assert presence.due(1.0 + LOSS_GRACE) == [Change("r1", False, 1.0)]
    assert not presence.settling(5.0) and presence.ready_to_flush(5.0)


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_the_outbox_holds_frames_while_the_hub_is_away_and_resends_the_last_lease() -> None:
    link, clock, sent = HubLink(), Clock(), []
    link.router(True, wall=0.0)
    ready = [False]
    outbox = Outbox(lambda k, p: sent.append(k), link, resend_window=1.0, ready=lambda: ready[0], wall=clock)
    for t, key in ((0.0, "old"), (9.5, "recent"), (9.9, "last")):
        clock.now = t
        outbox.publish(key, b"")
    link.router(False, wall=10.0)
    clock.now = 10.5
    outbox.publish("while away", b"")
    link.router(True, wall=11.0)
    clock.now = 11.1
    outbox.publish("back, receivers not yet", b"")
    assert sent == ["old", "recent", "last"]
    ready[0] = True
    clock.now = 11.5
    assert outbox.flush() == 4
    assert sent[3:] == ["recent", "last", "while away", "back, receivers not yet"]
    outbox.publish("after", b"")
    assert sent[-1] == "after" and outbox.flush() == 0
    assert outbox.stats.as_dict() == {"held": 2, "resent": 2, "dropped": 0, "outages": 1}
