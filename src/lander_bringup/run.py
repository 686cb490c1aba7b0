"""``python bringup/run_all.py``: fly episodes of a scenario in the real node graph.

Starts the guidance, controller, simulator, recorder and the standard-message bridge (and, with
``--foxglove``, a Foxglove server) as separate processes on a run-specific ROS domain, waits
until they are connected, runs the episodes, stops every child, and prints a summary computed
from the recording. ``--fault`` injects faults on purpose (see ``lander_core.faults``). Exit
status: 0 every episode landed and every node ran to the end; 1 an episode did not land, or a
node stopped during the run (named); 2 usage or set-up error, or interrupted (SIGINT, SIGTERM).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from datetime import datetime
from pathlib import Path

from lander_bringup.cli import HelpFormatter, description
from lander_bringup.summary import (
    episode_summaries,
    print_run_notes,
    print_summary,
    run_notes,
    write_summary_json,
)
from lander_control.config import AllocationMethod, ReferenceMode
from lander_control.gnc import load_gnc
from lander_core import files
from lander_core.faults import FaultKind, GraphFaults, parse_faults
from lander_core.latency import FROM, LatencyModel, parse_latency
from lander_core.profile import DEFAULT_PROFILE, load_profile
from lander_core.scenario import DEFAULT_SCENARIO, TimeOfFlight, load_scenario
from lander_core.types import RunMode
from lander_core.validate import ConfigError
from lander_msgs_py import rosenv, topics

ROOT = Path(__file__).resolve().parents[2]

EXIT_LANDED, EXIT_FAILED, EXIT_SETUP = 0, 1, 2


def resolve_latency(spec: str | None, *, set_name: str | None = None) -> LatencyModel | None:
    """The command-age model ``--latency`` names; ``from:PATH`` is the chain of the ages
    measured step by step in a recording (a campaign folder: the recording of input set
    ``set_name`` in it). Raises ConfigError or ValueError naming the problem."""
    if not spec:
        return None
    kind, _, body = spec.partition(":")
    if kind != FROM:
        return parse_latency(spec, "--latency")
    from lander_analysis.recording import RecordingError
    from lander_analysis.timing import recorded_age_sequences

    path = Path(body).expanduser()
    if path.is_dir():
        if set_name is None:
            raise ValueError(f"--latency from:{body}: a folder needs an input set to pick from")
        path = path / f"{set_name}.mcap"
    try:
        return LatencyModel.from_sequences(recorded_age_sequences(path))
    except RecordingError as exc:
        raise ValueError(f"--latency from:{body}: {exc}") from exc


def tof_label(scenario) -> str:
    t_f = scenario.time_of_flight_s
    return "searched" if t_f is None else f"{t_f:g} s"


def run_settings(args, scenario) -> dict:
    """The run-level keys of the summary JSON that say which experiment it was."""
    model = getattr(args, "latency_model", None)
    return {
        "time_of_flight": args.tof,
        "t_f_guidance_fixed_s": scenario.time_of_flight_s,
        "latency": model.spec if model is not None else None,
        "latency_seed": args.latency_seed if model is not None else None,
        "clock": ("free" if args.free_clock else "barrier") if args.mode == "fast" else None,
        "fault_seed": args.fault_seed if getattr(args, "faults", ()) else None,
    }


def add_timing_options(p: argparse.ArgumentParser) -> None:
    """The options a run and a campaign share: time of flight and injected command age."""
    p.add_argument(
        "--tof",
        choices=TimeOfFlight.names(),
        default=files.node_parameters("common")["time_of_flight"],
        help="guidance time of flight: the scenario file's, the searched optimum, or the "
        "paper's (the scenario's paper.t_f_guidance_s)",
    )
    p.add_argument(
        "--latency",
        default=None,
        metavar="MODEL",
        help="injected command age, lockstep and fast mode: fixed:N, dist:AGE=WEIGHT,..., "
        "markov:FROM>TO=WEIGHT,... or from:RUN.mcap (the ages measured in a recording)",
    )
    p.add_argument(
        "--latency-seed",
        type=int,
        default=files.node_parameters("sim")["latency_seed"],
        help="seed of the injected ages (with the episode number)",
    )
    p.add_argument(
        "--replan-hz",
        type=float,
        default=None,
        metavar="HZ",
        help="in-flight re-plans a second (0: off; default: the GNC's, 2 with --gnc improved, "
        "0 with the paper's)",
    )


def build_parser() -> argparse.ArgumentParser:
    common, sim = files.node_parameters("common"), files.node_parameters("sim")
    fox = files.node_parameters("foxglove")
    p = argparse.ArgumentParser(
        prog="run_all.py",
        description=description(__doc__),
        formatter_class=HelpFormatter,
    )
    p.add_argument("--scenario", default=DEFAULT_SCENARIO, help="scenario name or YAML file")
    p.add_argument(
        "--profile",
        default=None,
        help=f"vehicle profile name or YAML file (default: the scenario's, else {DEFAULT_PROFILE})",
    )
    p.add_argument(
        "--mode",
        choices=RunMode.names(),
        default=common["mode"],
        help="realtime: wall-clock 60 Hz (the paper's setting); fast: simulation "
        "time at --rate x; lockstep: step only when the command for the last "
        "state arrived",
    )
    p.add_argument(
        "--rate",
        "--time-factor",
        dest="rate",
        type=float,
        default=sim["time_factor"],
        help="time factor of --mode fast (simulated s per wall s)",
    )
    p.add_argument("--episodes", type=int, default=1, help="episodes to fly")
    add_timing_options(p)
    p.add_argument(
        "--free-clock",
        action="store_true",
        help="fast mode: let /clock run at --rate regardless of the controller (compute time "
        "and DDS latency then count --rate times over in simulation time)",
    )
    p.add_argument(
        "--controller-rate",
        type=float,
        default=None,
        metavar="HZ",
        help="controller loop rate (default: config/nodes/control.yaml)",
    )
    p.add_argument(
        "--gnc",
        default=common["gnc"],
        help="GNC selection: paper, improved (config/gnc/) or a YAML file; --allocation and "
        "--reference override its choices",
    )
    p.add_argument(
        "--allocation",
        default=None,
        choices=[m.value for m in AllocationMethod],
        help="thrust allocation (default: the GNC's; the paper's is slsqp)",
    )
    p.add_argument(
        "--reference",
        default=None,
        choices=[m.value for m in ReferenceMode],
        help="reference point on the path (default: the GNC's; the paper's is kdtree)",
    )
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        help="MCAP file to record to (default: runs/<time>_<scenario>_<mode>.mcap)",
    )
    p.add_argument("--summary-json", type=Path, default=None, help="write the summary here")
    p.add_argument("--gui", action="store_true", help="open pybullet's window")
    p.add_argument(
        "--frames",
        type=Path,
        default=None,
        help="write rendered PNG frames of each episode into this folder",
    )
    p.add_argument(
        "--domain-id",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID of the run (default: a random one in 1-101 that no participant on "
        "this machine uses)",
    )
    p.add_argument(
        "--network",
        action="store_true",
        help="open the graph to the local network (Fast DDS's own transport, discovery on the "
        "subnet); default: loopback and shared memory only",
    )
    p.add_argument(
        "--connect-timeout",
        type=float,
        default=60.0,
        help="longest wait for the graph to connect, s",
    )
    p.add_argument("--quiet", action="store_true", help="no live progress line")
    p.add_argument(
        "--foxglove",
        type=int,
        nargs="?",
        const=fox["port"],
        default=None,
        metavar="PORT",
        help=f"serve the run live to the Foxglove app on ws://HOST:PORT (PORT default: "
        f"{fox['port']}); open docs/foxglove-layout.json there",
    )
    p.add_argument(
        "--foxglove-host",
        default=fox["host"],
        metavar="HOST",
        help="address the Foxglove server binds (another address than 127.0.0.1 serves "
        "other machines too)",
    )
    p.add_argument(
        "--no-bridge",
        action="store_true",
        help="do not start the bridge that publishes odometry, transforms, markers and "
        "tracking errors as standard messages",
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="SPEC",
        help="inject a fault on purpose (several allowed; TIME and D in simulation time, TIME "
        "from release, default 0): kill:NODE[@TIME] (SIGKILL a child in the first episode), "
        "drop-commands:P[@TIME], delay-commands:D[@TIME], freeze-state:D[@TIME]; "
        "e.g. kill:control@5s, drop-commands:0.2, delay-commands:50ms, freeze-state:1s",
    )
    p.add_argument(
        "--fault-seed",
        type=int,
        default=files.node_parameters("sim")["fault_seed"],
        help="seed of the fault draws (with the episode number)",
    )
    return p


def check_args(args) -> tuple:
    """Load what the arguments name; raise ConfigError/ValueError with a clear message."""
    if args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise ValueError(f"--rate must be > 0, got {args.rate}")
    if args.controller_rate is not None and not (0 < args.controller_rate <= 1000):
        raise ValueError(f"--controller-rate must be in (0, 1000] Hz, got {args.controller_rate}")
    if args.foxglove is not None and not 1 <= args.foxglove <= 65535:
        raise ValueError(f"--foxglove port must be in 1-65535, got {args.foxglove}")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ValueError(f"--domain-id must be in 0-232, got {args.domain_id}")
    if args.latency and args.mode == RunMode.REALTIME.value:
        raise ValueError("--latency injects a command age in lockstep or fast mode, not realtime")
    if args.latency_seed < 0:
        raise ValueError(f"--latency-seed must be >= 0, got {args.latency_seed}")
    if args.fault_seed < 0:
        raise ValueError(f"--fault-seed must be >= 0, got {args.fault_seed}")
    args.faults = parse_faults(args.fault)
    children = set(run_children(args))
    for fault in args.faults:
        if fault.kind is FaultKind.KILL and fault.node not in children:
            raise ValueError(
                f"--fault {fault.spec}: this run has no node {fault.node} "
                f"(its nodes: {', '.join(sorted(children))})"
            )
    scenario = load_scenario(args.scenario).with_time_of_flight(args.tof)
    profile_name = scenario.profile_name(args.profile)
    profile = load_profile(profile_name)
    args.latency_model = resolve_latency(args.latency, set_name=scenario.name)
    gnc = load_gnc(args.gnc)
    overrides = {} if args.replan_hz is None else {"replan_hz": float(args.replan_hz)}
    config = gnc.controller_config(profile.name, overrides)  # a bad GNC file fails here, by name
    args.replan_hz_flown = config.replan_hz
    # what the controller will ask the guidance for (the GNC may fly its own time of flight)
    args.flown_scenario = gnc.apply(scenario, config, time_of_flight=args.tof)
    return scenario, profile_name, profile


def run_children(args) -> tuple[str, ...]:
    """The names of the run's child processes (what ``kill:NODE`` may name)."""
    names = ["recorder", "guidance", "sim", "control"]
    if not args.no_bridge:
        names.append("viz")
    if args.foxglove is not None:
        names.append("foxglove")
    return tuple(names)


def node_commands(
    args, *, scenario: str, profile: str, record: Path, run_token: str = ""
) -> dict[str, tuple]:
    """The module and ROS arguments of every child process."""
    sim_time = ["-p", "use_sim_time:=true"] if args.mode == "fast" else []
    token = ["-p", f"{rosenv.RUN_TOKEN_PARAMETER}:={run_token}"] if run_token else []
    common = [
        "-p",
        f"scenario:={scenario}",
        "-p",
        f"profile:={profile}",
        "-p",
        f"mode:={args.mode}",
        "-p",
        f"time_of_flight:={args.tof}",
        *token,
    ]
    control = [*common, "-p", f"gnc:={args.gnc}", *sim_time]
    if args.replan_hz is not None:
        control += ["-p", f"replan_hz:={float(args.replan_hz)}"]
    if args.controller_rate is not None:
        control += ["-p", f"rate_hz:={float(args.controller_rate)}"]
    if args.allocation:
        control += ["-p", f"allocation_method:={args.allocation}"]
    if args.reference:
        control += ["-p", f"reference_mode:={args.reference}"]
    sim = [*common, "-p", f"time_factor:={float(args.rate)}", "-p", f"gui:={str(args.gui).lower()}"]
    if args.frames:
        sim += ["-p", f"frames_dir:={args.frames}"]
    model = getattr(args, "latency_model", None)
    if model is not None:
        sim += ["-p", f"latency_model:={model.spec}", "-p", f"latency_seed:={args.latency_seed}"]
    if args.free_clock:
        sim += ["-p", "fast_barrier:=false"]
    graph_faults = GraphFaults.of(getattr(args, "faults", ()))
    if graph_faults.any:
        sim += ["-p", f"faults:={graph_faults.spec}", "-p", f"fault_seed:={args.fault_seed}"]
    commands = {
        "recorder": ("lander_analysis.recorder_node", ["-p", f"output_path:={record}"]),
        "guidance": ("lander_guidance.guidance_node", token),
        "sim": ("lander_sim.sim_node", sim),
        "control": ("lander_control.control_node", control),
    }
    if not args.no_bridge:
        commands["viz"] = ("lander_viz.bridge_node", common)
    if args.foxglove is not None:
        fox = ["-p", f"port:={args.foxglove}", "-p", f"host:={args.foxglove_host}"]
        commands["foxglove"] = ("lander_viz.foxglove_node", [*fox, *sim_time])
    return commands


def connection_links(args) -> tuple[tuple[str, str], ...]:
    """The (topic, subscribing node) pairs the bridge adds to a connected graph: its inputs, and
    the recorder on what the bridge and the controller publish besides the lander's topics."""
    if args.no_bridge:
        return ()
    from lander_bringup.orchestrator import RECORDER_NODE
    from lander_viz import BRIDGE_INPUTS, BRIDGE_NODE

    recorded = (topics.WRENCH, *topics.VIEW_TOPICS)
    return tuple((t.name, BRIDGE_NODE) for t in BRIDGE_INPUTS) + tuple(
        (t.name, RECORDER_NODE) for t in recorded
    )


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:  # before the children start, or while the summary is written
        print("\nrun_all: interrupted", file=sys.stderr)
        return EXIT_SETUP


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        scenario, profile_name, _profile = check_args(args)
    except (ConfigError, ValueError) as exc:
        print(f"run_all: {exc}", file=sys.stderr)
        return EXIT_SETUP

    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    record = args.record or ROOT / "runs" / f"{stamp}_{scenario.name}_{args.mode}.mcap"
    record = record.resolve()
    record.parent.mkdir(parents=True, exist_ok=True)
    log_dir = record.parent / "logs" / record.stem
    # a free domain, held until the run ends so that no other run picks it meanwhile
    reservation = rosenv.reserve_domain() if args.domain_id is None else None
    domain_id = args.domain_id if reservation is None else reservation.domain_id
    env = rosenv.child_env(domain_id=domain_id, log_dir=log_dir / "ros", network=args.network)
    run_token = rosenv.new_run_token()
    # This process joins the same graph.
    os.environ.update(
        {
            k: env[k]
            for k in ("ROS_DOMAIN_ID", "ROS_LOG_DIR", *rosenv.transport_env(network=args.network))
        }
    )
    print(
        f"run_all: scenario {scenario.name}, profile {profile_name}, gnc {args.gnc}, "
        f"mode {args.mode}"
        + (f" x{args.rate:g}" if args.mode == "fast" else "")
        + (" (free clock)" if args.mode == "fast" and args.free_clock else "")
        + f", time of flight {tof_label(args.flown_scenario)}"
        + (f", injected command age {args.latency_model.spec}" if args.latency_model else "")
        + f", {args.episodes} episode(s), ROS_DOMAIN_ID={domain_id}"
        + (", network open" if args.network else ", loopback only"),
        flush=True,
    )
    if args.faults:
        print(
            "run_all: faults injected on purpose: "
            + ", ".join(f.spec for f in args.faults)
            + f" (seed {args.fault_seed})",
            flush=True,
        )
    print(f"run_all: recording to {record}", flush=True)
    if args.foxglove is not None:
        print(
            f"run_all: Foxglove live view on ws://{args.foxglove_host}:{args.foxglove} "
            f"(layout: {ROOT / 'docs' / 'foxglove-layout.json'})",
            flush=True,
        )

    from lander_bringup.session import RunInterrupted, run_session  # imports rclpy: env set

    try:
        run = run_session(
            args,
            scenario=scenario,
            profile=profile_name,
            record=record,
            env=env,
            log_dir=log_dir,
            commands=node_commands(
                args,
                scenario=scenario.source or scenario.name,
                profile=profile_name,
                record=record,
                run_token=run_token,
            ),
            run_token=run_token,
            links=connection_links(args),
            kills=[f for f in args.faults if f.kind is FaultKind.KILL],
        )
    except RunInterrupted as exc:
        print(
            f"\nrun_all: interrupted by {exc.signame}; every node stopped; recording {record}",
            file=sys.stderr,
        )
        return EXIT_SETUP
    except RuntimeError as exc:
        print(f"run_all: {exc}", file=sys.stderr)
        print(f"run_all: logs in {log_dir}", file=sys.stderr)
        return EXIT_SETUP
    finally:
        if reservation is not None:
            reservation.close()

    analysed = record
    if run.lost_node("recorder") is not None:
        analysed = recover_recording(record)
    rows = episode_summaries(run.ends, analysed)
    print_summary(rows, wall_s=run.wall_time_s)
    notes = run_notes(run, args.faults, rows, episodes=args.episodes, log_dir=log_dir)
    print_run_notes(notes)
    landed = bool(rows) and all(r["landed"] for r in rows) and len(rows) == args.episodes
    code = EXIT_LANDED if landed and not run.lost else EXIT_FAILED
    if args.summary_json:
        write_summary_json(
            args.summary_json,
            rows,
            scenario=scenario.name,
            profile=profile_name,
            mode=args.mode,
            time_factor=args.rate if args.mode == "fast" else 1.0,
            wall_time_s=run.wall_time_s,
            gnc=args.gnc,
            settings={**run_settings(args, args.flown_scenario), **notes, "exit_code": code},
        )
    return code


def recover_recording(record: Path) -> Path:
    """The recording of a run whose recorder stopped: a complete copy beside it (``recover``)."""
    from lander_analysis.recording import RecordingError
    from lander_analysis.recover import recover

    try:
        result = recover(record)
    except RecordingError as exc:
        print(f"run_all: the recorder stopped and its file cannot be recovered: {exc}")
        return record
    print(f"run_all: the recorder stopped; its recording, completed, is {result.output}")
    return result.output
