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
"""

from __future__ import annotations

import math
import sys
from collections import OrderedDict

from lander_msgs.srv import PlanPath
from rclpy.node import Node

from lander_core.profile import VehicleProfile, load_profile
from lander_core.types import GuidanceStatus
from lander_core.validate import ConfigError, shown
from lander_guidance.search import GuidancePlanner, GuidanceResult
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
        self._planner = GuidancePlanner()
        self._profiles: OrderedDict[str, VehicleProfile] = OrderedDict()
        self._served = 0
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
        result = self._planner.plan(problem)
        fill_response(resp, result)
        self._served += 1
        if resp.success:
            resp.path.header.stamp = self.get_clock().now().to_msg()
            self._path_pub.publish(resp.path)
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


def main(args: list[str] | None = None) -> int:
    return run_node(GuidanceNode, "guidance_node", args)


if __name__ == "__main__":
    sys.exit(main())
