"""The release envelope: a documented distribution of scenarios, drawn reproducibly.

An envelope file (``config/envelopes/*.yaml``, or a path) says what every draw shares (``base``:
target, limits, episode judge; the keys of a scenario file) and how each draw varies:

- ``release``: the release point, at a horizontal distance from the target uniform over the area
  of the disc ``horizontal_divert_m`` (so d = sqrt(u (d_max^2 - d_min^2) + d_min^2)), in a uniform
  direction, at a world height uniform in ``altitude_m``;
- ``velocity``: a ``fraction`` of the draws are released moving: a horizontal speed uniform in
  ``horizontal_speed_m_s`` in a uniform direction and a vertical speed uniform in
  ``vertical_speed_m_s``; the others at rest (the paper's release);
- ``wind``: one of the ``shipped`` wind files, equally likely, or (a ``drawn_fraction`` of the
  draws) a drawn wind: a reference speed uniform in ``drawn.speed_m_s`` in a uniform horizontal
  direction, either Table 1 #3's log profile with its troposphere density (``log_fraction``) or
  a constant wind at sea-level density (Table 1 #2's form);
- ``plant``: a ``fraction`` of the draws fly a simulated vehicle that differs from the profile
  guidance and control believe, by factors uniform in ``dry_mass_scale`` and ``thrust_scale``
  (a scenario's ``plant`` section, :class:`lander_core.scenario.PlantError`);
- ``latency``: a ``fraction`` of the draws fly with an injected command age, one of ``models``
  (passed as ``--latency MODEL`` to the engine that flies the draw). Every draw also has a
  latency seed of its own (``--latency-seed``, from the same stream), so the ages injected into
  two draws are independent whichever model they fly.

``extends: NAME`` starts from another envelope file and overrides what this one gives (mappings
merged key by key).

Reproducibility: draw ``index`` of seed ``seed`` uses one numpy Generator per feature, seeded
from ``(seed, index, feature)``, so a draw depends on nothing else: not on the number of draws,
not on the order they are made or flown, not on which other features are switched on.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lander_core import files
from lander_core.scenario import PlantError, Scenario, load_wind, scenario_from_dict
from lander_core.validate import ConfigError, number, reject_unknown, section, text

#: The envelope flown when none is named.
DEFAULT_ENVELOPE = "envelope"
#: The random stream of each feature of a draw (the third entry of its seed).
STREAMS = {"release": 0, "velocity": 1, "wind": 2, "plant": 3, "latency": 4}
#: Latency seeds are drawn in [0, LATENCY_SEEDS).
LATENCY_SEEDS = 2**31
#: Table 1 #3's log profile and troposphere density, the form of a drawn log wind.
LOG_WIND_TEMPLATE = "wind3"
#: Table 1 #2's constant wind at sea-level density, the form of a drawn constant wind.
CONSTANT_WIND_TEMPLATE = "wind2"

_TOP_KEYS = {
    "name", "description", "extends", "base", "release", "velocity", "wind", "plant", "latency",
}  # fmt: skip
_BASE_KEYS = {"profile", "target", "constraints", "discretisation", "time_of_flight_s", "episode"}


@dataclass(frozen=True)
class Span:
    """A closed interval [low, high] a value is drawn uniformly from."""

    low: float
    high: float

    def draw(self, rng: np.random.Generator) -> float:
        return float(self.low + (self.high - self.low) * rng.random())

    def as_list(self) -> list[float]:
        return [self.low, self.high]


@dataclass(frozen=True)
class Envelope:
    name: str
    description: str
    base: dict[str, Any]  # scenario keys every draw shares
    divert_m: Span
    altitude_m: Span
    moving_fraction: float
    horizontal_speed_m_s: Span
    vertical_speed_m_s: Span
    shipped_winds: tuple[str, ...]
    drawn_wind_fraction: float
    drawn_wind_speed_m_s: Span
    drawn_log_fraction: float
    plant_fraction: float
    dry_mass_scale: Span
    thrust_scale: Span
    latency_fraction: float
    latency_models: tuple[str, ...]
    source: str = ""

    @property
    def target_pos_m(self) -> np.ndarray:
        return np.asarray(self.base["target"]["position_m"], dtype=float)


@dataclass(frozen=True)
class Draw:
    """One scenario of an envelope: what was drawn, and the scenario file it makes."""

    seed: int
    index: int
    envelope: str
    release_pos_m: tuple[float, float, float]
    release_vel_m_s: tuple[float, float, float]
    divert_m: float  # horizontal distance from the target
    wind: dict[str, Any]  # an inline wind mapping (scenario key ``wind``)
    wind_label: str  # the shipped wind's name, or "drawn-constant" / "drawn-log"
    plant: PlantError
    latency: str | None  # --latency model, or None
    latency_seed: int = 0  # --latency-seed of this draw's injected ages (with episode 1)

    @property
    def name(self) -> str:
        return draw_name(self.seed, self.index)

    def scenario_mapping(self, base: dict[str, Any]) -> dict[str, Any]:
        """The scenario file's content (``base`` gives the shared keys)."""
        data: dict[str, Any] = {
            "name": self.name,
            "description": (
                f"{self.envelope} draw {self.index} of seed {self.seed}: divert "
                f"{self.divert_m:.1f} m, release height {self.release_pos_m[2]:.1f} m, wind "
                f"{self.wind_label}" + ("" if self.plant.nominal else ", plant error")
            ),
        }
        data.update(_plain(base))
        data["wind"] = _plain(self.wind)
        data["initial"] = {
            "position_m": list(self.release_pos_m),
            "velocity_m_s": list(self.release_vel_m_s),
        }
        if not self.plant.nominal:
            data["plant"] = self.plant.as_dict()
        return data

    def summary(self) -> dict[str, Any]:
        """The drawn values, JSON-ready (for the report and the map of release points)."""
        return {
            "seed": self.seed,
            "index": self.index,
            "release_pos_m": list(self.release_pos_m),
            "release_vel_m_s": list(self.release_vel_m_s),
            "divert_m": self.divert_m,
            "wind": self.wind_label,
            "dry_mass_scale": self.plant.dry_mass_scale,
            "thrust_scale": self.plant.thrust_scale,
            "latency": self.latency,
            "latency_seed": self.latency_seed,
        }


def draw_name(seed: int, index: int) -> str:
    return f"envelope-s{seed}-{index:05d}"


def rng_for(seed: int, index: int, feature: str) -> np.random.Generator:
    """The random stream of one feature of draw ``index`` of ``seed``."""
    if seed < 0 or index < 0:
        raise ValueError(f"seed and index must be >= 0, got seed {seed}, index {index}")
    return np.random.default_rng(np.random.SeedSequence([seed, index, STREAMS[feature]]))


def draw(envelope: Envelope, seed: int, index: int) -> Draw:
    """Draw ``index`` of ``seed`` (see the module docstring for the distribution)."""
    rng = rng_for(seed, index, "release")
    d2_lo, d2_hi = envelope.divert_m.low**2, envelope.divert_m.high**2
    divert = math.sqrt(d2_lo + (d2_hi - d2_lo) * rng.random())
    azimuth = 2.0 * math.pi * rng.random()
    height = envelope.altitude_m.draw(rng)
    target = envelope.target_pos_m
    release = (
        float(target[0] + divert * math.cos(azimuth)),
        float(target[1] + divert * math.sin(azimuth)),
        float(height),
    )

    rng = rng_for(seed, index, "velocity")
    velocity = (0.0, 0.0, 0.0)
    if rng.random() < envelope.moving_fraction:
        speed = envelope.horizontal_speed_m_s.draw(rng)
        heading = 2.0 * math.pi * rng.random()
        vertical = envelope.vertical_speed_m_s.draw(rng)
        velocity = (speed * math.cos(heading), speed * math.sin(heading), vertical)

    wind, label = _draw_wind(envelope, rng_for(seed, index, "wind"))

    rng = rng_for(seed, index, "plant")
    plant = PlantError()
    if rng.random() < envelope.plant_fraction:
        plant = PlantError(
            dry_mass_scale=envelope.dry_mass_scale.draw(rng),
            thrust_scale=envelope.thrust_scale.draw(rng),
        )

    rng = rng_for(seed, index, "latency")
    latency = None
    if envelope.latency_models and rng.random() < envelope.latency_fraction:
        latency = envelope.latency_models[int(rng.integers(len(envelope.latency_models)))]
    latency_seed = int(rng.integers(LATENCY_SEEDS))  # drawn last: the model stays as it was

    return Draw(
        seed=seed,
        index=index,
        envelope=envelope.name,
        release_pos_m=release,
        release_vel_m_s=tuple(float(v) for v in velocity),
        divert_m=float(divert),
        wind=wind,
        wind_label=label,
        plant=plant,
        latency=latency,
        latency_seed=latency_seed,
    )


def _draw_wind(envelope: Envelope, rng: np.random.Generator) -> tuple[dict[str, Any], str]:
    if rng.random() >= envelope.drawn_wind_fraction:
        name = envelope.shipped_winds[int(rng.integers(len(envelope.shipped_winds)))]
        return _wind_file(name), name
    speed = envelope.drawn_wind_speed_m_s.draw(rng)
    heading = 2.0 * math.pi * rng.random()
    log = rng.random() < envelope.drawn_log_fraction
    wind = _wind_file(LOG_WIND_TEMPLATE if log else CONSTANT_WIND_TEMPLATE)
    label = "drawn-log" if log else "drawn-constant"
    wind["name"] = label
    wind["description"] = (
        f"drawn: {'log profile' if log else 'constant'}, {speed:.2f} m/s towards "
        f"{math.degrees(heading):.0f} deg"
    )
    wind["velocity"]["vector_m_s"] = [speed * math.cos(heading), speed * math.sin(heading), 0.0]
    return wind, label


def _wind_file(name: str) -> dict[str, Any]:
    """A shipped wind file's content, as an inline mapping (validated by the one parser)."""
    path = files.resolve(name, "winds")
    data = files.load_yaml(path)
    load_wind(path)  # validate
    return _plain(data)


def scenario_of(envelope: Envelope, d: Draw) -> Scenario:
    """The validated scenario of a draw (what its YAML file reads back as)."""
    return scenario_from_dict(d.scenario_mapping(envelope.base), source=f"{d.name}.yaml")


def scenario_yaml(
    envelope: Envelope, d: Draw, *, latency: str | None = None, gnc: str | None = None
) -> str:
    """The scenario file of a draw: ``run_all.py --scenario FILE`` flies it again (with the
    ``--gnc`` of its commands and the ``--latency`` the header names: the draw's own model, else
    ``latency``)."""
    scenario_of(envelope, d)  # a draw that does not parse is a bug here, not a finding
    choice = f" --gnc {gnc}" if gnc else ""
    header = (
        f"# Draw {d.index} of seed {d.seed} from envelope {envelope.name!r}. Fly it again:\n"
        f"#   python bringup/run_all.py --scenario {d.name}.yaml --mode lockstep{choice}\n"
        f"#   python -m lander_bringup.offline --scenario {d.name}.yaml{choice}\n"
    )
    model = d.latency or latency
    if model:
        header += f"# (this draw is flown with --latency {model} --latency-seed {d.latency_seed})\n"
    body = yaml.safe_dump(
        d.scenario_mapping(envelope.base), sort_keys=False, width=100, default_flow_style=None
    )
    return header + body


# --- the envelope file -------------------------------------------------------------------------


def load_envelope(name_or_path: str | os.PathLike[str]) -> Envelope:
    """Read and validate an envelope file by shipped name or path."""
    path = files.resolve(name_or_path, "envelopes")
    data = _resolve_extends(files.load_yaml(path), path, seen=(path.resolve(),))
    return envelope_from_dict(data, source=str(path))


def _resolve_extends(data: dict[str, Any], path: Path, *, seen: tuple[Path, ...]) -> dict:
    parent = data.get("extends")
    if parent is None:
        return data
    if not isinstance(parent, str):
        raise ConfigError(f"envelope {path.stem!r}.extends: must be an envelope name or path")
    parent_path = files.resolve(_relative(parent, path.parent), "envelopes")
    if parent_path.resolve() in seen:
        raise ConfigError(f"envelope {path.stem!r}.extends: {parent!r} extends itself")
    base = _resolve_extends(
        files.load_yaml(parent_path), parent_path, seen=(*seen, parent_path.resolve())
    )
    merged = _merge(base, {k: v for k, v in data.items() if k != "extends"})
    merged.pop("extends", None)
    return merged


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def envelope_from_dict(data: dict[str, Any], *, source: str = "") -> Envelope:
    name = data.get("name", Path(source).stem if source else "?")
    w = f"envelope {name!r}"
    reject_unknown(data, _TOP_KEYS, w)
    base = dict(section(data, "base", w))
    reject_unknown(base, _BASE_KEYS, f"{w}.base")
    rel = section(data, "release", w)
    reject_unknown(rel, {"horizontal_divert_m", "altitude_m"}, f"{w}.release")
    vel = section(data, "velocity", w)
    reject_unknown(vel, {"fraction", "horizontal_speed_m_s", "vertical_speed_m_s"}, f"{w}.velocity")
    wind = section(data, "wind", w)
    reject_unknown(wind, {"shipped", "drawn_fraction", "drawn"}, f"{w}.wind")
    drawn = section(wind, "drawn", f"{w}.wind")
    reject_unknown(drawn, {"speed_m_s", "log_fraction"}, f"{w}.wind.drawn")
    plant = section(data, "plant", w)
    reject_unknown(plant, {"fraction", "dry_mass_scale", "thrust_scale"}, f"{w}.plant")
    lat = section(data, "latency", w)
    reject_unknown(lat, {"fraction", "models"}, f"{w}.latency")

    shipped = wind.get("shipped")
    if not isinstance(shipped, list) or not shipped or not all(isinstance(s, str) for s in shipped):
        raise ConfigError(f"{w}.wind.shipped: must be a non-empty list of wind names")
    for item in shipped:
        load_wind(item)  # an unknown wind fails here, naming it
    models = lat.get("models") or []
    if not isinstance(models, list) or not all(isinstance(m, str) and m for m in models):
        raise ConfigError(f"{w}.latency.models: must be a list of --latency models")
    envelope = Envelope(
        name=text(data, "name", w, default=name),
        description=text(data, "description", w, default=""),
        base=_plain(base),
        divert_m=_span(rel, "horizontal_divert_m", f"{w}.release", min_value=0.0),
        altitude_m=_span(rel, "altitude_m", f"{w}.release"),
        moving_fraction=_fraction(vel, f"{w}.velocity"),
        horizontal_speed_m_s=_span(vel, "horizontal_speed_m_s", f"{w}.velocity", min_value=0.0),
        vertical_speed_m_s=_span(vel, "vertical_speed_m_s", f"{w}.velocity"),
        shipped_winds=tuple(shipped),
        drawn_wind_fraction=_fraction(wind, f"{w}.wind", key="drawn_fraction"),
        drawn_wind_speed_m_s=_span(drawn, "speed_m_s", f"{w}.wind.drawn", min_value=0.0),
        drawn_log_fraction=_fraction(drawn, f"{w}.wind.drawn", key="log_fraction"),
        plant_fraction=_fraction(plant, f"{w}.plant"),
        dry_mass_scale=_span(plant, "dry_mass_scale", f"{w}.plant", min_value=0.5, max_value=2.0),
        thrust_scale=_span(plant, "thrust_scale", f"{w}.plant", min_value=0.5, max_value=2.0),
        latency_fraction=_fraction(lat, f"{w}.latency"),
        latency_models=tuple(models),
        source=source,
    )
    if envelope.latency_fraction > 0.0 and not envelope.latency_models:
        raise ConfigError(f"{w}.latency.models: fraction > 0 needs at least one model")
    _check_base(envelope, w)
    return envelope


def _check_base(envelope: Envelope, w: str) -> None:
    """The extreme corners of the release box must make valid scenarios (bounds, keys)."""
    for divert in (envelope.divert_m.low, envelope.divert_m.high):
        for height in (envelope.altitude_m.low, envelope.altitude_m.high):
            for azimuth in (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi):
                t = envelope.target_pos_m
                pos = [t[0] + divert * math.cos(azimuth), t[1] + divert * math.sin(azimuth), height]
                data = dict(envelope.base)
                data.update(name="corner", wind="wind1", initial={"position_m": pos})
                try:
                    scenario_from_dict(data)
                except ConfigError as exc:
                    raise ConfigError(f"{w}: a release point of the envelope fails: {exc}") from exc


def _span(
    data: dict[str, Any],
    key: str,
    where: str,
    *,
    min_value: float | None = None,
    max_value: float | None = None,
) -> Span:
    value = data.get(key)
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(f"{where}.{key}: expected [low, high], got {value!r}")
    pair = {"low": value[0], "high": value[1]}
    low = number(pair, "low", f"{where}.{key}", min_value=min_value, max_value=max_value)
    high = number(pair, "high", f"{where}.{key}", min_value=min_value, max_value=max_value)
    if high < low:
        raise ConfigError(f"{where}.{key}: low {low:g} is above high {high:g}")
    return Span(low, high)


def _fraction(data: dict[str, Any], where: str, *, key: str = "fraction") -> float:
    return number(data, key, where, min_value=0.0, max_value=1.0)


def _plain(value: Any) -> Any:
    """A copy made only of dicts, lists, floats, ints, strings, bools and None (YAML-safe)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (np.floating, float)):
        return float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    return value


def _relative(value: str, folder: Path) -> str:
    if value.endswith((".yaml", ".yml")) and not Path(value).is_absolute():
        return str(folder / value)
    return value
