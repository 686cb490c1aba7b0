"""The pybullet side of the plant: the only module of the project that imports pybullet.

The vehicle is one multibody:

* base: the dry body shell (uniform solid ovoid, collision = convex hull of the cached OBJ);
  its link frame is O_b, its inertial frame the shell's centre of mass (identity orientation);
* links 0-3: the legs, on revolute joints at the hinges (limits from the profile; the default
  velocity motor is switched off and the spring-damper torque is applied every physics step);
  collision = the spherical foot only, so contact with a leg means a foot on the ground;
* links 4..: the lumped propellant nodes, fixed to the base on the tank axis, without collision
  shapes. Their masses and inertias are rewritten with ``changeDynamics`` as the tank drains, so
  the engine's own composite mass, centre of mass and inertia follow the analytic tank model
  (``lander_sim.mass.lump_propellant``). Nothing else moves the centre of mass.

pybullet reports a base's pose and velocity at its inertial frame; external forces are applied
in WORLD_FRAME at that point together with a WORLD_FRAME torque about it, so no base-frame or
link-frame convention of the engine is relied on.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
import pybullet
from scipy.spatial.transform import Rotation

from lander_sim.vehicle import N_LEGS, PAD_RADIUS_M, PAD_THICKNESS_M, VehicleModel

_GROUND_FRICTION = 1.0  # the contact uses the product with the vehicle's friction
_PAD_RADIUS_M = PAD_RADIUS_M
_PAD_THICKNESS_M = PAD_THICKNESS_M
_BODY_RGBA = (0.85, 0.85, 0.88, 1.0)
_LEG_RGBA = (0.25, 0.25, 0.3, 1.0)
_GROUND_RGBA = (0.55, 0.5, 0.42, 1.0)
_PAD_RGBA = (0.9, 0.45, 0.1, 1.0)
_CAMERA_FOV_DEG = 50.0
_CAMERA_NEAR_M = 0.1
_CAMERA_FAR_M = 2000.0


class RawState(NamedTuple):
    """One read of the engine: base inertial frame and leg joints."""

    base_pos_world_m: np.ndarray  # shell centre of mass
    q_world_body: np.ndarray  # (x, y, z, w)
    rot_world_body: np.ndarray  # (3, 3)
    base_vel_world_m_s: np.ndarray
    omega_world_rad_s: np.ndarray
    leg_q_rad: np.ndarray  # (4,)
    leg_q_dot_rad_s: np.ndarray  # (4,)


class PybulletWorld:
    """Builds the vehicle and the ground in a private physics client and steps them."""

    def __init__(
        self,
        model: VehicleModel,
        body_obj_path: str,
        *,
        physics_dt_s: float,
        solver_iterations: int,
        contact_friction: float,
        gui: bool = False,
    ) -> None:
        self._model = model
        self._cid = pybullet.connect(pybullet.GUI if gui else pybullet.DIRECT)
        self._client = c = _Client(self._cid)
        c.setPhysicsEngineParameter(
            fixedTimeStep=physics_dt_s,
            numSubSteps=0,
            numSolverIterations=solver_iterations,
            deterministicOverlappingPairs=1,
        )
        c.setTimeStep(physics_dt_s)
        c.setGravity(0.0, 0.0, -model.gravity_m_s2)
        self._ground, self._pad = self._build_ground()
        self.body_id = self._build_vehicle(body_obj_path, contact_friction)
        self.leg_links = list(range(N_LEGS))
        self.node_links = list(range(N_LEGS, N_LEGS + model.node_heights_m.shape[0]))
        self._shell_com_body = model.shell.com_m.copy()
        self._node_values: list[tuple | None] = [None] * len(self.node_links)

    # --- construction -------------------------------------------------------------------------
    def _build_ground(self) -> tuple[int, int]:
        c = self._client
        plane = c.createCollisionShape(pybullet.GEOM_PLANE)
        visual = c.createVisualShape(
            pybullet.GEOM_BOX,
            halfExtents=[500.0, 500.0, 0.05],
            visualFramePosition=[0.0, 0.0, -0.05],
            rgbaColor=_GROUND_RGBA,
        )
        ground = c.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=plane, baseVisualShapeIndex=visual
        )
        c.changeDynamics(ground, -1, lateralFriction=_GROUND_FRICTION, restitution=0.0)
        pad_visual = c.createVisualShape(
            pybullet.GEOM_CYLINDER,
            radius=_PAD_RADIUS_M,
            length=_PAD_THICKNESS_M,
            rgbaColor=_PAD_RGBA,
        )
        pad = c.createMultiBody(
            baseMass=0.0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=pad_visual
        )
        return ground, pad

    def _build_vehicle(self, body_obj_path: str, friction: float) -> int:
        c, m = self._client, self._model
        lg = m.legs
        body_col = c.createCollisionShape(pybullet.GEOM_MESH, fileName=body_obj_path)
        body_vis = c.createVisualShape(
            pybullet.GEOM_MESH, fileName=body_obj_path, rgbaColor=_BODY_RGBA
        )
        foot_col = c.createCollisionShape(
            pybullet.GEOM_SPHERE,
            radius=lg.foot_radius_m,
            collisionFramePosition=[0.0, 0.0, -lg.length_m],
        )
        leg_vis = c.createVisualShapeArray(
            shapeTypes=[pybullet.GEOM_BOX, pybullet.GEOM_SPHERE],
            halfExtents=[[0.5 * lg.thickness_m, 0.5 * lg.width_m, 0.5 * lg.length_m], [0, 0, 0]],
            radii=[0.0, lg.foot_radius_m],
            rgbaColors=[_LEG_RGBA, _LEG_RGBA],
            visualFramePositions=[[0.0, 0.0, -0.5 * lg.length_m], [0.0, 0.0, -lg.length_m]],
        )
        n_nodes = m.node_heights_m.shape[0]
        identity = [0.0, 0.0, 0.0, 1.0]
        leg_orns = [_quat_from_matrix(f) for f in lg.frames_body]
        body = c.createMultiBody(
            baseMass=m.shell.mass_kg,
            baseCollisionShapeIndex=body_col,
            baseVisualShapeIndex=body_vis,
            basePosition=[0.0, 0.0, 100.0],
            baseOrientation=identity,
            baseInertialFramePosition=m.shell.com_m.tolist(),
            baseInertialFrameOrientation=identity,
            linkMasses=[lg.mass_kg] * N_LEGS + [1.0] * n_nodes,
            linkCollisionShapeIndices=[foot_col] * N_LEGS + [-1] * n_nodes,
            linkVisualShapeIndices=[leg_vis] * N_LEGS + [-1] * n_nodes,
            linkPositions=[h.tolist() for h in lg.hinges_body_m]
            + [[0.0, 0.0, float(z)] for z in m.node_heights_m],
            linkOrientations=leg_orns + [identity] * n_nodes,
            linkInertialFramePositions=[[0.0, 0.0, -0.5 * lg.length_m]] * N_LEGS
            + [[0.0, 0.0, 0.0]] * n_nodes,
            linkInertialFrameOrientations=[identity] * (N_LEGS + n_nodes),
            linkParentIndices=[0] * (N_LEGS + n_nodes),
            linkJointTypes=[pybullet.JOINT_REVOLUTE] * N_LEGS + [pybullet.JOINT_FIXED] * n_nodes,
            linkJointAxis=[[0.0, -1.0, 0.0]] * N_LEGS + [[0.0, 0.0, 1.0]] * n_nodes,
        )
        shell_i = np.diag(m.shell.inertia_kg_m2)
        c.changeDynamics(body, -1, localInertiaDiagonal=shell_i.tolist())
        leg_i = lg.local_inertia_diagonal_kg_m2
        for link in range(-1, N_LEGS + n_nodes):
            c.changeDynamics(
                body,
                link,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                lateralFriction=friction,
                spinningFriction=0.0,
                rollingFriction=0.0,
                restitution=0.0,
            )
        for leg in range(N_LEGS):
            c.changeDynamics(
                body,
                leg,
                localInertiaDiagonal=leg_i.tolist(),
                jointLowerLimit=lg.min_rad,
                jointUpperLimit=lg.max_rad,
            )
        c.setJointMotorControlArray(
            body, list(range(N_LEGS)), pybullet.VELOCITY_CONTROL, forces=[0.0] * N_LEGS
        )
        return body

    # --- episode ------------------------------------------------------------------------------
    def reset(
        self,
        o_body_world_m: np.ndarray,
        q_world_body: np.ndarray,
        vel_world_m_s: np.ndarray,
        leg_q_rad: np.ndarray,
        ground_z_m: float,
        target_xy_m: np.ndarray,
    ) -> None:
        c = self._client
        rot = np.array(c.getMatrixFromQuaternion(q_world_body)).reshape(3, 3)
        base_pos = np.asarray(o_body_world_m) + rot @ self._shell_com_body
        c.resetBasePositionAndOrientation(self.body_id, base_pos.tolist(), list(q_world_body))
        c.resetBaseVelocity(self.body_id, list(vel_world_m_s), [0.0, 0.0, 0.0])
        for leg in range(N_LEGS):
            c.resetJointState(self.body_id, leg, float(leg_q_rad[leg]), 0.0)
        c.resetBasePositionAndOrientation(self._ground, [0.0, 0.0, ground_z_m], [0, 0, 0, 1])
        c.resetBasePositionAndOrientation(
            self._pad,
            [
                float(target_xy_m[0]),
                float(target_xy_m[1]),
                ground_z_m + 0.5 * _PAD_THICKNESS_M + 1e-3,
            ],
            [0, 0, 0, 1],
        )

    def set_propellant_nodes(
        self, masses_kg: list[float], inertia_kg_m2: list[list[float]]
    ) -> None:
        """Rewrite the propellant nodes' masses and inertia diagonals (lists, one per node)."""
        change, body, last = self._client.changeDynamics, self.body_id, self._node_values
        for k, (link, mass, inertia) in enumerate(
            zip(self.node_links, masses_kg, inertia_kg_m2, strict=True)
        ):
            if last[k] != (mass, inertia):  # only the nodes around the free surface change
                change(body, link, mass=mass, localInertiaDiagonal=inertia)
                last[k] = (mass, inertia)

    # --- stepping -----------------------------------------------------------------------------
    def read(self) -> RawState:
        c, b = self._client, self.body_id
        pos, orn = c.getBasePositionAndOrientation(b)
        vel, omega = c.getBaseVelocity(b)
        j0, j1, j2, j3 = c.getJointStates(b, self.leg_links)
        flat = np.array(
            pos + orn + vel + omega + c.getMatrixFromQuaternion(orn)
            + (j0[0], j1[0], j2[0], j3[0], j0[1], j1[1], j2[1], j3[1])
        )  # fmt: skip
        return RawState(
            base_pos_world_m=flat[0:3],
            q_world_body=flat[3:7],
            rot_world_body=flat[13:22].reshape(3, 3),
            base_vel_world_m_s=flat[7:10],
            omega_world_rad_s=flat[10:13],
            leg_q_rad=flat[22:26],
            leg_q_dot_rad_s=flat[26:30],
        )

    def apply(
        self,
        force_world_n: np.ndarray,
        torque_world_n_m: np.ndarray,
        base_pos_world_m: np.ndarray,
        leg_torques_n_m: np.ndarray,
    ) -> None:
        """Apply a wrench at the base's centre of mass and the leg joint torques for one step."""
        c, b = self._client, self.body_id
        c.applyExternalForce(
            b, -1, force_world_n.tolist(), base_pos_world_m.tolist(), pybullet.WORLD_FRAME
        )
        c.applyExternalTorque(b, -1, torque_world_n_m.tolist(), pybullet.WORLD_FRAME)
        c.setJointMotorControlArray(
            b, self.leg_links, pybullet.TORQUE_CONTROL, forces=leg_torques_n_m.tolist()
        )

    def step(self) -> None:
        self._client.stepSimulation()

    def contacts(self) -> tuple[tuple[bool, bool, bool, bool], bool]:
        """(feet in contact with the ground, body shell in contact with the ground)."""
        feet = [False] * N_LEGS
        body = False
        for point in self._client.getContactPoints(self.body_id, self._ground):
            link = point[3]
            if link < 0:
                body = True
            elif link < N_LEGS:
                feet[link] = True
        return (feet[0], feet[1], feet[2], feet[3]), body

    # --- inspection (tests, diagnostics) ------------------------------------------------------
    def engine_mass_properties(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """What the engine holds: total mass, composite centre of mass (world), inertia about it
        (world axes), and the body rotation; from getDynamicsInfo and getLinkState of every link.
        """
        c, b = self._client, self.body_id
        pos, orn = c.getBasePositionAndOrientation(b)
        masses, coms, inertias = [], [], []
        links = [-1, *range(c.getNumJoints(b))]
        for link in links:
            info = c.getDynamicsInfo(b, link)
            if link < 0:
                com, frame_orn = np.array(pos), orn
            else:
                state = c.getLinkState(b, link, computeForwardKinematics=1)
                com, frame_orn = np.array(state[0]), state[1]  # inertial frame
            rot = np.array(c.getMatrixFromQuaternion(frame_orn)).reshape(3, 3)
            masses.append(info[0])
            coms.append(com)
            inertias.append(rot @ np.diag(info[2]) @ rot.T)
        m = np.array(masses)
        total = float(m.sum())
        com = (m[:, None] * np.array(coms)).sum(axis=0) / total
        inertia = np.zeros((3, 3))
        for mi, ci, ii in zip(m, coms, inertias, strict=True):
            d = ci - com
            inertia += ii + mi * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        rot_body = np.array(c.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return total, com, inertia, rot_body

    def engine_momenta(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Linear momentum, angular momentum about the composite centre of mass (world) and that
        centre, summed over every link from the engine's own link states."""
        c, b = self._client, self.body_id
        pos, orn = c.getBasePositionAndOrientation(b)
        vel, omega = c.getBaseVelocity(b)
        rows = [(c.getDynamicsInfo(b, -1), np.array(pos), orn, np.array(vel), np.array(omega))]
        for link in range(c.getNumJoints(b)):
            st = c.getLinkState(b, link, computeLinkVelocity=1, computeForwardKinematics=1)
            rows.append(
                (
                    c.getDynamicsInfo(b, link),
                    np.array(st[0]),
                    st[1],
                    np.array(st[6]),
                    np.array(st[7]),
                )
            )
        m = np.array([r[0][0] for r in rows])
        x = np.array([r[1] for r in rows])
        v = np.array([r[3] for r in rows])
        com = (m[:, None] * x).sum(axis=0) / m.sum()
        momentum = (m[:, None] * v).sum(axis=0)
        v_com = momentum / m.sum()
        ang = np.zeros(3)
        for (info, xi, orn_i, vi, wi), mi in zip(rows, m, strict=True):
            rot = np.array(c.getMatrixFromQuaternion(orn_i)).reshape(3, 3)
            ang += rot @ np.diag(info[2]) @ rot.T @ wi + mi * np.cross(xi - com, vi - v_com)
        return momentum, ang, com

    def foot_positions_world_m(self) -> np.ndarray:
        """(4, 3) foot sphere centres, from the engine's link frames."""
        out = []
        for leg in self.leg_links:
            state = self._client.getLinkState(self.body_id, leg, computeForwardKinematics=1)
            rot = np.array(self._client.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            out.append(np.array(state[4]) + rot @ np.array([0.0, 0.0, -self._model.legs.length_m]))
        return np.array(out)

    # --- rendering ----------------------------------------------------------------------------
    def render(
        self,
        width: int,
        height: int,
        target_world_m: np.ndarray,
        distance_m: float,
        yaw_deg: float,
        pitch_deg: float,
    ) -> np.ndarray:
        c = self._client
        view = c.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=list(map(float, target_world_m)),
            distance=distance_m,
            yaw=yaw_deg,
            pitch=pitch_deg,
            roll=0.0,
            upAxisIndex=2,
        )
        proj = c.computeProjectionMatrixFOV(
            fov=_CAMERA_FOV_DEG, aspect=width / height, nearVal=_CAMERA_NEAR_M, farVal=_CAMERA_FAR_M
        )
        _, _, rgba, _, _ = c.getCameraImage(
            width,
            height,
            viewMatrix=view,
            projectionMatrix=proj,
            renderer=pybullet.ER_TINY_RENDERER,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3].copy()

    def close(self) -> None:
        if self._cid is not None:
            pybullet.disconnect(physicsClientId=self._cid)
            self._cid = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # interpreter shutdown: pybullet may already be gone
            pass


class _Client:
    """pybullet's functions bound to one physics client (bound once: the per-call attribute
    lookup of ``pybullet_utils.bullet_client`` costs more than many of the calls themselves)."""

    def __init__(self, client_id: int) -> None:
        self._id = client_id

    def __getattr__(self, name: str):
        attr = getattr(pybullet, name)
        if callable(attr):
            attr = functools.partial(attr, physicsClientId=self._id)
        self.__dict__[name] = attr  # cache: later lookups bypass __getattr__
        return attr


def _quat_from_matrix(rot: np.ndarray) -> list[float]:
    """(x, y, z, w) of a rotation matrix."""
    return Rotation.from_matrix(rot).as_quat().tolist()
