"""Injected command age: a reproducible scheduling disturbance for lockstep and fast mode.

A model says how old (in simulator ticks) the command flown over each step is. Spelling (the
``latency_model`` parameter of the simulator, ``--latency`` of the bringup):

- ``none`` or ``""``: no injection (the command the mode delivers is flown);
- ``fixed:N``: every step flies the command computed from the state N ticks before it;
- ``dist:A=P,B=Q,...``: the age of each step is drawn from the ages A, B, ... with weights P,
  Q, ... (normalised to sum to 1), independently, e.g. ``dist:0=0.87,1=0.13``;
- ``markov:A>B=P,...``: the age of each step is drawn given the age of the step before it: from
  age A to age B with weight P (each row normalised), the first from the chain's stationary
  distribution. Real scheduling comes in runs (a late controller makes the age grow by one tick a
  step until a fresh command lands), which independent draws cannot give;
- ``from:RUN.mcap`` is a bringup spelling: the bringup measures the ages of a recording, step by
  step (``lander_analysis.timing``), and passes on the chain of their transitions as
  ``markov:...``, whose stationary distribution is the recording's age distribution.

Draws come from a generator seeded with (seed, episode), so an episode flies the same ages
whenever it is flown again. :class:`DelayLine` keeps the commands received, by the state they
were computed from, and picks the one to fly at step k: the latest computed from a state at or
before k - age. Commands arrive in order, so a step never flies a command older than the one the
step before it flew: a draw that would go back in time flies the previous step's command (a
distribution whose ages jump by more than one tick from step to step therefore flies a little
younger than drawn; the recording, and so the analysis, has the ages actually flown). Before
enough commands exist (the first steps after release) the oldest command of the episode is flown.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

from lander_core.validate import ConfigError

#: The largest age a model may name, ticks (10 s at 60 Hz: far past any episode's timeout logic).
MAX_AGE_TICKS = 600
#: The model spellings.
NONE, FIXED, DIST, MARKOV, FROM = "none", "fixed", "dist", "markov", "from"

#: A Markov chain over ages: (from age, ((to age, probability), ...)), rows summing to 1.
Chain = tuple[tuple[int, tuple[tuple[int, float], ...]], ...]

C = TypeVar("C")


@dataclass(frozen=True)
class LatencyModel:
    """A command-age distribution: ages (ticks) and their probabilities, and optionally the
    Markov chain the ages are drawn by (whose stationary distribution they are)."""

    ages: tuple[int, ...]
    probabilities: tuple[float, ...]
    chain: Chain | None = None

    @property
    def spec(self) -> str:
        """The canonical spelling (``fixed:N``, ``dist:...`` or ``markov:...``), which parses
        back to the same model (to six significant digits)."""
        if self.chain is not None:
            body = ",".join(f"{a}>{b}={p:.6g}" for a, row in self.chain for b, p in row)
            return f"{MARKOV}:{body}"
        if len(self.ages) == 1:
            return f"{FIXED}:{self.ages[0]}"
        body = ",".join(f"{a}={p:.6g}" for a, p in zip(self.ages, self.probabilities, strict=True))
        return f"{DIST}:{body}"

    @property
    def max_age(self) -> int:
        return max(self.ages)

    def mean_ticks(self) -> float:
        return float(np.dot(self.ages, self.probabilities))

    def sampler(self, seed: int, episode: int) -> Callable[[], int]:
        """A draw of one age per call, from a generator seeded with (``seed``, ``episode``)."""
        if self.chain is not None:
            return _chain_sampler(self, np.random.default_rng([int(seed), int(episode)]))
        if len(self.ages) == 1:
            age = self.ages[0]
            return lambda: age
        rng = np.random.default_rng([int(seed), int(episode)])
        ages = np.asarray(self.ages, dtype=np.int64)
        cdf = np.cumsum(self.probabilities)
        cdf[-1] = 1.0
        return lambda: int(
            ages[min(int(np.searchsorted(cdf, rng.random(), side="right")), ages.size - 1)]
        )

    @classmethod
    def from_sequences(cls, sequences) -> LatencyModel:
        """The chain of the transitions between consecutive ages of measured sequences (one per
        episode, each closed into a loop, last to first, so that every age seen leads on; the
        marginal distribution alone when no sequence has two ages)."""
        counts: dict[int, dict[int, int]] = {}
        for seq in sequences:
            ages = [int(a) for a in seq]
            if len(ages) < 2:
                continue
            for a, b in zip(ages, ages[1:] + ages[:1], strict=True):
                counts.setdefault(a, {})
                counts[a][b] = counts[a].get(b, 0) + 1
        if not counts:
            histogram: dict[int, int] = {}
            for seq in sequences:
                for a in seq:
                    histogram[int(a)] = histogram.get(int(a), 0) + 1
            return cls.from_histogram(histogram)
        return _chain_model(
            {a: {b: float(n) for b, n in row.items()} for a, row in counts.items()},
            "latency model",
        )

    @classmethod
    def from_histogram(cls, histogram: dict[int, int]) -> LatencyModel:
        """The distribution of measured ages (age in ticks -> steps)."""
        counts = {int(a): int(n) for a, n in histogram.items() if int(n) > 0}
        if not counts:
            raise ConfigError("latency model: the recording has no step with a command age")
        total = sum(counts.values())
        ages = tuple(sorted(counts))
        return _checked(ages, tuple(counts[a] / total for a in ages), "latency model")


def parse_latency(spec: str, where: str = "latency_model") -> LatencyModel | None:
    """The model a spelling names (None: no injection). ``from:`` is not read here (see module
    docstring). Raises :class:`ConfigError` naming ``where`` for a bad spelling."""
    text = (spec or "").strip()
    if text in ("", NONE):
        return None
    kind, sep, body = text.partition(":")
    if not sep:
        raise ConfigError(f"{where}: expected none, fixed:N or dist:AGE=WEIGHT,..., got {spec!r}")
    if kind == FIXED:
        return _checked((_age(body, where),), (1.0,), where)
    if kind == DIST:
        ages, weights = [], []
        for item in body.split(","):
            age, eq, weight = item.partition("=")
            if not eq:
                raise ConfigError(f"{where}: {item!r} is not AGE=WEIGHT (in {spec!r})")
            ages.append(_age(age, where))
            weights.append(_weight(weight, where))
        if len(set(ages)) != len(ages):
            raise ConfigError(f"{where}: an age is named twice in {spec!r}")
        total = sum(weights)
        if total <= 0.0:
            raise ConfigError(f"{where}: the weights of {spec!r} sum to 0")
        order = sorted(range(len(ages)), key=ages.__getitem__)
        return _checked(
            tuple(ages[i] for i in order), tuple(weights[i] / total for i in order), where
        )
    if kind == MARKOV:
        rows: dict[int, dict[int, float]] = {}
        for item in body.split(","):
            pair, eq, weight = item.partition("=")
            a, gt, b = pair.partition(">")
            if not (eq and gt):
                raise ConfigError(f"{where}: {item!r} is not FROM>TO=WEIGHT (in {spec!r})")
            a_age, b_age = _age(a, where), _age(b, where)
            row = rows.setdefault(a_age, {})
            if b_age in row:
                raise ConfigError(f"{where}: {a_age}>{b_age} is named twice in {spec!r}")
            row[b_age] = _weight(weight, where)
        return _chain_model(rows, where)
    if kind == FROM:
        raise ConfigError(
            f"{where}: from:{body} names a recording; the bringup turns it into dist:... "
            "(run_all.py, campaign.py, lander_bringup.offline --latency)"
        )
    raise ConfigError(
        f"{where}: unknown model {kind!r} (none, fixed, dist, markov or from), in {spec!r}"
    )


def _age(text: str, where: str) -> int:
    try:
        value = int(text.strip())
    except ValueError:
        raise ConfigError(f"{where}: age {text!r} is not a whole number of ticks") from None
    if not 0 <= value <= MAX_AGE_TICKS:
        raise ConfigError(f"{where}: age {value} must be in [0, {MAX_AGE_TICKS}] ticks")
    return value


def _weight(text: str, where: str) -> float:
    try:
        value = float(text.strip())
    except ValueError:
        raise ConfigError(f"{where}: weight {text!r} is not a number") from None
    if not math.isfinite(value) or value < 0.0:
        raise ConfigError(f"{where}: weight {text!r} must be finite and >= 0")
    return value


def _checked(ages: tuple[int, ...], probs: tuple[float, ...], where: str) -> LatencyModel:
    kept = [(a, p) for a, p in zip(ages, probs, strict=True) if p > 0.0]
    if not kept:
        raise ConfigError(f"{where}: no age has a positive weight")
    return LatencyModel(tuple(a for a, _ in kept), tuple(p for _, p in kept))


def _chain_model(rows: dict[int, dict[int, float]], where: str) -> LatencyModel:
    """A chain from weighted transitions (rows normalised); every age a row leads to must have
    a row of its own, so a draw can always go on."""
    chain = []
    for a in sorted(rows):
        total = sum(rows[a].values())
        if total <= 0.0:
            raise ConfigError(f"{where}: the weights from age {a} sum to 0")
        row = tuple((b, w / total) for b, w in sorted(rows[a].items()) if w > 0.0)
        chain.append((a, row))
    leads_to = {b for _a, row in chain for b, _p in row}
    missing = sorted(leads_to - set(rows))
    if missing:
        raise ConfigError(
            f"{where}: age {missing[0]} can be reached but has no transitions of its own"
        )
    ages = tuple(a for a, _row in chain)
    index = {a: i for i, a in enumerate(ages)}
    matrix = np.zeros((len(ages), len(ages)))
    for a, row in chain:
        for b, p in row:
            matrix[index[a], index[b]] = p
    # the stationary distribution: the left eigenvector of eigenvalue 1 (power iteration on the
    # chain made aperiodic, which does not move it)
    lazy = 0.5 * (matrix + np.eye(len(ages)))
    pi = np.full(len(ages), 1.0 / len(ages))
    for _ in range(10000):
        nxt = pi @ lazy
        if np.abs(nxt - pi).max() < 1e-13:
            break
        pi = nxt
    pi = pi / pi.sum()
    kept = [(a, float(p)) for a, p in zip(ages, pi, strict=True) if p > 1e-12]
    return LatencyModel(tuple(a for a, _ in kept), tuple(p for _, p in kept), chain=tuple(chain))


def _chain_sampler(model: LatencyModel, rng: np.random.Generator) -> Callable[[], int]:
    rows = {
        a: (np.array([b for b, _ in row]), np.cumsum([p for _, p in row])) for a, row in model.chain
    }
    first_ages = np.asarray(model.ages)
    first_cdf = np.cumsum(model.probabilities)
    previous: list[int] = []

    def pick(values: np.ndarray, cdf: np.ndarray) -> int:
        i = int(np.searchsorted(cdf, rng.random() * cdf[-1], side="right"))
        return int(values[min(i, values.size - 1)])

    def draw() -> int:
        age = pick(first_ages, first_cdf) if not previous else pick(*rows[previous[0]])
        previous[:] = [age]
        return age

    return draw


class DelayLine(Generic[C]):
    """The commands of one episode by the state tick they were computed from; which to fly."""

    def __init__(self, draw: Callable[[], int], keep_ticks: int) -> None:
        self._draw = draw
        self._keep = int(keep_ticks) + 2
        self._by_state: dict[int, C] = {}
        self._flown_state: int | None = None

    def push(self, state_tick: int, command: C) -> None:
        """A command received; a later one computed from the same state replaces it."""
        self._by_state[int(state_tick)] = command
        if len(self._by_state) > 4 * self._keep:
            newest = max(self._by_state)
            for tick in [t for t in self._by_state if t < newest - self._keep]:
                if tick != self._flown_state:
                    del self._by_state[tick]

    def pick(self, step_tick: int) -> C | None:
        """The command to fly over the step from ``step_tick`` (None: none received yet)."""
        if not self._by_state:
            return None
        wanted = int(step_tick) - self._draw()
        older = [t for t in self._by_state if t <= wanted]
        chosen = max(older) if older else min(self._by_state)
        if self._flown_state is not None and chosen < self._flown_state:
            chosen = self._flown_state  # never back in time: commands arrive in order
        self._flown_state = chosen
        return self._by_state[chosen]
