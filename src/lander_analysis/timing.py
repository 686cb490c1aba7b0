"""The scheduling disturbance of an episode, from its recorded series alone.

- **Command age** of a simulator step: the simulator ticks between the state the applied command
  was computed from and the step it was held over, ``AppliedThrust.tick`` minus the
  ``ThrustCommand.state_tick`` of the command ``AppliedThrust.command_tick``. 0 means the
  command of the state just published was flown (lockstep always gives 0); a step flown with no
  command (stale, ``command_tick`` 0) has no age and is counted apart. Quantiles are those of the
  tick counts themselves (the smallest age whose share of steps reaches the quantile), so a p95
  of 1 says 95 % of the steps flew a command at most one tick old. In milliseconds of simulation
  time they are the ticks times the simulator's tick period.
- **Deadline misses** of the controller: control ticks its timer dropped because it ran more than
  a period late (``ControlTiming.skipped`` of its TIMER reports), on the controller's own clock:
  the wall clock in realtime, simulation time in fast mode (where a tick is dropped only when
  the simulator's clock had to move on without it, see ``lander_sim.fast_clock``).
- **Effective rate**: simulated time per wall time over the flight, the wall time being the
  recorder's receive times of the states; **simulator lateness** (realtime): how far the
  simulation fell behind the wall clock over the flight, wall minus simulated time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lander_core.types import RunMode

NAN = math.nan
#: The quantiles reported, by name.
QUANTILES = {"p50": 50.0, "p95": 95.0}
#: ControlTiming.EVENT_TIMER (the value of the message constant; reading needs no interfaces).
EVENT_TIMER = 0


def command_ages(
    applied_tick: np.ndarray,
    applied_command_tick: np.ndarray,
    command_tick: np.ndarray,
    command_state_tick: np.ndarray,
) -> np.ndarray:
    """Age in ticks of the command applied at each step (float; NaN: no command, or a command
    that was not recorded). ``command_*``: the episode's commands, by controller tick."""
    applied_tick = np.asarray(applied_tick, dtype=np.int64)
    wanted = np.asarray(applied_command_tick, dtype=np.int64)
    ages = np.full(applied_tick.shape, np.nan)
    ticks = np.asarray(command_tick, dtype=np.int64)
    if not ticks.size or not wanted.size:
        return ages
    order = np.argsort(ticks, kind="stable")
    ticks, state_ticks = ticks[order], np.asarray(command_state_tick, dtype=np.int64)[order]
    at = np.clip(np.searchsorted(ticks, wanted), 0, ticks.size - 1)
    found = (wanted > 0) & (ticks[at] == wanted)
    ages[found] = applied_tick[found] - state_ticks[at[found]]
    return ages


@dataclass(frozen=True)
class AgeFigures:
    """The command-age distribution of a set of steps."""

    n_steps: int  # steps with a command
    p50_ticks: float = NAN
    p95_ticks: float = NAN
    max_ticks: float = NAN
    tick_s: float = NAN  # the simulator's tick period, s
    histogram: dict[int, int] = field(default_factory=dict)  # age in ticks -> steps

    def ms(self, ticks: float) -> float:
        return ticks * self.tick_s * 1e3

    @property
    def p50_ms(self) -> float:
        return self.ms(self.p50_ticks)

    @property
    def p95_ms(self) -> float:
        return self.ms(self.p95_ticks)

    @property
    def max_ms(self) -> float:
        return self.ms(self.max_ticks)

    def share(self, at_most_ticks: int) -> float:
        """The share of steps whose command was at most ``at_most_ticks`` old."""
        if not self.n_steps:
            return NAN
        return sum(n for a, n in self.histogram.items() if a <= at_most_ticks) / self.n_steps


def age_figures(ages: np.ndarray, tick_s: float) -> AgeFigures:
    """Quantiles, maximum and histogram of ``ages`` (ticks; NaN entries are left out)."""
    values = np.asarray(ages, dtype=float)
    values = values[np.isfinite(values)]
    if not values.size:
        return AgeFigures(0, tick_s=tick_s)
    ints = np.round(values).astype(np.int64)
    counts = np.bincount(ints - ints.min())
    hist = {int(a) + int(ints.min()): int(n) for a, n in enumerate(counts) if n}
    return AgeFigures(
        n_steps=int(ints.size),
        p50_ticks=float(np.percentile(ints, QUANTILES["p50"], method="inverted_cdf")),
        p95_ticks=float(np.percentile(ints, QUANTILES["p95"], method="inverted_cdf")),
        max_ticks=float(ints.max()),
        tick_s=tick_s,
        histogram=hist,
    )


def merge_histograms(histograms) -> dict[int, int]:
    """The sum of several age histograms (keys may be ints or their strings, as in JSON)."""
    out: dict[int, int] = {}
    for hist in histograms:
        for age, n in (hist or {}).items():
            out[int(age)] = out.get(int(age), 0) + int(n)
    return dict(sorted(out.items()))


def figures_of_histogram(hist: dict[int, int], tick_s: float) -> AgeFigures:
    """:func:`age_figures` of the steps a histogram counts."""
    ages = np.repeat(np.array(list(hist), dtype=float), np.array(list(hist.values()), dtype=int))
    return age_figures(ages, tick_s)


def tick_period_s(tick: np.ndarray, t_s: np.ndarray) -> float:
    """The simulator's tick period from states' (tick, t_s) pairs: the median of t_s per tick
    over consecutive flying states (NaN with fewer than two)."""
    tick, t_s = np.asarray(tick), np.asarray(t_s, dtype=float)
    dk, dt = np.diff(tick), np.diff(t_s)
    good = dk > 0
    if not np.any(good):
        return NAN
    return float(np.median(dt[good] / dk[good]))


def recorded_mode(modes: list[str]) -> RunMode | None:
    """The run mode the controller's timing reports name (None: no reports, or unknown)."""
    named = [m for m in modes if m]
    if not named:
        return None
    values, counts = np.unique(named, return_counts=True)
    try:
        return RunMode(str(values[int(np.argmax(counts))]))
    except ValueError:
        return None


def deadline_misses(
    event: np.ndarray, skipped: np.ndarray, command_tick: np.ndarray, state_tick: np.ndarray,
    last_tick: int | None,
) -> int:  # fmt: skip
    """Control ticks dropped from the first command to the state of ``last_tick`` (None: to the
    end), summed over the TIMER reports."""
    keep = (np.asarray(event) == EVENT_TIMER) & (np.asarray(command_tick) >= 1)
    if last_tick is not None:
        keep &= np.asarray(state_tick) <= last_tick
    return int(np.asarray(skipped, dtype=np.int64)[keep].sum())


def wall_and_sim_span_s(log_time_ns: np.ndarray, t_s: np.ndarray) -> tuple[float, float]:
    """(wall, simulated) time between the first and the last of a run of states, s."""
    if np.asarray(t_s).size < 2:
        return NAN, NAN
    wall = float(log_time_ns[-1] - log_time_ns[0]) * 1e-9
    return wall, float(t_s[-1] - t_s[0])


def recorded_age_sequences(path) -> list[list[int]]:
    """The command age of each step from release to touchdown, one list per episode of a
    recording (steps without a command left out)."""
    from lander_analysis.episode import analyse_episode
    from lander_analysis.recording import read_recording

    recording = read_recording(path)
    out = []
    for number in sorted(recording.episodes):
        ages = analyse_episode(recording.episodes[number]).series.command_age_ticks
        out.append([int(a) for a in ages[np.isfinite(ages)]])
    return out
