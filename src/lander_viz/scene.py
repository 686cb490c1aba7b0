"""What a 3D view draws of the lander, and the standard-message quantities, as plain numpy.

Frames: ``world`` (Z up) and ``body``, whose origin O_b is the middle of the body's major axis
(the mesh centre), +Z up that axis. The lander's own messages carry the composite centre of mass
(``LanderState.position``) and its place in the body frame (``com_body``); the body frame's pose
is derived from both (:func:`body_pose`).

The vehicle is drawn from its profile: the ovoid body mesh of :mod:`lander_sim.mesh`, the four leg
plates and feet of :class:`lander_sim.vehicle.LegGeometry` at their deploy angle (the graph does
not carry the leg joint angles), and the landing pad on the ground, placed by the simulator's
ground-height rule (:meth:`lander_sim.vehicle.VehicleModel.rest_com_height_m`). Thrust arrows
point along the force a thruster applies on the vehicle and end at its nozzle, their length in
proportion to the thrust (``thrust_arrow_m`` at rho_2); the desired wrench is drawn as two arrows
from the controller's centre-of-mass estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from lander_core import files, rotations
from lander_core.profile import VehicleProfile
from lander_core.types import GuidancePath, VehicleState
from lander_core.validate import ConfigError, number, reject_unknown
from lander_sim.mesh import OvoidShape, ovoid_mesh
from lander_sim.vehicle import N_LEGS, PAD_RADIUS_M, PAD_THICKNESS_M, LegGeometry, VehicleModel

#: The bridge's parameter file (``config/nodes/viz.yaml``), the home of :class:`ViewConfig`'s
#: defaults.
PARAMETER_FILE = "viz"


@dataclass(frozen=True)
class ViewConfig:
    """Sizes of what is drawn; the defaults are those of ``config/nodes/viz.yaml``."""

    max_rate_hz: float
    thrust_arrow_m: float
    force_arrow_m: float
    torque_arrow_m: float
    arrow_diameter_m: float
    body_alpha: float

    def __post_init__(self) -> None:
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        for key in ("thrust_arrow_m", "force_arrow_m", "torque_arrow_m", "arrow_diameter_m"):
            number(data, key, PARAMETER_FILE, min_value=0.0, strict_min=True)
        number(data, "body_alpha", PARAMETER_FILE, min_value=0.0, max_value=1.0)
        number(data, "max_rate_hz", PARAMETER_FILE, min_value=0.0)

    @property
    def min_period_s(self) -> float:
        """Shortest wall time between two messages of one output stream (0: no limit)."""
        return 0.0 if self.max_rate_hz == 0.0 else 1.0 / self.max_rate_hz

    @classmethod
    def from_mapping(cls, values: dict | None = None) -> ViewConfig:
        """From parameter values; a key left out is the parameter file's."""
        data = dict(files.node_parameters(PARAMETER_FILE))
        given = dict(values or {})
        reject_unknown(given, {f.name for f in fields(cls)}, PARAMETER_FILE)
        data.update(given)
        try:
            return cls(**{f.name: data[f.name] for f in fields(cls)})
        except KeyError as exc:
            raise ConfigError(f"{PARAMETER_FILE}.yaml: parameter {exc.args[0]} missing") from None


@dataclass(frozen=True)
class Box:
    """A box in the body frame: centre, orientation (x, y, z, w) and edge lengths, m."""

    centre_m: np.ndarray
    q_body_box: np.ndarray
    size_m: np.ndarray


@dataclass(frozen=True)
class Ball:
    centre_m: np.ndarray
    diameter_m: float


@dataclass(frozen=True)
class Arrow:
    """From ``start_m`` to ``end_m`` (the head); zero length when the quantity is zero."""

    start_m: np.ndarray
    end_m: np.ndarray

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self.end_m - self.start_m))


@dataclass(frozen=True)
class VehicleScene:
    """The drawn vehicle of one profile, body frame, and the scales of its arrows."""

    body_vertices_m: np.ndarray  # (V, 3)
    body_faces: np.ndarray  # (F, 3), counter-clockwise seen from outside
    legs: tuple[Box, ...]
    feet: tuple[Ball, ...]
    thruster_positions_m: np.ndarray  # (8, 3), upper then lower
    thruster_directions: np.ndarray  # (8, 3) unit force directions on the vehicle
    com_estimate_m: np.ndarray  # (3,) the controller's C~_b, where the wrench acts
    rest_com_height_m: float  # centre of mass above the ground when at rest on the legs
    max_thrust_n: float  # rho_2 of one thruster
    max_total_thrust_n: float  # the guidance's largest total thrust
    torque_reference_n_m: float  # rho_2 times the body radius
    config: ViewConfig

    @classmethod
    def from_profile(
        cls,
        profile: VehicleProfile,
        config: ViewConfig | None = None,
        *,
        rest_propellant_fraction: float | None = None,
    ) -> VehicleScene:
        """The scene of ``profile``; the ground height uses ``rest_propellant_fraction`` of the
        tank (None: the planned reserve 1 - lambda), as the simulator's does."""
        config = config or ViewConfig.from_mapping()
        body = profile.body
        mesh = ovoid_mesh(
            OvoidShape(body.length_m, body.radius_m, body.egg_factor),
            body.mesh_rings,
            body.mesh_segments,
        )
        legs = LegGeometry.from_profile(profile)
        deployed = np.full(N_LEGS, legs.deploy_rad)
        centres, feet = legs.coms_body_m(deployed), legs.foot_centres_body_m(deployed)
        boxes = tuple(
            Box(
                centres[i],
                leg_orientation(float(legs.azimuths_rad[i]), legs.deploy_rad),
                np.array([legs.thickness_m, legs.width_m, legs.length_m]),
            )
            for i in range(N_LEGS)
        )
        balls = tuple(Ball(feet[i], 2.0 * legs.foot_radius_m) for i in range(N_LEGS))
        model = VehicleModel.from_profile(profile)
        rest_kg = (
            model.default_rest_propellant_kg()
            if rest_propellant_fraction is None
            else rest_propellant_fraction * model.initial_propellant_kg
        )
        th = profile.thrusters
        return cls(
            body_vertices_m=mesh.vertices_m,
            body_faces=mesh.faces,
            legs=boxes,
            feet=balls,
            thruster_positions_m=np.asarray(th.positions_body_m, dtype=float),
            thruster_directions=np.asarray(th.directions_body, dtype=float),
            com_estimate_m=np.asarray(body.com_estimate_body_m, dtype=float),
            rest_com_height_m=model.rest_com_height_m(rest_kg),
            max_thrust_n=float(th.clip.max_n),
            max_total_thrust_n=float(profile.guidance.thrust_max_n),
            torque_reference_n_m=float(th.clip.max_n * body.radius_m),
            config=config,
        )

    @property
    def body_triangles_m(self) -> np.ndarray:
        """(3 F, 3): the corners of every triangle, in order (a triangle-list marker's points)."""
        return self.body_vertices_m[self.body_faces].reshape(-1, 3)

    @property
    def pad_size_m(self) -> np.ndarray:
        """The pad's diameter (twice) and thickness, m: a cylinder's marker scale."""
        return np.array([2.0 * PAD_RADIUS_M, 2.0 * PAD_RADIUS_M, PAD_THICKNESS_M])

    def pad_centre_m(self, target_world_m: np.ndarray) -> np.ndarray:
        """The pad's centre (world): under the target, its top face on the ground."""
        target = np.asarray(target_world_m, dtype=float)
        ground_z = target[2] - self.rest_com_height_m
        return np.array([target[0], target[1], ground_z - 0.5 * PAD_THICKNESS_M])

    def thrust_arrows(self, upper_n: np.ndarray, lower_n: np.ndarray) -> list[Arrow]:
        """One arrow per thruster (upper first), along its force, ending at its nozzle."""
        thrust = np.concatenate([np.asarray(upper_n, float), np.asarray(lower_n, float)])
        scale = self.config.thrust_arrow_m / self.max_thrust_n
        out = []
        for position, direction, value in zip(
            self.thruster_positions_m, self.thruster_directions, thrust, strict=True
        ):
            length = max(float(value), 0.0) * scale
            out.append(Arrow(position - length * direction, position.copy()))
        return out

    def wrench_arrows(self, force_body_n: np.ndarray, torque_body_n_m: np.ndarray) -> list[Arrow]:
        """The desired force and torque (body frame) as arrows from the centre-of-mass estimate."""
        c = self.config
        origin = self.com_estimate_m
        force = np.asarray(force_body_n, dtype=float) * (c.force_arrow_m / self.max_total_thrust_n)
        torque = np.asarray(torque_body_n_m, dtype=float) * (
            c.torque_arrow_m / self.torque_reference_n_m
        )
        return [Arrow(origin.copy(), origin + force), Arrow(origin.copy(), origin + torque)]


def leg_orientation(azimuth_rad: float, joint_rad: float) -> np.ndarray:
    """body <- leg frame as a quaternion: a turn by the azimuth about body Z, then the joint angle
    about the leg frame's -Y (:func:`lander_sim.vehicle.leg_joint_rotation`)."""
    return rotations.multiply(
        rotations.exp_map(np.array([0.0, 0.0, azimuth_rad])),
        rotations.exp_map(np.array([0.0, -joint_rad, 0.0])),
    )


# --- odometry ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class BodyPose:
    """The body frame in the world: O_b's position, orientation, and its twist in body axes."""

    origin_world_m: np.ndarray
    q_world_body: np.ndarray
    vel_body_m_s: np.ndarray  # velocity of O_b, body axes
    omega_body_rad_s: np.ndarray  # angular velocity, body axes


def body_pose(state: VehicleState) -> BodyPose:
    """From the centre of mass state: O_b = r - R c_b, v_Ob = v - omega x (R c_b) (the slow drift
    of c_b as the tank drains left out), both velocities turned into body axes, as
    ``nav_msgs/Odometry`` wants its twist (in the child frame)."""
    q = rotations.normalize(np.asarray(state.q_world_body, dtype=float))
    offset_world = rotations.rotate(q, np.asarray(state.com_body_m, dtype=float))
    omega = np.asarray(state.omega_world_rad_s, dtype=float)
    vel_origin = np.asarray(state.vel_world_m_s, dtype=float) - np.cross(omega, offset_world)
    return BodyPose(
        origin_world_m=np.asarray(state.pos_world_m, dtype=float) - offset_world,
        q_world_body=q,
        vel_body_m_s=rotations.rotate_inverse(q, vel_origin),
        omega_body_rad_s=rotations.rotate_inverse(q, omega),
    )


# --- tracking ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tracking:
    """The state against the path at its own ``t_s`` (time-indexed reference)."""

    position_error_m: np.ndarray
    velocity_error_m_s: np.ndarray
    attitude_error_deg: float
    mass_error_kg: float

    @property
    def position_error_norm_m(self) -> float:
        return float(np.linalg.norm(self.position_error_m))

    @property
    def velocity_error_norm_m_s(self) -> float:
        return float(np.linalg.norm(self.velocity_error_m_s))


def tracking(
    state: VehicleState,
    path: GuidancePath,
    *,
    start_s: float = 0.0,
    q_ref: np.ndarray | None = None,
) -> Tracking:
    """Errors of ``state`` against ``path`` with the analysis' own reference and attitude rules
    (:mod:`lander_analysis.metrics`), so a plot agrees with the report; ``start_s``: the episode
    time of the path's first node (a re-plan's path starts in flight); ``q_ref``: the attitude
    reference of the latest command (None: upright), as the analysis measures the attitude
    error (:func:`lander_analysis.episode.attitude_reference_at`)."""
    from lander_analysis import metrics

    if q_ref is None:
        q_ref = metrics.ATTITUDE_REFERENCE

    t = np.array([state.t_s - start_s])
    pos_ref = metrics.interpolate(path.t_s, path.pos_world_m, t)[0]
    vel_ref = metrics.interpolate(path.t_s, path.vel_world_m_s, t)[0]
    mass_ref = float(metrics.interpolate(path.t_s, path.mass_kg, t)[0])
    q = np.asarray(state.q_world_body, dtype=float)
    angle = float(metrics.attitude_error_deg(q, np.asarray(q_ref, dtype=float))[0])
    return Tracking(
        position_error_m=np.asarray(state.pos_world_m, dtype=float) - pos_ref,
        velocity_error_m_s=np.asarray(state.vel_world_m_s, dtype=float) - vel_ref,
        attitude_error_deg=angle if math.isfinite(angle) else math.nan,
        mass_error_kg=float(state.mass_kg) - mass_ref,
    )
