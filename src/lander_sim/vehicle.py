"""The vehicle built from its profile: body, legs, tank and thrusters, as plain numpy.

Legs (the paper gives only "four legs on revolute joints with a considerable air-facing area"):
leg ``i`` hinges at ``hinge_radius_m`` from the body axis at azimuth ``azimuths_deg[i]`` and
height ``hinge_z_m``; its joint angle q is measured from body -Z, positive outward, about the axis
-e_theta (so the foot moves outward and up as q grows). The leg is a flat plate from the hinge
to a spherical foot of ``foot_radius_m`` centred ``length_m`` from the hinge, broad faces looking
radially. A torsion spring-damper holds it at ``deploy_angle_deg`` and absorbs the touchdown;
the joint stops at ``min_angle_deg`` and ``max_angle_deg``.

Ground-height rule: the ground is placed so that the vehicle standing upright on its four legs,
with ``rest_propellant_kg`` in the tank, has its composite centre of mass exactly at r_target.
The legs' rest angle is the static equilibrium of each spring under a quarter of the weight,
with the ground force vertical at the foot (feet free to slide): see :meth:`rest_leg_angle`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from lander_core.profile import VehicleProfile
from lander_sim import mass as massmod
from lander_sim.mesh import OvoidShape, TriangleMesh, ovoid_mesh, plate_mesh

N_LEGS = 4
#: The landing pad drawn under the target (a visual only: the ground is what the feet touch), m.
PAD_RADIUS_M = 3.0
PAD_THICKNESS_M = 0.02


def rot_z(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def leg_joint_rotation(q_rad: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation by q about the leg frame's -Y axis (the hinge axis)."""
    q = np.asarray(q_rad, dtype=float)
    c, s = np.cos(q), np.sin(q)
    zero, one = np.zeros_like(q), np.ones_like(q)
    return np.stack(
        [np.stack([c, zero, -s], -1), np.stack([zero, one, zero], -1), np.stack([s, zero, c], -1)],
        -2,
    )


@dataclass(frozen=True)
class LegGeometry:
    azimuths_rad: np.ndarray  # (4,)
    frames_body: np.ndarray  # (4, 3, 3): body <- leg frame at q = 0 (a turn about body Z)
    hinges_body_m: np.ndarray  # (4, 3)
    axes_body: np.ndarray  # (4, 3) unit hinge axes (-e_theta)
    length_m: float
    width_m: float
    thickness_m: float
    foot_radius_m: float
    mass_kg: float
    deploy_rad: float
    min_rad: float
    max_rad: float
    spring_n_m_per_rad: float
    damper_n_m_s_per_rad: float

    @classmethod
    def from_profile(cls, profile: VehicleProfile) -> LegGeometry:
        lg = profile.legs
        az = np.deg2rad(np.asarray(lg.azimuths_deg, dtype=float))
        frames = np.stack([rot_z(a) for a in az])
        radial = frames[:, :, 0]
        hinges = lg.hinge_radius_m * radial + np.array([0.0, 0.0, lg.hinge_z_m])
        return cls(
            azimuths_rad=az,
            frames_body=frames,
            hinges_body_m=hinges,
            axes_body=-frames[:, :, 1],
            length_m=lg.length_m,
            width_m=lg.width_m,
            thickness_m=lg.thickness_m,
            foot_radius_m=lg.foot_radius_m,
            mass_kg=lg.mass_kg,
            deploy_rad=float(np.deg2rad(lg.deploy_angle_deg)),
            min_rad=float(np.deg2rad(lg.min_angle_deg)),
            max_rad=float(np.deg2rad(lg.max_angle_deg)),
            spring_n_m_per_rad=lg.spring_n_m_per_rad,
            damper_n_m_s_per_rad=lg.damper_n_m_s_per_rad,
        )

    def rotations_body(self, q_rad: np.ndarray) -> np.ndarray:
        """(4, 3, 3): body <- leg frame at joint angles q."""
        return self.frames_body @ leg_joint_rotation(np.broadcast_to(q_rad, (N_LEGS,)))

    def directions_body(self, q_rad: np.ndarray) -> np.ndarray:
        """(4, 3) unit vectors from hinge to foot."""
        return -self.rotations_body(q_rad)[:, :, 2]

    def foot_centres_body_m(self, q_rad: np.ndarray) -> np.ndarray:
        return self.hinges_body_m + self.length_m * self.directions_body(q_rad)

    def coms_body_m(self, q_rad: np.ndarray) -> np.ndarray:
        return self.hinges_body_m + 0.5 * self.length_m * self.directions_body(q_rad)

    def com_rates_body_m_s(self, q_rad: np.ndarray, q_dot_rad_s: np.ndarray) -> np.ndarray:
        """(4, 3): velocity of each leg's centre of mass relative to the body, body frame."""
        q = np.broadcast_to(q_rad, (N_LEGS,))
        radial, up = self.frames_body[:, :, 0], np.array([0.0, 0.0, 1.0])
        d_dir = np.cos(q)[:, None] * radial + np.sin(q)[:, None] * up
        return 0.5 * self.length_m * np.asarray(q_dot_rad_s)[:, None] * d_dir

    def com_rate_sum_body_m_s(self, q_rad: np.ndarray, q_dot_rad_s: np.ndarray) -> np.ndarray:
        """Sum over the legs of :meth:`com_rates_body_m_s` (3,)."""
        half = 0.5 * self.length_m
        w = np.asarray(q_dot_rad_s) * half
        out = self.frames_body[:, :, 0].T @ (w * np.cos(q_rad))
        out[2] += float(w @ np.sin(q_rad))
        return out

    @property
    def inertia_about_hinge_kg_m2(self) -> float:
        """Moment of inertia of one leg about its hinge axis (the plate swinging about its end)."""
        return self.mass_kg * (self.length_m**2 / 3.0 + self.thickness_m**2 / 12.0)

    @property
    def local_inertia_diagonal_kg_m2(self) -> np.ndarray:
        """Inertia of one leg about its centre of mass, leg-frame axes (X thick, Y wide, Z long)."""
        t, w, length = self.thickness_m, self.width_m, self.length_m
        return self.mass_kg / 12.0 * np.array([w * w + length**2, t * t + length**2, t * t + w * w])

    def mass_properties(self, q_rad: np.ndarray) -> list[massmod.MassProperties]:
        size = np.array([self.thickness_m, self.width_m, self.length_m])
        coms = self.coms_body_m(q_rad)
        rots = self.rotations_body(q_rad)
        return [massmod.box(self.mass_kg, size, coms[i], rots[i]) for i in range(N_LEGS)]


@dataclass(frozen=True)
class VehicleModel:
    """Everything the plant needs to know about the vehicle, derived once from a profile."""

    profile: VehicleProfile
    shape: OvoidShape
    body_mesh: TriangleMesh
    leg_mesh: TriangleMesh  # one leg plate in its leg frame at q = 0
    shell: massmod.MassProperties  # dry body without the legs (uniform solid ovoid)
    legs: LegGeometry
    node_heights_m: np.ndarray  # (K,) lumped propellant nodes on the tank axis
    gravity_m_s2: float  # |g|

    def __post_init__(self) -> None:
        # constants of the per-step forms (com_body_m, propellant_nodes)
        lg, tank = self.legs, self.profile.propellant.tank
        half_moment = lg.mass_kg * 0.5 * lg.length_m
        constants = {
            "_node_list": [float(z) for z in self.node_heights_m],
            "_dry_moment_legs_down": self.shell.mass_kg * self.shell.com_m
            + lg.mass_kg * lg.hinges_body_m.sum(axis=0),
            "_leg_radial_t": half_moment * lg.frames_body[:, :, 0].T.copy(),
            "_leg_half_moment": half_moment,
            "_tank_bottom_z": tank.bottom_z_m,
            "_half_h_per_kg": 0.5
            / (self.profile.propellant.density_kg_m3 * np.pi * tank.radius_m**2),
        }
        for name, value in constants.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_profile(cls, profile: VehicleProfile) -> VehicleModel:
        b = profile.body
        shape = OvoidShape(b.length_m, b.radius_m, b.egg_factor)
        legs = LegGeometry.from_profile(profile)
        shell_mass = b.dry_mass_kg - N_LEGS * legs.mass_kg
        return cls(
            profile=profile,
            shape=shape,
            body_mesh=ovoid_mesh(shape, b.mesh_rings, b.mesh_segments),
            leg_mesh=plate_mesh(legs.length_m, legs.width_m, legs.thickness_m),
            shell=massmod.ovoid_solid(shape, shell_mass),
            legs=legs,
            node_heights_m=massmod.node_heights(profile.propellant.tank),
            gravity_m_s2=float(-profile.gravity_m_s2[2]),
        )

    # --- propellant ---------------------------------------------------------------------------
    @property
    def dry_mass_kg(self) -> float:
        return self.profile.body.dry_mass_kg

    @property
    def initial_propellant_kg(self) -> float:
        return self.profile.propellant.initial_mass_kg

    @property
    def propellant_density_kg_m3(self) -> float:
        return self.profile.propellant.density_kg_m3

    def column(self, propellant_kg: float) -> massmod.PropellantColumn:
        return massmod.tank_column(
            self.profile.propellant.tank, self.propellant_density_kg_m3, propellant_kg
        )

    def propellant_nodes(self, propellant_kg: float) -> tuple[list[float], list[list[float]]]:
        """Masses (K) and inertia diagonals (K x 3) of the lumped nodes at this fill, as lists."""
        tank = self.profile.propellant.tank
        prop = max(propellant_kg, 0.0)
        height = prop / (self.propellant_density_kg_m3 * np.pi * tank.radius_m**2)
        return massmod.lump_propellant_lists(
            prop, tank.bottom_z_m + height, height, self._node_list, tank.radius_m
        )

    # --- composite ----------------------------------------------------------------------------
    def mass_properties(
        self, propellant_kg: float, leg_angles_rad: np.ndarray | float | None = None
    ) -> massmod.MassProperties:
        """Composite mass, centre of mass and inertia (body frame), the analytic tank model."""
        q = self.legs.deploy_rad if leg_angles_rad is None else leg_angles_rad
        parts = [self.shell, *self.legs.mass_properties(np.broadcast_to(q, (N_LEGS,)))]
        if propellant_kg > 0.0:
            parts.append(self.column(propellant_kg).properties)
        return massmod.combine(parts)

    def com_body_m(self, propellant_kg: float, leg_angles_rad: np.ndarray) -> np.ndarray:
        """Composite centre of mass (body frame); the fast form of :meth:`mass_properties`.

        sum_i m_leg c_leg,i = m_leg (sum_i hinge_i + L / 2 sum_i (sin q_i e_r,i - cos q_i e_z)).
        """
        moment = self._dry_moment_legs_down + self._leg_radial_t @ np.sin(leg_angles_rad)
        moment[2] -= self._leg_half_moment * float(np.cos(leg_angles_rad).sum())
        total = self.dry_mass_kg
        if propellant_kg > 0.0:
            moment[2] += propellant_kg * (self._tank_bottom_z + propellant_kg * self._half_h_per_kg)
            total += propellant_kg
        return moment / total

    def com_drain_rate_body_m_s(
        self, propellant_kg: float, propellant_rate_kg_s: float, com_body_m: np.ndarray
    ) -> np.ndarray:
        """d(com)/dt from draining: d(m z_c)/dm = z_top, so dc/dt = m_dot (z_top - c) / M."""
        if propellant_kg <= 0.0 or propellant_rate_kg_s == 0.0:
            return np.zeros(3)
        tank = self.profile.propellant.tank
        top = tank.bottom_z_m + propellant_kg / (
            self.propellant_density_kg_m3 * np.pi * tank.radius_m**2
        )
        total = self.dry_mass_kg + propellant_kg
        return np.array([0.0, 0.0, propellant_rate_kg_s * (top - com_body_m[2]) / total])

    # --- resting on the ground ----------------------------------------------------------------
    def rest_leg_angle(self, propellant_kg: float) -> float:
        """Static leg angle standing upright with the feet free to slide.

        k (q - q0) = (N - m_leg g / 2) L sin q with N = M g / 4 at each foot.
        """
        lg = self.legs
        g = self.gravity_m_s2
        normal = (self.dry_mass_kg + propellant_kg) * g / N_LEGS

        def residual(q: float) -> float:
            load = (normal - 0.5 * lg.mass_kg * g) * lg.length_m * np.sin(q)
            return lg.spring_n_m_per_rad * (q - lg.deploy_rad) - load

        if residual(lg.max_rad) <= 0.0:
            return lg.max_rad  # resting on the stops
        return float(brentq(residual, lg.deploy_rad, lg.max_rad, xtol=1e-14))

    def rest_com_height_m(self, propellant_kg: float) -> float:
        """Height of the composite centre of mass above the ground when resting upright."""
        return self._com_height_at(propellant_kg, self.rest_leg_angle(propellant_kg))

    def rest_com_height_band_m(self, propellant_kg: float, friction: float) -> tuple[float, float]:
        """Lowest and highest centre of mass height at which friction can hold the vehicle.

        With friction the rest is not unique: a foot can stop sliding anywhere its ground force
        stays in the friction cone, |H| <= mu N, H acting at the contact point (a lever of
        L cos q + r_foot about the hinge). Upright and symmetric, the spring balances
        k (q - q0) = (N - m_leg g / 2) L sin q +- mu N (L cos q + r_foot).
        """
        lg = self.legs
        g = self.gravity_m_s2
        normal = (self.dry_mass_kg + propellant_kg) * g / N_LEGS
        heights = []
        for sign in (1.0, -1.0):  # friction helping the spring, then against it

            def residual(q: float, sign: float = sign) -> float:
                load = (normal - 0.5 * lg.mass_kg * g) * lg.length_m * np.sin(q)
                grip = friction * normal * (lg.length_m * np.cos(q) + lg.foot_radius_m)
                return lg.spring_n_m_per_rad * (q - lg.deploy_rad) - load + sign * grip

            lo = lg.min_rad
            if residual(lo) > 0.0:
                q = lo
            elif residual(lg.max_rad) < 0.0:
                q = lg.max_rad
            else:
                q = float(brentq(residual, lo, lg.max_rad, xtol=1e-14))
            heights.append(self._com_height_at(propellant_kg, q))
        return min(heights), max(heights)

    def _com_height_at(self, propellant_kg: float, q_rad: float) -> float:
        q = np.full(N_LEGS, q_rad)
        foot_bottom_z = self.legs.foot_centres_body_m(q)[:, 2].min() - self.legs.foot_radius_m
        return float(self.com_body_m(propellant_kg, q)[2] - foot_bottom_z)

    def default_rest_propellant_kg(self) -> float:
        """The planned reserve: (1 - lambda) m_prop,0."""
        return (1.0 - self.profile.guidance.max_propellant_fraction) * self.initial_propellant_kg

    # --- thrusters ----------------------------------------------------------------------------
    @property
    def thruster_positions_body_m(self) -> np.ndarray:
        return self.profile.thrusters.positions_body_m

    @property
    def thruster_directions_body(self) -> np.ndarray:
        return self.profile.thrusters.directions_body
