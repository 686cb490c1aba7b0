"""Injected command-age models: spelling, reproducible draws, and which command a step flies."""

from __future__ import annotations

import numpy as np
import pytest

from lander_core.latency import MAX_AGE_TICKS, DelayLine, LatencyModel, parse_latency
from lander_core.validate import ConfigError

pytestmark = pytest.mark.pure


def test_spellings_parse_to_normalised_models_that_spell_back_to_themselves():
    assert parse_latency("") is None and parse_latency("none") is None
    fixed = parse_latency("fixed:3")
    assert (fixed.ages, fixed.probabilities, fixed.spec) == ((3,), (1.0,), "fixed:3")
    dist = parse_latency(" dist:1=3, 0=1 ")  # weights normalised, ages sorted
    assert dist.ages == (0, 1) and dist.probabilities == pytest.approx((0.25, 0.75))
    assert parse_latency(dist.spec) == dist
    assert parse_latency("dist:0=1,5=0").spec == "fixed:0"  # a zero weight drops the age
    assert dist.mean_ticks() == pytest.approx(0.75) and dist.max_age == 1


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("fixed", "expected none, fixed:N"),
        ("fixed:-1", r"age -1 must be in \[0, 600\]"),
        (f"fixed:{MAX_AGE_TICKS + 1}", "must be in"),
        ("fixed:1.5", "not a whole number"),
        ("dist:0=0.5,1", "'1' is not AGE=WEIGHT"),
        ("dist:0=x", "weight 'x' is not a number"),
        ("dist:0=-1", "must be finite and >= 0"),
        ("dist:0=0,1=0", "sum to 0"),
        ("dist:1=1,1=2", "named twice"),
        ("from:run.mcap", "names a recording"),
        ("gauss:2", "unknown model 'gauss'"),
    ],
)
def test_bad_spellings_name_the_parameter_and_the_problem(spec, match):
    with pytest.raises(ConfigError, match=match) as err:
        parse_latency(spec, "sim.latency_model")
    assert str(err.value).startswith("sim.latency_model: ")


def test_a_measured_histogram_becomes_its_distribution():
    model = LatencyModel.from_histogram({0: 870, 1: 120, 3: 10, 4: 0})
    assert model.ages == (0, 1, 3)
    assert model.probabilities == pytest.approx((0.87, 0.12, 0.01))
    with pytest.raises(ConfigError, match="no step with a command age"):
        LatencyModel.from_histogram({})


def test_draws_are_reproducible_per_seed_and_episode_and_follow_the_weights():
    model = parse_latency("dist:0=0.7,1=0.2,4=0.1")
    draw = model.sampler(seed=3, episode=2)
    first = [draw() for _ in range(20000)]
    again = model.sampler(seed=3, episode=2)
    assert [again() for _ in range(20000)] == first
    other = model.sampler(seed=3, episode=3)
    assert [other() for _ in range(200)] != first[:200]
    counts = np.bincount(first, minlength=5)
    assert counts[2] == counts[3] == 0
    # each share within 4 binomial standard deviations of its weight
    for age, p in zip(model.ages, model.probabilities, strict=True):
        sigma = np.sqrt(p * (1.0 - p) / len(first))
        assert abs(counts[age] / len(first) - p) < 4.0 * sigma
    fixed = parse_latency("fixed:2").sampler(seed=0, episode=1)
    assert {fixed() for _ in range(10)} == {2}


def _fly(ages: list[int], n_steps: int) -> list[int]:
    """The state tick of the command flown at each step when every state k's command arrives
    before step k (lockstep) and the draws are ``ages``."""
    it = iter(ages)
    line: DelayLine[int] = DelayLine(lambda: next(it), keep_ticks=max(ages))
    flown = []
    for k in range(n_steps):
        line.push(k, k)  # the command of state k is named by its state
        flown.append(line.pick(k))
    return flown


def test_a_fixed_age_flies_the_command_of_the_state_that_many_ticks_back():
    flown = _fly([3] * 12, 12)
    # the first steps have no command that old yet: the oldest one (the release command) flies
    assert flown == [0, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8]


def test_a_step_never_flies_an_older_command_than_the_step_before_it():
    flown = _fly([0, 0, 0, 3, 0, 2, 2, 1], 8)
    # step 3 would go back to state 0 after flying state 2: it keeps state 2
    assert flown == [0, 1, 2, 2, 4, 4, 4, 6]
    ages = [k - s for k, s in enumerate(flown)]
    assert ages == [0, 0, 0, 1, 0, 1, 2, 1]


def test_a_later_command_of_the_same_state_replaces_the_earlier_and_old_ones_are_dropped():
    line: DelayLine[str] = DelayLine(lambda: 1, keep_ticks=1)
    line.push(0, "a")
    line.push(0, "b")
    assert line.pick(1) == "b"
    assert DelayLine(lambda: 0, keep_ticks=1).pick(5) is None
    for k in range(1, 200):
        line.push(k, f"c{k}")
        assert line.pick(k) == ("b" if k == 1 else f"c{k - 1}")
    assert len(line._by_state) <= 4 * (1 + 2)


def test_a_measured_sequence_becomes_the_chain_of_its_transitions():
    seq = [0, 0, 0, 1, 2, 3, 0, 0, 1, 0]  # closed into a loop: the last 0 leads to the first
    model = LatencyModel.from_sequences([seq])
    rows = dict(model.chain)
    # from 0: to 0 four times (three in the run, one by the loop), to 1 twice
    assert dict(rows[0]) == pytest.approx({0: 4 / 6, 1: 2 / 6})
    assert dict(rows[1]) == pytest.approx({0: 0.5, 2: 0.5})
    assert dict(rows[2]) == {3: 1.0} and dict(rows[3]) == {0: 1.0}
    # its stationary distribution is the sequence's own age distribution
    shares = {a: seq.count(a) / len(seq) for a in set(seq)}
    assert dict(zip(model.ages, model.probabilities, strict=True)) == pytest.approx(shares)
    again = parse_latency(model.spec)
    assert again.ages == model.ages
    assert again.probabilities == pytest.approx(model.probabilities, rel=1e-5)
    assert LatencyModel.from_sequences([[2]]).spec == "fixed:2"  # no transition: the marginal


def test_a_chain_keeps_the_runs_of_its_ages_and_is_flown_as_drawn():
    model = parse_latency("markov:0>0=0.9,0>1=0.1,1>2=1,2>0=1")
    draw = model.sampler(seed=1, episode=1)
    ages = [draw() for _ in range(30000)]
    # every 1 is followed by a 2 and every 2 by a 0, as the chain says
    pairs = set(zip(ages, ages[1:], strict=False))
    assert pairs == {(0, 0), (0, 1), (1, 2), (2, 0)}
    # stationary shares by hand: pi1 = 0.1 pi0, pi2 = pi1, pi0 + pi1 + pi2 = 1: pi0 = 1 / 1.2
    counts = np.bincount(ages)
    assert counts / len(ages) == pytest.approx([1 / 1.2, 0.1 / 1.2, 0.1 / 1.2], abs=0.01)
    assert model.probabilities == pytest.approx((1 / 1.2, 0.1 / 1.2, 0.1 / 1.2))
    # an age never grows by more than one tick a step here, so the line flies what was drawn
    draw = model.sampler(seed=1, episode=1)
    seen: list[int] = []

    def recorded() -> int:
        seen.append(draw())
        return seen[-1]

    flown = _fly_with(recorded, 500)
    assert [k - s for k, s in enumerate(flown)][5:] == seen[5:]


def _fly_with(draw, n_steps: int) -> list[int]:
    line: DelayLine[int] = DelayLine(draw, keep_ticks=MAX_AGE_TICKS)
    out = []
    for k in range(n_steps):
        line.push(k, k)
        out.append(line.pick(k))
    return out


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("markov:0>1=1", "age 1 can be reached but has no transitions"),
        ("markov:0>0=1,0>0=2", "named twice"),
        ("markov:0=1", "not FROM>TO=WEIGHT"),
        ("markov:0>0=0,0>1=0,1>0=1", "weights from age 0 sum to 0"),
    ],
)
def test_bad_chains_are_named(spec, match):
    with pytest.raises(ConfigError, match=match):
        parse_latency(spec, "sim.latency_model")
