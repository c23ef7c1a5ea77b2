"""The simulator hands each gate the message its frame was encoded from (no parse, no
validation of the bus's own frames): the run is the one where every gate decodes every frame,
to the byte, clean and under injected faults (duplicated and delayed copies of a frame)."""

from __future__ import annotations

import pytest

from launch_scripts.drive.faults import parse_faults
from launch_scripts.drive.sim import simulate
from launch_scripts.scenario.schema import bundled_scenario_path, load_scenario


@pytest.mark.parametrize(
    ("name", "faults"),
    [("small", None), ("coalition", None), ("small", "drop=0.1,duplicate=0.2,delay=0.1:200ms,seed=3")],
)
def test_handing_gates_the_sent_message_changes_nothing(name: str, faults: str | None) -> None:
    scenario = load_scenario(bundled_scenario_path(name))
    plan = None if faults is None else parse_faults(faults)
    handed = simulate(scenario, plan)
    decoded = simulate(scenario, plan, decode_own_frames=True)
    assert handed.results == decoded.results
    assert handed.log_text == decoded.log_text
    assert handed.stats.messages == decoded.stats.messages > 0
