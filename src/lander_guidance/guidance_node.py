"""``guidance_node``: serves fuel-optimal paths on ``/lander/plan_path`` and latches each one.

Thin wiring around :class:`lander_guidance.search.GuidancePlanner`: a request becomes a
:class:`~lander_core.problem.GuidanceProblem` (``convert.request_to_problem``, which fills what the
request leaves at zero), the planner (which keeps its built cvxpy problems between requests)
solves it, and the answer goes back as a ``PlanPath`` response. Every served path
is also published once on ``/lander/guidance/path`` (TRANSIENT_LOCAL) so recordings contain it. A
bad request answers ``success = false`` with the reason; the node keeps serving, whatever the
request holds (a profile file that is malformed, too large or not text is a named error too).

Parameter ``run_token`` (``config/nodes/run.yaml``): when set, a request that does not carry the
same token is refused (see :mod:`lander_msgs_py.rosenv`); empty, every request is served.

Re-plans (``replan = true``): served by :class:`lander_guidance.replan.PathService` from the
request's state (``initial_position``, ``initial_velocity``, ``initial_mass_kg``) with
``time_to_go_s`` left on the path in force, warm (a release plan asked with ``prepare_replan``
set the re-planner up). Every path served gets the next ``path_id`` of this node and echoes the
request's ``episode`` and ``start_time_s``; the response and the path carry the CPU time of the
request. Requests are answered one at a time in the order they arrive (one service callback,
the node's single-threaded executor), whichever client sent them.
"""

from __future__ import annotations

import math
import sys
from collections import OrderedDict

import numpy as np
from lander_msgs.srv import PlanPath
from rclpy.node import Node

from lander_core.profile import VehicleProfile, load_profile
from lander_core.types import GuidanceStatus
from lander_core.validate import ConfigError, shown
from lander_guidance.replan import FlightState, PathService
from lander_guidance.search import GuidanceResult
from lander_msgs_py import rosenv, topics
from lander_msgs_py.convert import path_to_msg, request_to_problem
from lander_msgs_py.node_main import run_node
from lander_msgs_py.params import declare_from_file

#: Vehicle profiles kept read between requests (the least recently used one is dropped).
MAX_CACHED_PROFILES = 8


def fill_response(resp: PlanPath.Response, result: GuidanceResult) -> PlanPath.Response:
    resp.success = bool(result.ok and result.path is not None)
    resp.status = int(result.status)
    resp.message = result.reason or result.status.label
    if result.path is not None:
        resp.path = path_to_msg(result.path)
    else:
        resp.path.status = int(result.status)
        resp.path.message = resp.message
    resp.solve_time_s = float(result.solve_time_s)
    resp.solver_time_s = float(result.solver_time_s)
    resp.n_solves = int(result.n_solves)
    resp.lossless_gap = float(result.lossless_gap)
    resp.miss_distance_m = float(result.miss_distance_m)
    resp.solver = result.solver
    return resp


class GuidanceNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("guidance_node", **kwargs)
        params = declare_from_file(self, rosenv.RUN_PARAMETERS)
        self._run_token = params[rosenv.RUN_TOKEN_PARAMETER]
        self._paths = PathService()
        self._profiles: OrderedDict[str, VehicleProfile] = OrderedDict()
        self._served = 0
        self._path_id = 0  # the id of the latest path served
        self._path_pub = topics.publisher(self, topics.PATH)
        self._service = topics.server(self, topics.PLAN_PATH, self._on_plan)

    def _profile(self, name: str) -> VehicleProfile:
        """A vehicle profile, read once per name (a few names kept); raises ConfigError."""
        if name in self._profiles:
            self._profiles.move_to_end(name)
        else:
            self._profiles[name] = load_profile(name)
            while len(self._profiles) > MAX_CACHED_PROFILES:
                self._profiles.popitem(last=False)
        return self._profiles[name]

    def _refuse(self, resp: PlanPath.Response, reason: str) -> PlanPath.Response:
        resp.success = False
        resp.status = int(GuidanceStatus.INVALID_REQUEST)
        resp.message = reason
        resp.path.status = resp.status
        resp.path.message = reason
        self.get_logger().warning(f"refused a plan request: {reason}")
        return resp

    def _on_plan(self, req: PlanPath.Request, resp: PlanPath.Response) -> PlanPath.Response:
        refusal = rosenv.token_refusal(self._run_token, req.run_token)
        if refusal:
            return self._refuse(resp, refusal)
        try:
            problem = request_to_problem(req, profile_loader=self._profile)
        except ConfigError as exc:
            return self._refuse(resp, f"profile: {exc}")
        except Exception as exc:  # noqa: BLE001 - no request may take the service down
            return self._refuse(resp, f"request: {type(exc).__name__}: {shown(str(exc), 200)}")
        if req.replan:
            state = FlightState(
                problem.initial_pos_m, problem.initial_vel_m_s, float(req.initial_mass_kg)
            )
            served = self._paths.replan(
                problem, state, float(req.time_to_go_s), _vector(req.initial_thrust_accel)
            )
        else:
            served = self._paths.plan(problem, prepare_replan=bool(req.prepare_replan))
        result = served.result
        fill_response(resp, result)
        resp.cpu_time_s = float(served.cpu_time_s)
        self._served += 1
        if resp.success:
            self._path_id += 1
            path = resp.path
            path.path_id, path.episode = self._path_id, int(req.episode)
            path.start_time_s, path.replan = float(req.start_time_s), bool(req.replan)
            path.cpu_time_s = float(served.cpu_time_s)
            path.header.stamp = self.get_clock().now().to_msg()
            self._path_pub.publish(path)
            if req.replan:
                self.get_logger().debug(
                    f"re-plan {self._path_id} (episode {req.episode}, t {req.start_time_s:.2f} s):"
                    f" t_f {result.t_f_s:.2f} s, {result.n_solves} solves, CPU "
                    f"{1e3 * served.cpu_time_s:.1f} ms"
                )
                return resp
            self.get_logger().info(
                f"plan {self._served}: {result.status.label}, t_f {result.t_f_s:.2f} s, fuel "
                f"{result.fuel_kg:.1f} kg, {result.n_solves} solves in {result.solve_time_s:.3f} s"
                + (
                    f", miss {result.miss_distance_m:.2f} m"
                    if math.isfinite(result.miss_distance_m) and result.miss_distance_m > 1e-3
                    else ""
                )
            )
        else:
            self.get_logger().warning(f"plan {self._served} failed: {resp.message}")
        return resp


def _vector(v) -> np.ndarray | None:
    """A Vector3 as an array; None when all zero (not given)."""
    arr = np.array([v.x, v.y, v.z], dtype=float)
    return None if not np.any(arr) else arr


def main(args: list[str] | None = None) -> int:
    return run_node(GuidanceNode, "guidance_node", args)


if __name__ == "__main__":
    sys.exit(main())
