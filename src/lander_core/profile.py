"""Vehicle profiles: the constants of a lander, read from ``config/profiles/*.yaml``.

A profile is data, not code. ``load_profile("paper")`` reads the shipped file of that name;
``load_profile("my_lander.yaml")`` reads a user's file. Every value is validated on load and a bad
one raises :class:`~lander_core.validate.ConfigError` naming the field, for example
``profile 'paper': body.dry_mass_kg: must be > 0, got -1``.

Body frame: origin O_b at the geometric centre of the body mesh, +Z along the major axis (up when
upright). Thruster ``i`` sits at ``kappa_i`` and pushes the vehicle along its unit direction.
"""

from __future__ import annotations

import enum
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lander_core import files
from lander_core.validate import (
    ConfigError,
    integer,
    matrix,
    number,
    reject_unknown,
    section,
    shown,
    text,
    vector,
)

#: The vehicle profile flown and planned for when none is named (see README, Results: the
#: paper's controller does not land every input set with the printed clip rule of ``paper``).
DEFAULT_PROFILE = "gfoldlander"

#: Largest mesh resolution of the body (rings along the axis, segments around it); the mesh has
#: about ``2 * rings * segments`` triangles, each carrying wind forces at every physics step.
MAX_MESH_RINGS = 256
MAX_MESH_SEGMENTS = 256

#: Gravity is "along -Z" when its horizontal part is at most this fraction of its norm.
GRAVITY_HORIZONTAL_TOLERANCE = 1e-6


def gravity_error(gravity_m_s2: np.ndarray, *, along_z: bool = False) -> str:
    """Why a gravity vector is not one the model can fly in ("" when it is).

    It must point down: a negative Z component (Z is up; the ground is the horizontal plane of
    the target and the altitude floor is taken along Z), so gravity upward, horizontal or none
    is refused. The guidance also plans under tilted gravity (its thrust cone follows -g);
    ``along_z`` asks for gravity along -Z, as the plant of a vehicle profile simulates it.
    """
    g = np.asarray(gravity_m_s2, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        return f"expected 3 finite numbers, got {shown(g.tolist())}"
    if not g[2] < 0.0:
        return f"must point down (a negative Z component, Z is up), got {g.tolist()}"
    if along_z and np.linalg.norm(g[:2]) > GRAVITY_HORIZONTAL_TOLERANCE * np.linalg.norm(g):
        return f"must point along -Z (the simulated world's vertical), got {g.tolist()}"
    return ""


@dataclass(frozen=True)
class Body:
    length_m: float  # L_b, major axis
    radius_m: float  # R_b, largest cross-section radius
    dry_mass_kg: float  # m_b, includes the legs and the empty tank
    egg_factor: float  # 0: prolate spheroid; > 0: fuller below O_b (ovoid)
    mesh_rings: int  # mesh resolution along the axis
    mesh_segments: int  # mesh resolution around the axis
    torque_norm_m: float  # script J of eq. 31: divides the torque residual
    com_estimate_body_m: np.ndarray  # C~_b (b.1): the controller's constant estimate


@dataclass(frozen=True)
class Tank:
    """Upright cylinder inside the body; propellant fills it from the bottom face up."""

    radius_m: float
    bottom_z_m: float  # body frame
    height_m: float  # height of a full tank (holds the initial propellant)

    @property
    def volume_m3(self) -> float:
        return float(np.pi * self.radius_m**2 * self.height_m)


@dataclass(frozen=True)
class Propellant:
    initial_mass_kg: float  # m_prop,0
    alpha_kg_per_n_s: float  # mass flow per newton of thrust
    tank: Tank

    @property
    def density_kg_m3(self) -> float:
        return self.initial_mass_kg / self.tank.volume_m3


@dataclass(frozen=True)
class ClipRule:
    """The plant's thrust rule: each thruster is off or within [min_on_n, max_n].

    A request below ``off_below_n`` is off; between ``off_below_n`` and ``min_on_n`` it is raised to
    ``min_on_n``; above ``max_n`` it is lowered to ``max_n``.
    """

    min_on_n: float
    max_n: float
    off_below_n: float

    def apply(self, thrust_n: np.ndarray) -> np.ndarray:
        t = np.asarray(thrust_n, dtype=float)
        out = np.clip(t, self.min_on_n, self.max_n)
        return np.where(t < self.off_below_n, 0.0, out)


@dataclass(frozen=True)
class Thrusters:
    upper_positions_body_m: np.ndarray  # (4, 3) kappa of the upper thrusters
    upper_directions_body: np.ndarray  # (4, 3) unit zeta_i
    lower_positions_body_m: np.ndarray  # (4, 3) kappa of the lower thrusters
    lower_directions_body: np.ndarray  # (4, 3) unit xi_i
    clip: ClipRule

    @property
    def positions_body_m(self) -> np.ndarray:
        """(8, 3), upper first."""
        return np.vstack([self.upper_positions_body_m, self.lower_positions_body_m])

    @property
    def directions_body(self) -> np.ndarray:
        """(8, 3) unit vectors, upper first."""
        return np.vstack([self.upper_directions_body, self.lower_directions_body])


@dataclass(frozen=True)
class Legs:
    """Four legs hinged on the body, each a flat plate on a revolute joint with a spring-damper."""

    azimuths_deg: np.ndarray  # (4,) around body +Z, from +X
    hinge_radius_m: float  # distance of the hinge from the body axis
    hinge_z_m: float  # body frame
    length_m: float  # hinge to foot
    deploy_angle_deg: float  # leg angle from body -Z, outward, at rest
    min_angle_deg: float  # joint limits (same convention)
    max_angle_deg: float
    width_m: float  # air-facing plate width
    thickness_m: float
    mass_kg: float  # each; part of the dry mass
    foot_radius_m: float
    spring_n_m_per_rad: float
    damper_n_m_s_per_rad: float


class LiftModel(enum.Enum):
    """Which lift term of the per-triangle wind model (paper section 5.3) the plant applies."""

    #: C_l rho |v_d| ((S_i x v_d) x n_d): a force in N (the default)
    CONSISTENT = "consistent"
    #: C_l rho ((S_i x v_d) x n_d) as printed: its unit is kg/s, one velocity factor short
    PRINTED = "printed"


@dataclass(frozen=True)
class Aero:
    """Coefficients of the per-triangle wind model (paper section 5.3)."""

    drag_coefficient: float  # 0.6 in the paper
    lift_coefficient: float  # 0.4 in the paper
    lift_max_cos: float  # lift only where 0 < n_d . n_i < this (0.98 in the paper)
    lift_model: LiftModel  # a profile that leaves it out: CONSISTENT


@dataclass(frozen=True)
class GuidanceLimits:
    """Bounds the guidance uses for the total thrust (rho~_1, rho~_2) and the reserve lambda."""

    thrust_min_n: float
    thrust_max_n: float
    max_propellant_fraction: float


@dataclass(frozen=True)
class VehicleProfile:
    name: str
    description: str
    gravity_m_s2: np.ndarray
    body: Body
    propellant: Propellant
    thrusters: Thrusters
    legs: Legs
    aero: Aero
    guidance: GuidanceLimits
    source: str = ""  # the file it was read from

    @property
    def wet_mass_kg(self) -> float:
        return self.body.dry_mass_kg + self.propellant.initial_mass_kg


_TOP = {
    "name", "description", "gravity_m_s2", "body", "propellant", "thrusters", "legs", "aero",
    "guidance",
}  # fmt: skip


def load_profile(name_or_path: str | os.PathLike[str]) -> VehicleProfile:
    """Read and validate a profile by shipped name or by path."""
    path = files.resolve(name_or_path, "profiles")
    return profile_from_dict(files.load_yaml(path), source=str(path))


def profile_from_dict(data: dict[str, Any], *, source: str = "") -> VehicleProfile:
    if not isinstance(data, dict):
        raise ConfigError(f"profile: expected a mapping, got {shown(data)}")
    name = data.get("name", Path(source).stem if source else "?")
    w = f"profile {shown(name)}"
    try:
        return _build(data, w, source)
    except ConfigError:
        raise
    except (TypeError, AttributeError, ValueError) as exc:  # wrong shapes deep inside
        raise ConfigError(f"{w}: malformed: {shown(str(exc), 200)}") from exc


def _build(data: dict[str, Any], w: str, source: str) -> VehicleProfile:
    reject_unknown(data, _TOP, w)
    name = text(data, "name", w)
    gravity = vector(data, "gravity_m_s2", w)
    if gravity_error(gravity, along_z=True):
        raise ConfigError(f"{w}.gravity_m_s2: {gravity_error(gravity, along_z=True)}")

    b = section(data, "body", w)
    wb = f"{w}.body"
    reject_unknown(b, set(Body.__dataclass_fields__), wb)
    body = Body(
        length_m=number(b, "length_m", wb, min_value=0, strict_min=True),
        radius_m=number(b, "radius_m", wb, min_value=0, strict_min=True),
        dry_mass_kg=number(b, "dry_mass_kg", wb, min_value=0, strict_min=True),
        egg_factor=number(b, "egg_factor", wb, default=0.0, min_value=0.0, max_value=0.5),
        mesh_rings=integer(b, "mesh_rings", wb, default=24, min_value=4, max_value=MAX_MESH_RINGS),
        mesh_segments=integer(
            b, "mesh_segments", wb, default=32, min_value=6, max_value=MAX_MESH_SEGMENTS
        ),
        torque_norm_m=number(b, "torque_norm_m", wb, min_value=0, strict_min=True),
        com_estimate_body_m=vector(b, "com_estimate_body_m", wb, default=[0.0, 0.0, 0.0]),
    )
    if body.length_m <= 2 * body.radius_m:
        raise ConfigError(
            f"{wb}.length_m: an ovoid needs length_m > 2 * radius_m, got "
            f"{body.length_m:g} <= {2 * body.radius_m:g}"
        )

    p = section(data, "propellant", w)
    wp = f"{w}.propellant"
    reject_unknown(p, set(Propellant.__dataclass_fields__), wp)
    t = section(p, "tank", wp)
    wt = f"{wp}.tank"
    reject_unknown(t, set(Tank.__dataclass_fields__), wt)
    tank = Tank(
        radius_m=number(t, "radius_m", wt, min_value=0, strict_min=True),
        bottom_z_m=number(t, "bottom_z_m", wt),
        height_m=number(t, "height_m", wt, min_value=0, strict_min=True),
    )
    half = body.length_m / 2
    if (
        tank.radius_m >= body.radius_m
        or tank.bottom_z_m <= -half
        or (tank.bottom_z_m + tank.height_m >= half)
    ):
        raise ConfigError(
            f"{wt}: the tank must lie inside the body (radius < {body.radius_m:g}, "
            f"{-half:g} < z < {half:g})"
        )
    propellant = Propellant(
        initial_mass_kg=number(p, "initial_mass_kg", wp, min_value=0, strict_min=True),
        alpha_kg_per_n_s=number(p, "alpha_kg_per_n_s", wp, min_value=0, strict_min=True),
        tank=tank,
    )

    th = section(data, "thrusters", w)
    wth = f"{w}.thrusters"
    reject_unknown(th, {"upper", "lower", "clip"}, wth)
    sets = {}
    for key in ("upper", "lower"):
        s = section(th, key, wth)
        ws = f"{wth}.{key}"
        reject_unknown(s, {"positions_m", "directions"}, ws)
        pos = matrix(s, "positions_m", ws, shape=(4, 3))
        dirs = matrix(s, "directions", ws, shape=(4, 3))
        norms = np.linalg.norm(dirs, axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-3):
            raise ConfigError(
                f"{ws}.directions: must be unit vectors, norms {norms.round(4).tolist()}"
            )
        dirs = dirs / norms[:, None]
        dirs.setflags(write=False)
        sets[key] = (pos, dirs)
    c = section(th, "clip", wth)
    wc = f"{wth}.clip"
    reject_unknown(c, set(ClipRule.__dataclass_fields__), wc)
    clip = ClipRule(
        min_on_n=number(c, "min_on_n", wc, min_value=0.0),
        max_n=number(c, "max_n", wc, min_value=0, strict_min=True),
        off_below_n=number(c, "off_below_n", wc, min_value=0.0),
    )
    if not clip.off_below_n <= clip.min_on_n < clip.max_n:
        raise ConfigError(
            f"{wc}: need off_below_n <= min_on_n < max_n, got "
            f"{clip.off_below_n:g}, {clip.min_on_n:g}, {clip.max_n:g}"
        )
    thrusters = Thrusters(
        sets["upper"][0], sets["upper"][1], sets["lower"][0], sets["lower"][1], clip
    )

    lg = section(data, "legs", w)
    wl = f"{w}.legs"
    reject_unknown(lg, set(Legs.__dataclass_fields__), wl)
    legs = Legs(
        azimuths_deg=vector(lg, "azimuths_deg", wl, length=4),
        hinge_radius_m=number(lg, "hinge_radius_m", wl, min_value=0, strict_min=True),
        hinge_z_m=number(lg, "hinge_z_m", wl),
        length_m=number(lg, "length_m", wl, min_value=0, strict_min=True),
        deploy_angle_deg=number(lg, "deploy_angle_deg", wl, min_value=0.0, max_value=89.0),
        min_angle_deg=number(lg, "min_angle_deg", wl, min_value=0.0, max_value=89.0),
        max_angle_deg=number(lg, "max_angle_deg", wl, min_value=0.0, max_value=89.0),
        width_m=number(lg, "width_m", wl, min_value=0, strict_min=True),
        thickness_m=number(lg, "thickness_m", wl, min_value=0, strict_min=True),
        mass_kg=number(lg, "mass_kg", wl, min_value=0, strict_min=True),
        foot_radius_m=number(lg, "foot_radius_m", wl, min_value=0, strict_min=True),
        spring_n_m_per_rad=number(lg, "spring_n_m_per_rad", wl, min_value=0, strict_min=True),
        damper_n_m_s_per_rad=number(lg, "damper_n_m_s_per_rad", wl, min_value=0.0),
    )
    if not legs.min_angle_deg <= legs.deploy_angle_deg <= legs.max_angle_deg:
        raise ConfigError(f"{wl}: need min_angle_deg <= deploy_angle_deg <= max_angle_deg")
    if 4 * legs.mass_kg >= body.dry_mass_kg:
        raise ConfigError(f"{wl}.mass_kg: four legs must weigh less than body.dry_mass_kg")

    a = section(data, "aero", w)
    wa = f"{w}.aero"
    reject_unknown(a, {"drag_coefficient", "lift_coefficient", "lift_max_cos", "lift_model"}, wa)
    lift_model = text(a, "lift_model", wa, default=LiftModel.CONSISTENT.value)
    try:
        lift = LiftModel(lift_model)
    except ValueError:
        raise ConfigError(
            f"{wa}.lift_model: must be one of {', '.join(m.value for m in LiftModel)}, "
            f"got {shown(lift_model)}"
        ) from None
    aero = Aero(
        drag_coefficient=number(a, "drag_coefficient", wa, min_value=0.0),
        lift_coefficient=number(a, "lift_coefficient", wa, min_value=0.0),
        lift_max_cos=number(a, "lift_max_cos", wa, min_value=0.0, max_value=1.0),
        lift_model=lift,
    )

    g = section(data, "guidance", w)
    wg = f"{w}.guidance"
    reject_unknown(g, set(GuidanceLimits.__dataclass_fields__), wg)
    guidance = GuidanceLimits(
        thrust_min_n=number(g, "thrust_min_n", wg, min_value=0.0),
        thrust_max_n=number(g, "thrust_max_n", wg, min_value=0, strict_min=True),
        max_propellant_fraction=number(
            g, "max_propellant_fraction", wg, min_value=0, strict_min=True, max_value=1.0
        ),
    )
    if guidance.thrust_min_n >= guidance.thrust_max_n:
        raise ConfigError(
            f"{wg}: thrust_min_n must be < thrust_max_n, got "
            f"{guidance.thrust_min_n:g} >= {guidance.thrust_max_n:g}"
        )

    return VehicleProfile(
        name=name,
        description=text(data, "description", w, default=""),
        gravity_m_s2=gravity,
        body=body,
        propellant=propellant,
        thrusters=thrusters,
        legs=legs,
        aero=aero,
        guidance=guidance,
        source=source,
    )
