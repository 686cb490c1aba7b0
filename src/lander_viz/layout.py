"""The Foxglove layout shipped as ``docs/foxglove-layout.json``: a 3D panel beside four plots.

    .venv/bin/python -m lander_viz.layout [--out docs/foxglove-layout.json] [--check]

The 3D panel follows the ``body`` frame and shows the vehicle, the planned path, the thrust and
wrench arrows and the odometry; the plots show the position error, the attitude error, the eight
applied thrusts and the allocation residual |Q|. The file is in the layout format the Foxglove
app exports and imports (``configById`` and a mosaic ``layout``); every topic in it comes from
:mod:`lander_msgs_py.topics`, so a renamed topic cannot leave the layout behind (``--check``
fails when the shipped file differs from what this module makes).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from lander_msgs_py import topics

ROOT = Path(__file__).resolve().parents[2]
LAYOUT_FILE = ROOT / "docs" / "foxglove-layout.json"

#: (panel id, title, y-axis label, [(message path, legend label)])
PLOTS = (
    (
        "Plot!position_error",
        "position error against the path (m)",
        [
            (f"{topics.TRACKING.name}.position_error_norm_m", "|r - r_ref|"),
            (f"{topics.TRACKING.name}.position_error_m.x", "x"),
            (f"{topics.TRACKING.name}.position_error_m.y", "y"),
            (f"{topics.TRACKING.name}.position_error_m.z", "z"),
        ],
    ),
    (
        "Plot!attitude_error",
        "attitude error from upright (deg)",
        [(f"{topics.TRACKING.name}.attitude_error_deg", "angle")],
    ),
    (
        "Plot!thrust",
        "applied thrusts (N)",
        [(f"{topics.APPLIED.name}.upper_n[{i}]", f"upper {i + 1}") for i in range(4)]
        + [(f"{topics.APPLIED.name}.lower_n[{i}]", f"lower {i + 1}") for i in range(4)],
    ),
    (
        "Plot!residual",
        "allocation residual |Q| (N)",
        [(f"{topics.COMMAND.name}.residual_q_n", "|Q|")],
    ),
)
#: Topics the 3D panel shows.
SCENE_TOPICS = (
    topics.VEHICLE_MARKERS,
    topics.FORCE_MARKERS,
    topics.NAV_PATH,
    topics.ODOMETRY,
    topics.BODY_TRANSFORM,
)


def _plot(title: str, series: list[tuple[str, str]]) -> dict:
    return {
        "foxglovePanelTitle": title,
        "paths": [
            {"value": path, "enabled": True, "timestampMethod": "receiveTime", "label": label}
            for path, label in series
        ],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": False,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "followingViewWidth": 30,
    }


def _scene() -> dict:
    return {
        "foxglovePanelTitle": "lander",
        "followTf": "body",
        "followMode": "follow-position",
        "cameraState": {
            "distance": 40,
            "perspective": True,
            "phi": 65,
            "thetaOffset": 45,
            "target": [0, 0, 0],
            "targetOffset": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.1,
            "far": 5000,
        },
        "scene": {"enableStats": False},
        "transforms": {},
        "topics": {t.name: {"visible": True} for t in SCENE_TOPICS},
        "layers": {
            "grid": {"layerId": "foxglove.Grid", "visible": True, "frameId": "world", "size": 200}
        },
    }


def _column(ids: list[str]) -> dict | str:
    """Panels stacked top to bottom, equal heights."""
    if len(ids) == 1:
        return ids[0]
    half = len(ids) // 2
    return {
        "direction": "column",
        "first": _column(ids[:half]),
        "second": _column(ids[half:]),
        "splitPercentage": 100.0 * half / len(ids),
    }


def layout() -> dict:
    config = {"3D!lander": _scene()}
    config.update({pid: _plot(title, series) for pid, title, series in PLOTS})
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": "3D!lander",
            "second": _column([pid for pid, _title, _series in PLOTS]),
            "splitPercentage": 55,
        },
    }


def layout_text() -> str:
    return json.dumps(layout(), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m lander_viz.layout", description=__doc__.split("\n")[0]
    )
    p.add_argument("--out", type=Path, default=LAYOUT_FILE)
    p.add_argument("--check", action="store_true", help="only compare with the file; 1 if stale")
    args = p.parse_args(argv)
    if args.check:
        current = args.out.read_text() if args.out.is_file() else ""
        if current != layout_text():
            print(f"{args.out} is not what lander_viz.layout makes: run it", file=sys.stderr)
            return 1
        return 0
    args.out.write_text(layout_text())
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
