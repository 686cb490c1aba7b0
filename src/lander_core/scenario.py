"""Wind profiles (paper Table 1) and scenarios (one input set of the paper's Table 2, or a user's).

This module is the one parser of scenario files (``config/scenarios/*.yaml``) and guidance problem
files (``config/problems/*.yaml``): a problem file is a scenario that gives its own guidance
``vehicle`` (and usually ``gravity_m_s2``) instead of naming a vehicle ``profile``, and leaves the
simulator's sections to their defaults. Every section is read into a frozen dataclass and every
key is checked, so a typo is an error naming it::

    name, description
    profile: gfoldlander           # or an inline guidance vehicle (a problem file):
    vehicle: {dry_mass_kg, wet_mass_kg, thrust_min_n, thrust_max_n, alpha_kg_per_n_s}
    gravity_m_s2: [0, 0, -9.81]    # optional: the profile's, else the paper's
    wind: wind1                    # a name, a path or an inline mapping (default wind1)
    initial: {position_m, velocity_m_s}
    target: {position_m, velocity_m_s}
    constraints: {max_propellant_fraction: 0.7, ...}  # the fields of problem.PathConstraints
    discretisation: {nodes_per_second: 15}      # or {n_nodes: 200}
    time_of_flight_s: null                      # a number fixes t_f and skips the search;
                                                # "paper": the paper section's t_f_guidance_s
    terminal_descent: {gate_height_m, speed_m_s}  # optional: end straight down (problem.py)
    episode: {timeout_s, settle_window_s, settle_speed_m_s, max_tilt_deg, bounds_m: {min, max},
              max_touchdown_speed_m_s,             # optional: a faster touchdown fails
              fly_min_landing_error: false}        # true: fly a plan that misses the target
    paper: {t_f_guidance_s, ...}                # the published figures of the input set
    plant: {dry_mass_scale: 1.0, thrust_scale: 1.0}  # the simulated vehicle vs the profile

:meth:`Scenario.guidance_problem` turns a scenario and a vehicle profile into the guidance
problem, filling what the file leaves out by the rule of :mod:`lander_core.problem`.
"""

from __future__ import annotations

import enum
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from lander_core import files
from lander_core.problem import (
    Discretisation,
    GuidanceProblem,
    PathConstraints,
    TerminalDescent,
    Vehicle,
    build_problem,
    time_of_flight_errors,
)
from lander_core.profile import DEFAULT_PROFILE, VehicleProfile, gravity_error
from lander_core.validate import (
    ConfigError,
    integer,
    number,
    reject_unknown,
    section,
    shown,
    text,
    vector,
)

#: The scenario flown when none is named (the paper's hardest input set: wind #3, far start).
DEFAULT_SCENARIO = "table2-6"


class TimeOfFlight(enum.Enum):
    """Which time of flight a run's guidance flies (``time_of_flight`` of the run)."""

    SCENARIO = "scenario"  # what the scenario file says (a number, "paper" or null)
    SEARCHED = "searched"  # the fuel-optimal t_f found by the search
    PAPER = "paper"  # the paper's, from the scenario's paper.t_f_guidance_s

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(m.value for m in cls)


#: ``time_of_flight_s`` naming the paper's time of flight.
PAPER_TIME_OF_FLIGHT = "paper"


class WindModel(enum.Enum):
    CONSTANT = "constant"  # v = vector_m_s
    LOG = "log"  # v = vector_m_s * ln((z + z_offset_m) / z_ref_m)  (Table 1, #3)


class DensityModel(enum.Enum):
    CONSTANT = "constant"
    TROPOSPHERE = "troposphere"  # rho = rho_0 (1 - lapse z / t0) ** exponent  (Table 1, #3)


#: Longest episode timeout a scenario may set, s of simulation time (the simulator keeps flying
#: an episode until it ends or times out).
MAX_EPISODE_TIMEOUT_S = 3600.0

#: Below this value of (z + z_offset) / z_ref the log profile is evaluated at it instead, so a
#: body below the profile's origin (z < -z_offset) gets a finite wind.
LOG_ARGUMENT_FLOOR = 1e-3


@dataclass(frozen=True)
class WindProfile:
    name: str
    description: str
    model: WindModel
    vector_m_s: np.ndarray
    z_offset_m: float
    z_ref_m: float
    density_model: DensityModel
    density_kg_m3: float  # sea-level (constant model: everywhere)
    lapse_k_per_m: float
    t0_k: float
    exponent: float

    def velocity_m_s(self, pos_world_m: np.ndarray) -> np.ndarray:
        """Wind velocity at each point of an (..., 3) array, world frame."""
        pos = np.asarray(pos_world_m, dtype=float)
        return self.speed_factor(pos[..., 2])[..., None] * self.vector_m_s

    def density_at(self, pos_world_m: np.ndarray) -> np.ndarray:
        """Air density at each point of an (..., 3) array."""
        return self.density_at_height(np.asarray(pos_world_m, dtype=float)[..., 2])

    def speed_factor(self, z_m: np.ndarray) -> np.ndarray:
        """The wind at heights ``z_m`` is ``speed_factor(z) * vector_m_s`` (both models)."""
        z = np.asarray(z_m, dtype=float)
        if self.model is WindModel.CONSTANT:
            return np.ones(z.shape)
        return np.log(np.maximum((z + self.z_offset_m) / self.z_ref_m, LOG_ARGUMENT_FLOOR))

    def density_at_height(self, z_m: np.ndarray) -> np.ndarray:
        """Air density at heights ``z_m``."""
        z = np.asarray(z_m, dtype=float)
        if self.density_model is DensityModel.CONSTANT:
            return np.full(z.shape, self.density_kg_m3)
        base = np.maximum(1.0 - self.lapse_k_per_m * z / self.t0_k, 0.0)
        return self.density_kg_m3 * base**self.exponent


@dataclass(frozen=True)
class EpisodeLimits:
    timeout_s: float  # give up after this much simulation time
    settle_window_s: float  # after first touchdown, time allowed to come to rest
    settle_speed_m_s: float  # "at rest" (paper: 1e-2 m/s)
    max_tilt_deg: float  # landed only if the body axis is within this of vertical
    bounds_min_m: np.ndarray  # leaving this box fails the episode
    bounds_max_m: np.ndarray
    #: a first foot contact faster than this fails the episode (HARD_LANDING); None: no limit
    max_touchdown_speed_m_s: float | None = None
    #: fly a minimum-landing-error plan (the target out of reach) instead of ending NOT_FLOWN
    fly_min_landing_error: bool = False


@dataclass(frozen=True)
class PaperFigures:
    """The published figures of one input set (the paper's Table 2); ``None`` where not given."""

    t_f_guidance_s: float | None = None
    t_f_measured_s: float | None = None
    rmse_position_m: float | None = None
    rmse_velocity_m_s: float | None = None
    rmse_attitude: float | None = None
    rmse_mass_kg: float | None = None
    rmse_mass_rate_kg_s: float | None = None
    pr_sched_attitude: float | None = None  # Pr(T, abs(q err))
    pr_sched_mass_rate: float | None = None  # Pr(T, m_dot ratio)
    pr_q_attitude: float | None = None  # Pr(abs(Q), abs(q err))
    pr_q_mass_rate: float | None = None  # Pr(abs(Q), m_dot ratio)
    pr_q_sched: float | None = None  # Pr(abs(Q), T)

    def as_dict(self) -> dict[str, float]:
        """The figures given, by key (the keys of the file's ``paper`` section)."""
        return {
            f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) is not None
        }


#: Bounds of the plant-error scales (a factor outside them is a typo, not an error model).
PLANT_SCALE_RANGE = (0.5, 2.0)


@dataclass(frozen=True)
class PlantError:
    """How the simulated vehicle differs from the profile that guidance and control believe.

    The guidance plans and the controller computes with the profile; only the plant (the
    simulator) flies the vehicle these factors describe:

    - ``dry_mass_scale``: the plant's dry mass is the profile's times this (legs unchanged, the
      difference is in the body);
    - ``thrust_scale``: each thruster delivers this times the thrust it was set to (after the
      profile's clip rule) and burns propellant for what it delivers (alpha per newton-second of
      delivered thrust): a throttle calibration error.
    """

    dry_mass_scale: float = 1.0
    thrust_scale: float = 1.0

    @property
    def nominal(self) -> bool:
        return self.dry_mass_scale == 1.0 and self.thrust_scale == 1.0

    def plant_profile(self, profile: VehicleProfile) -> VehicleProfile:
        """The profile of the vehicle the plant simulates (``profile`` itself when nominal)."""
        if self.dry_mass_scale == 1.0:
            return profile
        body = replace(profile.body, dry_mass_kg=profile.body.dry_mass_kg * self.dry_mass_scale)
        return replace(profile, body=body)

    def as_dict(self) -> dict[str, float]:
        return {"dry_mass_scale": self.dry_mass_scale, "thrust_scale": self.thrust_scale}


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    profile: str | None  # profile name or path; None: the caller chooses (or ``vehicle`` below)
    vehicle: Vehicle | None  # a problem file's own guidance vehicle (then ``profile`` is None)
    gravity_m_s2: np.ndarray | None  # None: the profile's
    wind: WindProfile
    initial_pos_m: np.ndarray
    initial_vel_m_s: np.ndarray
    target_pos_m: np.ndarray
    target_vel_m_s: np.ndarray
    constraints: PathConstraints  # max_propellant_fraction None: the profile's
    discretisation: Discretisation
    time_of_flight_s: float | None  # None: searched
    episode: EpisodeLimits
    paper: PaperFigures
    source: str = ""  # the file it was read from
    terminal_descent: TerminalDescent | None = None  # None: the plan ends at the target
    plant: PlantError = field(default_factory=PlantError)  # the simulated vehicle's deviations

    def profile_name(self, override: str | None = None, *, default: str = DEFAULT_PROFILE) -> str:
        """The vehicle profile to fly: ``override``, else the file's, else ``default``.

        A problem file's inline vehicle holds only what the guidance needs, so it cannot be
        flown: asking for its profile raises :class:`ConfigError`.
        """
        if self.vehicle is not None:
            raise ConfigError(
                f"scenario {shown(self.name)}.vehicle: an inline guidance vehicle can be planned "
                "for but not flown; name a vehicle profile instead"
            )
        return override or self.profile or default

    def with_time_of_flight(self, choice: TimeOfFlight | str) -> Scenario:
        """This scenario flying the time of flight ``choice`` names (:class:`TimeOfFlight`)."""
        try:
            choice = TimeOfFlight(choice)
        except ValueError:
            raise ConfigError(
                f"time_of_flight: must be one of {', '.join(TimeOfFlight.names())}, got {choice!r}"
            ) from None
        if choice is TimeOfFlight.SEARCHED:
            return replace(self, time_of_flight_s=None)
        if choice is TimeOfFlight.PAPER:
            t_f_s = _paper_time_of_flight(self.paper, f"scenario {self.name!r}")
            return replace(self, time_of_flight_s=t_f_s)
        return self

    def guidance_problem(
        self,
        profile: VehicleProfile | None,
        *,
        initial_pos_m: np.ndarray | None = None,
        initial_vel_m_s: np.ndarray | None = None,
    ) -> GuidanceProblem:
        """The guidance problem of this scenario flown by ``profile`` (None: the file's own
        vehicle), from ``initial_*`` when given (the vehicle's state at release), else from the
        file's ``initial``. The problem is not validated: call ``check()`` or plan it."""
        pos = self.initial_pos_m if initial_pos_m is None else initial_pos_m
        vel = self.initial_vel_m_s if initial_vel_m_s is None else initial_vel_m_s
        try:
            return build_problem(
                vehicle=self.vehicle,
                profile=profile,
                gravity_m_s2=self.gravity_m_s2,
                initial_pos_m=pos,
                initial_vel_m_s=vel,
                target_pos_m=self.target_pos_m,
                target_vel_m_s=self.target_vel_m_s,
                constraints=self.constraints,
                discretisation=self.discretisation,
                time_of_flight_s=self.time_of_flight_s,
                name=self.name,
                terminal_descent=self.terminal_descent,
            )
        except ConfigError as exc:
            raise ConfigError(f"scenario {shown(self.name)}.{exc}") from exc


def load_wind(name_or_path: str | os.PathLike[str]) -> WindProfile:
    path = files.resolve(name_or_path, "winds")
    return wind_from_dict(files.load_yaml(path), where=f"wind {shown(Path(path).stem)}")


_WIND_KEYS = {"name", "description", "velocity", "density"}


def wind_from_dict(data: dict[str, Any], *, where: str = "wind") -> WindProfile:
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping, got {shown(data)}")
    reject_unknown(data, _WIND_KEYS, where)
    v = section(data, "velocity", where)
    wv = f"{where}.velocity"
    reject_unknown(v, {"model", "vector_m_s", "z_offset_m", "z_ref_m"}, wv)
    try:
        model = WindModel(text(v, "model", wv))
    except ValueError as exc:
        raise ConfigError(
            f"{wv}.model: must be one of {[m.value for m in WindModel]}, "
            f"got {shown(v.get('model'))}"
        ) from exc
    d = section(data, "density", where)
    wd = f"{where}.density"
    reject_unknown(d, {"model", "value_kg_m3", "lapse_k_per_m", "t0_k", "exponent"}, wd)
    try:
        dmodel = DensityModel(text(d, "model", wd))
    except ValueError as exc:
        raise ConfigError(
            f"{wd}.model: must be one of {[m.value for m in DensityModel]}, "
            f"got {shown(d.get('model'))}"
        ) from exc
    troposphere = dmodel is DensityModel.TROPOSPHERE
    return WindProfile(
        name=text(data, "name", where, default=where),
        description=text(data, "description", where, default=""),
        model=model,
        vector_m_s=vector(v, "vector_m_s", wv),
        z_offset_m=number(v, "z_offset_m", wv, default=0.0),
        z_ref_m=number(v, "z_ref_m", wv, default=1.0, min_value=0, strict_min=True),
        density_model=dmodel,
        density_kg_m3=number(d, "value_kg_m3", wd, min_value=0.0),
        lapse_k_per_m=number(
            d, "lapse_k_per_m", wd, default=0.0 if not troposphere else None, min_value=0.0
        )
        or 0.0,
        t0_k=number(d, "t0_k", wd, default=288.15, min_value=0, strict_min=True),
        exponent=number(d, "exponent", wd, default=1.0 if not troposphere else None) or 0.0,
    )


_SCENARIO_KEYS = {
    "name", "description", "profile", "vehicle", "gravity_m_s2", "wind", "initial", "target",
    "constraints", "discretisation", "time_of_flight_s", "episode", "paper", "terminal_descent",
    "plant",
}  # fmt: skip
_STATE_KEYS = {"position_m", "velocity_m_s"}
_EPISODE_KEYS = {
    "timeout_s", "settle_window_s", "settle_speed_m_s", "max_tilt_deg", "bounds_m",
    "max_touchdown_speed_m_s", "fly_min_landing_error",
}  # fmt: skip
_BOUNDS_KEYS = {"min", "max"}


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario or problem file by shipped name or by path."""
    path = files.resolve(name_or_path, "scenarios")
    return scenario_from_dict(files.load_yaml(path), source=str(path))


def scenario_from_dict(
    data: dict[str, Any], *, source: str = "", base_dir: str | os.PathLike[str] | None = None
) -> Scenario:
    """Validate a parsed file; relative ``*.yaml`` paths in it are read from ``base_dir`` (default:
    the folder of ``source``). A bad or unknown key raises :class:`ConfigError` naming it."""
    if not isinstance(data, dict):
        raise ConfigError(f"scenario: expected a mapping, got {shown(data)}")
    name = data.get("name", Path(source).stem if source else "?")
    w = f"scenario {shown(name)}"
    reject_unknown(data, _SCENARIO_KEYS, w)
    folder = Path(base_dir) if base_dir is not None else (Path(source).parent if source else None)

    profile = data.get("profile")
    if profile is not None and not isinstance(profile, str):
        raise ConfigError(f"{w}.profile: must be a profile name or path, got {shown(profile)}")
    vehicle = _vehicle(data, w) if "vehicle" in data else None
    if vehicle is not None and profile:
        raise ConfigError(f"{w}: give either vehicle (inline) or profile, not both")
    gravity = vector(data, "gravity_m_s2", w) if "gravity_m_s2" in data else None
    if gravity is not None and gravity_error(gravity):
        raise ConfigError(f"{w}.gravity_m_s2: {gravity_error(gravity)}")

    wind_value = data.get("wind", "wind1")
    if isinstance(wind_value, str):
        wind = load_wind(_relative(wind_value, folder))
    elif isinstance(wind_value, dict):
        wind = wind_from_dict(wind_value, where=f"{w}.wind")
    else:
        raise ConfigError(
            f"{w}.wind: must be a wind name, path or mapping, got {shown(wind_value)}"
        )

    ini = section(data, "initial", w)
    reject_unknown(ini, _STATE_KEYS, f"{w}.initial")
    tgt = section(data, "target", w)
    reject_unknown(tgt, _STATE_KEYS, f"{w}.target")
    episode = _episode(data, w)
    init_pos = vector(ini, "position_m", f"{w}.initial")
    tgt_pos = vector(tgt, "position_m", f"{w}.target")
    for label, pos in (("initial", init_pos), ("target", tgt_pos)):
        if np.any(pos < episode.bounds_min_m) or np.any(pos > episode.bounds_max_m):
            raise ConfigError(
                f"{w}.{label}.position_m: {pos.tolist()} lies outside episode.bounds_m"
            )
    paper = _paper(data, w)
    if data.get("time_of_flight_s") == PAPER_TIME_OF_FLIGHT:
        tof = _paper_time_of_flight(paper, w)
    else:
        tof = number(data, "time_of_flight_s", w, default=None, allow_none=True)
    _raise_first(time_of_flight_errors(tof), w)
    return Scenario(
        name=text(data, "name", w, default=name),
        description=text(data, "description", w, default=""),
        profile=_relative(profile, folder) if profile else None,
        vehicle=vehicle,
        gravity_m_s2=gravity,
        wind=wind,
        initial_pos_m=init_pos,
        initial_vel_m_s=vector(ini, "velocity_m_s", f"{w}.initial", default=[0.0, 0.0, 0.0]),
        target_pos_m=tgt_pos,
        target_vel_m_s=vector(tgt, "velocity_m_s", f"{w}.target", default=[0.0, 0.0, 0.0]),
        constraints=_constraints(data, w),
        discretisation=_discretisation(data, w),
        time_of_flight_s=tof,
        episode=episode,
        paper=paper,
        source=source,
        terminal_descent=_terminal_descent(data, w),
        plant=_plant(data, w),
    )


def _optional_section(data: dict[str, Any], key: str, where: str) -> dict[str, Any]:
    """A section that may be left out or null (its defaults), else a mapping."""
    value = data.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f"{where}.{key}: expected a mapping, got {shown(value)}")
    return value


def _raise_first(errors: list[str], where: str) -> None:
    """The section rules of :mod:`lander_core.problem` name ``section.key``; prefix the file."""
    if errors:
        raise ConfigError(f"{where}.{errors[0]}")


def _vehicle(data: dict[str, Any], w: str) -> Vehicle:
    v = section(data, "vehicle", w)
    keys = Vehicle.GIVEN_KEYS
    reject_unknown(v, set(keys), f"{w}.vehicle")
    vehicle = Vehicle(**{key: number(v, key, f"{w}.vehicle") for key in keys})
    _raise_first(vehicle.errors(), w)
    return vehicle


def _constraints(data: dict[str, Any], w: str) -> PathConstraints:
    wc = f"{w}.constraints"
    cons = _optional_section(data, "constraints", w)
    reject_unknown(cons, set(PathConstraints.keys()), wc)
    values = {key: number(cons, key, wc, default=None, allow_none=True) for key in cons}
    # left out: the profile's lambda (filled in when the problem is built)
    values.setdefault("max_propellant_fraction", None)
    constraints = PathConstraints(**values)
    _raise_first(constraints.errors(need_propellant_fraction=False), w)
    return constraints


def _terminal_descent(data: dict[str, Any], w: str) -> TerminalDescent | None:
    if data.get("terminal_descent") is None:
        return None
    wt = f"{w}.terminal_descent"
    section_data = _optional_section(data, "terminal_descent", w)
    reject_unknown(section_data, set(TerminalDescent.keys()), wt)
    descent = TerminalDescent(
        **{key: number(section_data, key, wt) for key in TerminalDescent.keys()}
    )
    _raise_first(descent.errors(), w)
    return descent


def _discretisation(data: dict[str, Any], w: str) -> Discretisation:
    wd = f"{w}.discretisation"
    disc = _optional_section(data, "discretisation", w)
    reject_unknown(disc, set(Discretisation.keys()), wd)
    values: dict[str, Any] = {}
    if "nodes_per_second" in disc:
        values["nodes_per_second"] = number(disc, "nodes_per_second", wd)
    if disc.get("n_nodes") is not None:
        values["n_nodes"] = integer(disc, "n_nodes", wd)
    discretisation = Discretisation(**values)
    _raise_first(discretisation.errors(), w)
    return discretisation


def _episode(data: dict[str, Any], w: str) -> EpisodeLimits:
    we = f"{w}.episode"
    ep = _optional_section(data, "episode", w)
    reject_unknown(ep, _EPISODE_KEYS, we)
    bounds = _optional_section(ep, "bounds_m", we)
    reject_unknown(bounds, _BOUNDS_KEYS, f"{we}.bounds_m")
    episode = EpisodeLimits(
        timeout_s=number(
            ep,
            "timeout_s",
            we,
            default=60.0,
            min_value=0,
            strict_min=True,
            max_value=MAX_EPISODE_TIMEOUT_S,
        ),
        settle_window_s=number(
            ep, "settle_window_s", we, default=3.0, min_value=0, strict_min=True
        ),
        settle_speed_m_s=number(
            ep, "settle_speed_m_s", we, default=1e-2, min_value=0, strict_min=True
        ),
        max_tilt_deg=number(
            ep, "max_tilt_deg", we, default=15.0, min_value=0, strict_min=True, max_value=90.0
        ),
        bounds_min_m=vector(bounds, "min", f"{we}.bounds_m", default=[-500.0, -500.0, -50.0]),
        bounds_max_m=vector(bounds, "max", f"{we}.bounds_m", default=[500.0, 500.0, 1000.0]),
        max_touchdown_speed_m_s=number(
            ep,
            "max_touchdown_speed_m_s",
            we,
            default=None,
            allow_none=True,
            min_value=0.0,
            strict_min=True,
        ),  # fmt: skip
        fly_min_landing_error=ep.get("fly_min_landing_error", False),
    )
    if not isinstance(episode.fly_min_landing_error, bool):
        raise ConfigError(
            f"{we}.fly_min_landing_error: must be true or false, "
            f"got {shown(episode.fly_min_landing_error)}"
        )
    if np.any(episode.bounds_min_m >= episode.bounds_max_m):
        raise ConfigError(f"{we}.bounds_m: min must be below max on every axis")
    return episode


def _paper(data: dict[str, Any], w: str) -> PaperFigures:
    wp = f"{w}.paper"
    paper = _optional_section(data, "paper", w)
    reject_unknown(paper, {f.name for f in fields(PaperFigures)}, wp)
    return PaperFigures(**{key: number(paper, key, wp, allow_none=True) for key in paper})


def _plant(data: dict[str, Any], w: str) -> PlantError:
    wp = f"{w}.plant"
    plant = _optional_section(data, "plant", w)
    reject_unknown(plant, {f.name for f in fields(PlantError)}, wp)
    lo, hi = PLANT_SCALE_RANGE
    return PlantError(
        **{
            key: number(plant, key, wp, default=1.0, min_value=lo, max_value=hi)
            for key in ("dry_mass_scale", "thrust_scale")
        }
    )


def _paper_time_of_flight(paper: PaperFigures, where: str) -> float:
    if paper.t_f_guidance_s is None:
        raise ConfigError(
            f"{where}.time_of_flight_s: 'paper' needs paper.t_f_guidance_s, which is not given"
        )
    return float(paper.t_f_guidance_s)


def _relative(value: str, folder: Path | None) -> str:
    """A ``*.yaml`` path in a scenario file is relative to that file; a bare name is kept."""
    if folder is not None and value.endswith((".yaml", ".yml")) and not Path(value).is_absolute():
        return str(folder / value)
    return value
