"""The ``--fault`` grammar and the pure machinery of the faults that act inside the graph."""

from __future__ import annotations

import pytest

from lander_core.faults import (
    CommandDrop,
    CommandHold,
    FaultKind,
    GraphFaults,
    StateFreeze,
    delay_ticks,
    parse_fault,
    parse_faults,
)
from lander_core.validate import ConfigError

pytestmark = pytest.mark.pure


@pytest.mark.parametrize(
    "text, kind, at_s, node, probability, duration_s, spec",
    [
        ("kill:control@5s", FaultKind.KILL, 5.0, "control", 0.0, 0.0, "kill:control@5s"),
        ("kill:guidance@0s", FaultKind.KILL, 0.0, "guidance", 0.0, 0.0, "kill:guidance@0s"),
        ("kill:sim", FaultKind.KILL, 0.0, "sim", 0.0, 0.0, "kill:sim@0s"),
        ("drop-commands:0.2", FaultKind.DROP_COMMANDS, 0.0, "", 0.2, 0.0, "drop-commands:0.2"),
        ("drop-commands:1@2.5", FaultKind.DROP_COMMANDS, 2.5, "", 1.0, 0.0, "drop-commands:1@2.5s"),
        ("delay-commands:50ms", FaultKind.DELAY_COMMANDS, 0, "", 0, 0.05, "delay-commands:50ms"),
        ("freeze-state:1s", FaultKind.FREEZE_STATE, 0.0, "", 0.0, 1.0, "freeze-state:1s"),
        (" freeze-state: 1.5 @ 500ms ", FaultKind.FREEZE_STATE, 0.5, "", 0, 1.5,
         "freeze-state:1.5s@500ms"),
    ],
)  # fmt: skip
def test_spellings_parse_and_their_canonical_spelling_parses_back(
    text, kind, at_s, node, probability, duration_s, spec
):
    fault = parse_fault(text)
    assert fault.kind is kind and fault.node == node
    assert fault.at_s == pytest.approx(at_s)
    assert fault.probability == pytest.approx(probability)
    assert fault.duration_s == pytest.approx(duration_s)
    assert fault.spec == spec
    assert parse_fault(fault.spec) == fault


@pytest.mark.parametrize(
    "text, words",
    [
        ("explode:control", "unknown fault 'explode'"),
        ("kill", "expected kill:VALUE[@TIME]"),
        ("kill:", "expected kill:VALUE[@TIME]"),
        ("kill:Control!", "is not a node name"),
        ("kill:control@soon", "TIME: 'soon' is not a time"),
        ("kill:control@-1s", "is not a time"),
        ("kill:control@7200s", "must be within 0-3600 s"),
        ("drop-commands:lots", "probability 'lots' is not a number"),
        ("drop-commands:1.5", "probability must be within 0-1"),
        ("drop-commands:nan", "probability must be within 0-1"),
        ("delay-commands:0ms", "the duration must be > 0"),
        ("delay-commands:11s", "must be within 0-10 s"),
        ("freeze-state:1h", "is not a time"),
    ],
)
def test_bad_spellings_are_refused_naming_the_option_and_the_part(text, words):
    with pytest.raises(ConfigError) as err:
        parse_fault(text)
    assert str(err.value).startswith("--fault ")
    assert words in str(err.value)


def test_several_faults_but_no_kind_or_kill_twice():
    faults = parse_faults(["kill:control@5s", "kill:guidance@0s", "drop-commands:0.2"])
    assert [f.kind for f in faults] == [FaultKind.KILL, FaultKind.KILL, FaultKind.DROP_COMMANDS]
    with pytest.raises(ConfigError, match="drop-commands is given twice"):
        parse_faults(["drop-commands:0.2", "drop-commands:0.3"])
    with pytest.raises(ConfigError, match="kill:control is given twice"):
        parse_faults(["kill:control@1s", "kill:control@2s"])


def test_the_simulators_parameter_carries_the_graph_faults_only():
    faults = parse_faults(["kill:control@5s", "freeze-state:1s@2s", "drop-commands:0.2"])
    graph = GraphFaults.of(faults)
    assert graph.any and graph.delay is None
    assert graph.spec == "drop-commands:0.2;freeze-state:1s@2s"
    assert GraphFaults.parse(graph.spec) == graph
    assert not GraphFaults.parse("").any and GraphFaults.parse("").spec == ""
    with pytest.raises(ConfigError, match="sim.faults: kill:control@5s is the bringup's"):
        GraphFaults.parse("kill:control@5s")


def test_drops_are_reproducible_per_seed_and_episode_and_start_at_their_time():
    fault = parse_fault("drop-commands:0.2@1s")
    times = [i / 60 for i in range(6000)]

    def draws(seed, episode):
        drop = CommandDrop(fault, seed, episode)
        return [drop.drops(t) for t in times]

    first = draws(3, 1)
    assert first == draws(3, 1)
    assert first != draws(3, 2) and first != draws(4, 1)
    assert not any(first[:60])  # before 1 s: none
    share = sum(first[60:]) / len(first[60:])
    assert 0.17 < share < 0.23  # 5940 draws of p = 0.2: the standard deviation is 0.005
    assert not any(CommandDrop(parse_fault("drop-commands:0"), 0, 1).drops(t) for t in times)
    assert all(CommandDrop(parse_fault("drop-commands:1"), 0, 1).drops(t) for t in times)


def test_a_delay_in_ticks_is_the_nearest_whole_tick_and_at_least_one():
    assert delay_ticks(parse_fault("delay-commands:50ms"), 60.0) == 3
    assert delay_ticks(parse_fault("delay-commands:1ms"), 60.0) == 1
    assert delay_ticks(parse_fault("delay-commands:1s"), 60.0) == 60


def test_a_hold_flies_each_command_its_delay_after_it_arrived_in_order():
    hold = CommandHold(parse_fault("delay-commands:100ms@1s"))
    hold.push(0.5, "a")  # before the start: due at once
    assert hold.due(0.5) == (0.5, "a")
    hold.push(1.0, "b")
    hold.push(1.05, "c")
    assert hold.due(1.09) is None and len(hold) == 2
    assert hold.due(1.1) == (pytest.approx(1.1), "b")
    assert hold.due(1.3) == (pytest.approx(1.15), "c")
    assert hold.due(2.0) is None and len(hold) == 0


def test_a_freeze_holds_for_its_window_only():
    freeze = StateFreeze(parse_fault("freeze-state:1s@2s"))
    assert [freeze.active(t) for t in (0.0, 1.99, 2.0, 2.5, 2.999, 3.0, 4.0)] == [
        False, False, True, True, True, False, False,
    ]  # fmt: skip
