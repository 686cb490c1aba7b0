"""The simulator plant the sim node drives: one :meth:`LanderPlant.step` per published state.

Per physics step (``physics_hz``, a whole multiple of ``publish_hz``):

1. the thrusts last accepted by :meth:`LanderPlant.apply_command` (already clipped by the
   profile's rule) are held over the step (zero-order hold) until the next command; they drop to
   zero when the tank is empty. When a command is too old to fly is the simulator node's call,
   made with :func:`command_expired` once per publish tick;
2. propellant burns in simulation time, dm = alpha * sum(T_i) * dt (the step in which the tank
   runs dry is cut to the propellant left), and the engine's propellant nodes are rewritten so
   its composite mass, centre of mass and inertia follow the tank model;
3. the thrust forces at kappa_i (relative to O_b) and the wind forces on every triangle are
   summed to one force and one torque about the shell's centre of mass and applied once;
4. each leg joint gets its spring-damper torque; the engine steps; contacts are read and the
   episode judge (:mod:`lander_sim.outcome`) is updated.

``VehicleState.pos_world_m`` is the true composite centre of mass; ``vel_world_m_s`` its time
derivative: the mass-weighted velocity of the parts plus the drift of the centre of mass inside
the body as the tank drains.
"""

from __future__ import annotations

import math

import numpy as np

from lander_core import rotations
from lander_core.profile import VehicleProfile
from lander_core.scenario import EpisodeLimits, Scenario, WindProfile
from lander_core.types import FlightPhase, Outcome, ThrustCommand, VehicleState
from lander_core.validate import ConfigError
from lander_sim.config import SimConfig
from lander_sim.mesh import cached_ovoid_obj
from lander_sim.outcome import EpisodeJudge, EpisodeResult
from lander_sim.pybullet_plant import PybulletWorld, RawState
from lander_sim.vehicle import N_LEGS, VehicleModel
from lander_sim.wind import AeroMesh, AeroModel

#: Explicit-integration limits for the leg spring-damper at the physics step (see
#: :func:`check_leg_stability`).
MAX_LEG_DAMPING_STEP = 1.0  # c dt / I_hinge
MAX_LEG_SPRING_STEP = 0.5  # sqrt(k / I_hinge) dt


def command_expired(arrival_t_s: float, t_s: float, timeout_s: float) -> bool:
    """True when a command that arrived at simulation time ``arrival_t_s`` is too old to be
    applied at ``t_s``: more than ``timeout_s`` has passed (``timeout_s`` 0: never too old)."""
    return timeout_s > 0.0 and t_s - arrival_t_s > timeout_s


def check_leg_stability(model: VehicleModel, physics_dt_s: float) -> None:
    """The leg torque is explicit in the engine's semi-implicit Euler step: a swinging leg stays
    stable and non-oscillating only if c dt / I < 1 and sqrt(k / I) dt < 0.5 (I: a leg about its
    hinge). Raise ConfigError naming the profile field otherwise."""
    legs = model.legs
    inertia = legs.inertia_about_hinge_kg_m2
    damping_step = legs.damper_n_m_s_per_rad * physics_dt_s / inertia
    if damping_step >= MAX_LEG_DAMPING_STEP:
        raise ConfigError(
            f"profile {model.profile.name!r}.legs.damper_n_m_s_per_rad: "
            f"{legs.damper_n_m_s_per_rad:g} is too stiff for physics_hz {1 / physics_dt_s:g} "
            f"(c dt / I = {damping_step:.2f} >= {MAX_LEG_DAMPING_STEP}; I = {inertia:.1f} kg m^2)"
        )
    spring_step = math.sqrt(legs.spring_n_m_per_rad / inertia) * physics_dt_s
    if spring_step >= MAX_LEG_SPRING_STEP:
        raise ConfigError(
            f"profile {model.profile.name!r}.legs.spring_n_m_per_rad: "
            f"{legs.spring_n_m_per_rad:g} is too stiff for physics_hz {1 / physics_dt_s:g} "
            f"(omega dt = {spring_step:.2f} >= {MAX_LEG_SPRING_STEP})"
        )


def plant_for_scenario(
    profile: VehicleProfile,
    scenario: Scenario,
    *,
    config: SimConfig | None = None,
    gui: bool = False,
) -> LanderPlant:
    """The plant of ``scenario`` for a vehicle believed to be ``profile``: its wind and limits,
    and the vehicle of ``scenario.plant`` (dry mass and thrust errors; nominal: ``profile``)."""
    error = scenario.plant
    return LanderPlant(
        error.plant_profile(profile),
        scenario.wind,
        scenario.episode,
        config=config,
        gui=gui,
        thrust_scale=error.thrust_scale,
    )


class LanderPlant:
    """The vehicle of a profile in a wind, judged by an episode's limits."""

    def __init__(
        self,
        profile: VehicleProfile,
        wind: WindProfile,
        episode_limits: EpisodeLimits,
        *,
        config: SimConfig | None = None,
        gui: bool = False,
        thrust_scale: float = 1.0,
    ) -> None:
        self.config = config or SimConfig()
        self.profile = profile
        self.wind = wind
        self.limits = episode_limits
        self.model = VehicleModel.from_profile(profile)
        check_leg_stability(self.model, self.config.physics_dt_s)
        b = profile.body
        obj_path, body_mesh = cached_ovoid_obj(self.model.shape, b.mesh_rings, b.mesh_segments)
        self.body_obj_path = obj_path
        leg_mesh = self.model.leg_mesh
        self.aero_mesh = AeroMesh(
            body_mesh.centres_m,
            body_mesh.area_vectors_m2,
            leg_mesh.centres_m,
            leg_mesh.area_vectors_m2,
        )
        self._aero = AeroModel(
            self.aero_mesh,
            wind,
            profile.aero,
            self.model.legs.hinges_body_m,
            self.model.shell.com_m,
            self.model.legs.frames_body,
        )
        self._world = PybulletWorld(
            self.model,
            str(obj_path),
            physics_dt_s=self.config.physics_dt_s,
            solver_iterations=self.config.solver_iterations,
            contact_friction=self.config.contact_friction,
            gui=gui,
        )
        # thrust wrench in the body frame per newton of each thruster, about the shell's com
        arms = self.model.thruster_positions_body_m - self.model.shell.com_m
        dirs = self.model.thruster_directions_body
        self._force_per_n = dirs.T.copy()  # (3, 8)
        self._torque_per_n = np.cross(arms, dirs).T.copy()  # (3, 8)
        self._clip = profile.thrusters.clip
        #: delivered / set thrust of every thruster (``Scenario.plant``); burns what it delivers
        self._thrust_scale = float(thrust_scale)
        self._alpha_kg_per_n_s = profile.propellant.alpha_kg_per_n_s
        self._dt = self.config.physics_dt_s
        self._substeps = self.config.substeps
        self._ready = False

    # --- episode ------------------------------------------------------------------------------
    def reset(
        self,
        initial_pos_world_m: np.ndarray,
        initial_vel_world_m_s: np.ndarray,
        target_pos_world_m: np.ndarray,
        *,
        initial_propellant_kg: float | None = None,
        rest_propellant_kg: float | None = None,
        q_world_body: np.ndarray | None = None,
    ) -> VehicleState:
        """Start an episode: the composite centre of mass at ``initial_pos_world_m``, upright
        (or ``q_world_body``), legs deployed, the tank at ``initial_propellant_kg`` (default
        m_prop,0), thrust off. The ground is placed so that the vehicle at rest with
        ``rest_propellant_kg`` (default: the config's fraction, or the planned reserve) has its
        centre of mass at ``target_pos_world_m``. Returns the state at tick 0 (phase WAITING).
        """
        r0 = _finite_vector("initial_pos_world_m", initial_pos_world_m)
        v0 = _finite_vector("initial_vel_world_m_s", initial_vel_world_m_s)
        target = _finite_vector("target_pos_world_m", target_pos_world_m)
        m = self.model
        prop0 = (
            m.initial_propellant_kg
            if initial_propellant_kg is None
            else float(initial_propellant_kg)
        )
        if not 0.0 <= prop0 <= m.initial_propellant_kg * (1 + 1e-12):
            raise ValueError(
                f"reset: initial_propellant_kg must be in [0, "
                f"{m.initial_propellant_kg:g}], got {prop0!r}"
            )
        if rest_propellant_kg is None:
            frac = self.config.rest_propellant_fraction
            rest = (
                m.default_rest_propellant_kg() if frac is None else frac * m.initial_propellant_kg
            )
        else:
            rest = float(rest_propellant_kg)
            if not 0.0 <= rest <= m.initial_propellant_kg:
                raise ValueError(
                    f"reset: rest_propellant_kg must be in [0, "
                    f"{m.initial_propellant_kg:g}], got {rest!r}"
                )
        q = np.array([0.0, 0.0, 0.0, 1.0]) if q_world_body is None else _unit_quat(q_world_body)
        self.rest_propellant_kg = rest
        self.ground_z_m = float(target[2] - m.rest_com_height_m(rest))
        self.target_pos_world_m = target
        legs_q = np.full(N_LEGS, m.legs.deploy_rad)
        rot = rotations.matrix(q)
        o_body = r0 - rot @ m.com_body_m(prop0, legs_q)
        self._world.reset(o_body, q, v0, legs_q, self.ground_z_m, target[:2])
        self._initial_propellant_kg = prop0
        self._propellant_kg = prop0
        self._world.set_propellant_nodes(*m.propellant_nodes(prop0))
        self._held_n = np.zeros(8)
        self._effective_n = np.zeros(8)
        self._steps = 0
        self._tick = 0
        self._judge = EpisodeJudge(
            self.limits, target, prop0, settle_hold_s=self.config.settle_hold_s
        )
        self._raw = self._world.read()
        self._contacts = ((False,) * N_LEGS, False)
        self._ready = True
        self._state = self._make_state(FlightPhase.WAITING)
        return self._state

    def apply_command(self, upper_n: np.ndarray, lower_n: np.ndarray) -> ThrustCommand:
        """Clip the eight requested thrusts by the profile's rule and hold them from the next
        physics step on. Raises ValueError (naming the entry) for a non-finite or misshapen
        request, which then never reaches the physics. Returns what will be applied."""
        self._require_reset()
        upper = _thrusts("upper_n", upper_n)
        lower = _thrusts("lower_n", lower_n)
        applied = self._clip.apply(np.concatenate([upper, lower]))
        self._held_n = applied
        return ThrustCommand(
            upper_n=applied[:4].copy(),
            lower_n=applied[4:].copy(),
            tick=self._tick,
            state_tick=self._tick,
            t_s=self.t_s,
        )

    def step(self) -> VehicleState:
        """Advance one publish tick (``physics_hz / publish_hz`` physics steps)."""
        self._require_reset()
        for _ in range(self._substeps):
            self._physics_step()
        self._tick += 1
        self._state = self._make_state(self._judge.phase)
        return self._state

    # --- read-only views ----------------------------------------------------------------------
    @property
    def state(self) -> VehicleState:
        self._require_reset()
        return self._state

    def abort(self, reason: str, outcome: Outcome = Outcome.ABORTED) -> EpisodeResult:
        """End the running episode from outside (a reset before it ended, a stopped node, no
        commands) with ``outcome`` and ``reason`` (:meth:`EpisodeJudge.abort`)."""
        self._require_reset()
        return self._judge.abort(self.t_s, reason, outcome)

    @property
    def outcome(self) -> EpisodeResult:
        self._require_reset()
        return self._judge.result

    @property
    def tick(self) -> int:
        return self._tick

    @property
    def t_s(self) -> float:
        return self._steps * self._dt

    @property
    def propellant_kg(self) -> float:
        return self._propellant_kg

    @property
    def effective_thrust_n(self) -> np.ndarray:
        """(8,) thrusts applied in the last physics step (zero when the tank is empty)."""
        return self._effective_n.copy()

    @property
    def world(self) -> PybulletWorld:
        """The engine adapter, for diagnostics and tests."""
        return self._world

    def render_frame(self, width: int | None = None, height: int | None = None) -> np.ndarray:
        """An off-screen RGB image (height, width, 3) uint8 looking at the vehicle."""
        self._require_reset()
        cfg = self.config
        return self._world.render(
            width or cfg.render_width_px,
            height or cfg.render_height_px,
            self._state.pos_world_m,
            cfg.camera_distance_m,
            cfg.camera_yaw_deg,
            cfg.camera_pitch_deg,
        )

    def close(self) -> None:
        self._world.close()

    def __enter__(self) -> LanderPlant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- internals ----------------------------------------------------------------------------
    def _require_reset(self) -> None:
        if not self._ready:
            raise RuntimeError("LanderPlant: call reset() before stepping or commanding")

    def _thrust_in_effect(self) -> np.ndarray:
        if self._propellant_kg <= 0.0:
            return np.zeros(8)
        return self._held_n if self._thrust_scale == 1.0 else self._held_n * self._thrust_scale

    def _physics_step(self) -> None:
        raw = self._raw
        thrust = self._thrust_in_effect()
        burn = self._alpha_kg_per_n_s * float(thrust.sum()) * self._dt
        if burn > 0.0:
            if burn >= self._propellant_kg:  # runs dry within this step: cut the impulse
                thrust = thrust * (self._propellant_kg / burn)
                burn = self._propellant_kg
            self._propellant_kg = max(self._propellant_kg - burn, 0.0)
            self._world.set_propellant_nodes(*self.model.propellant_nodes(self._propellant_kg))
        self._effective_n = thrust
        rot = raw.rot_world_body
        force = rot @ (self._force_per_n @ thrust)
        torque = rot @ (self._torque_per_n @ thrust)
        if self.config.aero_enabled:
            self._aero.set_legs(raw.leg_q_rad)
            f_air, t_air = self._aero_wrench(raw)
            force = force + f_air
            torque = torque + t_air
        legs = self.model.legs
        leg_torque = (
            -legs.spring_n_m_per_rad * (raw.leg_q_rad - legs.deploy_rad)
            - legs.damper_n_m_s_per_rad * raw.leg_q_dot_rad_s
        )
        self._world.apply(force, torque, raw.base_pos_world_m, leg_torque)
        self._world.step()
        self._steps += 1
        self._raw = raw = self._world.read()
        self._contacts = feet, body = self._world.contacts()
        pos, vel, _ = self._composite(raw)
        self._judge.update(self.t_s, pos, vel, _tilt_deg(raw), feet, body, self._propellant_kg)

    def _aero_wrench(self, raw: RawState) -> tuple[np.ndarray, np.ndarray]:
        """Wind force and torque about the shell's centre of mass (the base), world frame."""
        return self._aero.wrench_world(
            raw.rot_world_body, raw.base_pos_world_m, raw.base_vel_world_m_s, raw.omega_world_rad_s
        )

    def _composite(self, raw: RawState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos_world, vel_world, com_body) of the composite centre of mass."""
        m = self.model
        rot = raw.rot_world_body
        com_body = m.com_body_m(self._propellant_kg, raw.leg_q_rad)
        arm = rot @ (com_body - m.shell.com_m)
        pos = raw.base_pos_world_m + arm
        total = m.dry_mass_kg + self._propellant_kg
        rel_body = (
            m.legs.mass_kg
            / total
            * m.legs.com_rate_sum_body_m_s(raw.leg_q_rad, raw.leg_q_dot_rad_s)
        )
        if self._propellant_kg > 0.0:
            mass_rate_kg_s = -self._alpha_kg_per_n_s * float(self._effective_n.sum())
            rel_body = rel_body + m.com_drain_rate_body_m_s(
                self._propellant_kg, mass_rate_kg_s, com_body
            )
        spin = rotations.cross(raw.omega_world_rad_s, arm)
        vel = raw.base_vel_world_m_s + spin + rot @ rel_body
        return pos, vel, com_body

    def _make_state(self, phase: FlightPhase) -> VehicleState:
        raw = self._raw
        pos, vel, com_body = self._composite(raw)
        feet, _ = self._contacts
        return VehicleState(
            t_s=self.t_s, tick=self._tick, pos_world_m=pos, vel_world_m_s=vel,
            q_world_body=raw.q_world_body.copy(), omega_world_rad_s=raw.omega_world_rad_s.copy(),
            mass_kg=self.model.dry_mass_kg + self._propellant_kg, com_body_m=com_body,
            foot_contacts=feet, phase=phase,
        )  # fmt: skip


def _tilt_deg(raw: RawState) -> float:
    return math.degrees(math.acos(min(max(float(raw.rot_world_body[2, 2]), -1.0), 1.0)))


def _finite_vector(name: str, value: np.ndarray) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{name}: expected 3 numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be finite, got {arr.tolist()}")
    return arr.copy()


def _thrusts(name: str, value: np.ndarray) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"apply_command: {name} must be 4 numbers, got {value!r}") from exc
    if arr.shape != (4,):
        raise ValueError(f"apply_command: {name} must be 4 numbers, got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"apply_command: {name}[{i}] is {float(arr[i])}; thrusts must be finite "
            "(command rejected, the previous one is still held)"
        )
    return arr


def _unit_quat(q: np.ndarray) -> np.ndarray:
    arr = np.asarray(q, dtype=float)
    norm = float(np.linalg.norm(arr)) if arr.shape == (4,) else 0.0
    if not np.isfinite(norm) or abs(norm - 1.0) > 1e-6:
        raise ValueError(f"q_world_body: expected a unit quaternion (x, y, z, w), got {q!r}")
    return arr / norm
