"""The ``report`` command: per-episode tracking RMSEs, scheduling correlations and outcome.

    python -m lander_analysis report RUN.mcap [--out DIR] [--json]
    python -m lander_analysis recover RUN.mcap [-o OUT]      (see lander_analysis.recover)

Everything is computed from the recording alone, one episode at a time, by
:func:`lander_analysis.episode.analyse_episode` (its docstring gives the steps and the
definitions); :mod:`lander_analysis.figures` draws one figure per episode. Messages that cannot be
decoded are left out and counted (:mod:`lander_analysis.recording`): the count is printed, given
per topic in the JSON (``bad_messages``) and noted in every episode's report.

Exit status: 0 on success, 1 when the recording holds no episode, 2 when the file is missing or
is not a readable MCAP recording.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from lander_analysis.episode import EpisodeReport, analyse_episode
from lander_analysis.recording import Recording, RecordingError, read_recording


def analyse_recording(
    path: str | Path, *, figures_dir: str | Path | None = None
) -> list[EpisodeReport]:
    """One report per episode of a recording, in episode order; figures into ``figures_dir``.

    Raises :class:`lander_analysis.recording.RecordingError` for a missing or unreadable file.
    """
    return analyse_file(path, figures_dir=figures_dir)[0]


def bad_messages_note(bad_messages: dict[str, int]) -> str:
    """One line naming the messages a recording holds that could not be used ("" when none)."""
    if not bad_messages:
        return ""
    per_topic = ", ".join(f"{n} on {topic}" for topic, n in bad_messages.items())
    return (
        f"{sum(bad_messages.values())} message(s) could not be decoded and were left out "
        f"({per_topic})"
    )


def analyse_file(
    path: str | Path, *, figures_dir: str | Path | None = None
) -> tuple[list[EpisodeReport], Recording]:
    """:func:`analyse_recording`, and the recording read (for its file-level counts)."""
    recording = read_recording(path)
    bad_note = bad_messages_note(recording.bad_messages)
    reports = []
    for number in sorted(recording.episodes):
        analysis = analyse_episode(recording.episodes[number], mcap=str(path))
        if not recording.complete:
            analysis.report.notes.append(
                "recording was not finished (no summary): read as a "
                "stream up to its last complete chunk"
            )
        if bad_note:
            analysis.report.notes.append(f"recording: {bad_note}")
        if recording.earlier_episodes:
            left = ", ".join(str(n) for n in recording.earlier_episodes)
            analysis.report.notes.append(
                f"recording: left out episode {left}, which ended before the recording began "
                "(only its latched status is in the file)"
            )
        if figures_dir is not None:
            from lander_analysis.figures import episode_figure  # matplotlib: only when asked

            out = Path(figures_dir) / f"{Path(path).stem}_episode_{number:03d}.png"
            episode_figure(analysis, out)
            analysis.report.figure = str(out)
        reports.append(analysis.report)
    return reports, recording


# --- CLI ---------------------------------------------------------------------------------------


def _fmt(value: float, digits: int = 3) -> str:
    return "nan" if not math.isfinite(value) else f"{value:.{digits}f}"


def format_report(r: EpisodeReport) -> str:
    lines = [
        f"episode {r.episode}: {r.outcome}" + (f" ({r.reason})" if r.reason else ""),
        f"  touchdown speed {_fmt(r.touchdown_speed_m_s)} m/s, miss {_fmt(r.miss_distance_m)} m,"
        f" fuel used {_fmt(r.fuel_used_kg, 2)} kg of {_fmt(r.fuel_planned_kg, 2)} kg planned",
        f"  t_f guidance / measured: {_fmt(r.t_f_guidance_s, 2)} / {_fmt(r.t_f_measured_s, 2)} s",
        "  RMSE              time-indexed   KD-tree",
    ]
    for label, key, unit in (
        ("position", "rmse_position_m", "m"),
        ("velocity", "rmse_velocity_m_s", "m/s"),
        ("attitude |q err|", "rmse_attitude", ""),
        ("attitude angle", "rmse_attitude_deg", "deg"),
        ("mass", "rmse_mass_kg", "kg"),
        ("mass rate", "rmse_mass_rate_kg_s", "kg/s"),
    ):
        lines.append(
            f"  {label:<17} {_fmt(getattr(r, key)):>12}   "
            f"{_fmt(getattr(r, key + '_kdtree')):>8} {unit}"
        )
    lines.append(
        f"  Pr(T, |q err|) {_fmt(r.pr_sched_attitude, 2)}  Pr(T, m_dot ratio) "
        f"{_fmt(r.pr_sched_mass_rate, 2)}  Pr(|Q|, |q err|) {_fmt(r.pr_q_attitude, 2)}  "
        f"Pr(|Q|, m_dot ratio) {_fmt(r.pr_q_mass_rate, 2)}  Pr(|Q|, T) {_fmt(r.pr_q_sched, 2)}"
    )
    lines += [f"  note: {n}" for n in r.notes]
    if r.figure:
        lines.append(f"  figure: {r.figure}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m lander_analysis",
        description="Analyse lander recordings (MCAP) like the paper's Table 2 and Figures 8-10.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("report", help="per-episode RMSEs, correlations and outcome")
    p.add_argument("recording", help="a .mcap file written by the recorder")
    p.add_argument("--out", metavar="DIR", help="write one PNG figure per episode into DIR")
    p.add_argument(
        "--json",
        action="store_true",
        help='print one JSON object {"episodes": [...], "bad_messages": {topic: count}} '
        "(NaN as null)",
    )
    r = sub.add_parser(
        "recover",
        help="rewrite a recording that was cut (its recorder killed) as a complete MCAP file",
    )
    r.add_argument("recording", help="the .mcap file to recover (never changed)")
    r.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        help="where to write the complete file (default: RUN.recovered.mcap beside it)",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "recover":
        from lander_analysis.recover import main as recover_main

        return recover_main(args)
    try:
        reports, recording = analyse_file(args.recording, figures_dir=args.out)
    except RecordingError as exc:
        print(f"lander_analysis: error: {exc}", file=sys.stderr)
        return 2
    bad_note = bad_messages_note(recording.bad_messages)
    if args.json:
        print(
            json.dumps(
                {
                    "episodes": [r.to_dict(json_safe=True) for r in reports],
                    "bad_messages": recording.bad_messages,
                },
                allow_nan=False,
            )
        )
    else:
        print(
            "\n\n".join(format_report(r) for r in reports)
            if reports
            else f"{args.recording}: no episodes"
        )
    if bad_note:
        print(f"lander_analysis: {args.recording}: {bad_note}", file=sys.stderr)
    if not reports:
        print(f"lander_analysis: {args.recording} holds no episode", file=sys.stderr)
        return 1
    return 0
