"""Running ``bringup/campaign.py`` from the campaign tests, and comparing what campaigns found."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CAMPAIGN = ROOT / "bringup" / "campaign.py"
#: Longest wall time of one campaign of a test, s.
CAMPAIGN_TIMEOUT_S = 600.0
#: What an episode's physics decides, in every engine's result.
VERDICT_KEYS = (
    "outcome", "reason", "landed", "touchdown_speed_m_s", "miss_distance_m", "fuel_used_kg",
    "fuel_planned_kg", "t_f_guidance_s", "guidance_status",
)  # fmt: skip
#: What a graph episode's recording gives besides (bookkeeping such as message counts left out).
FIGURE_KEYS = VERDICT_KEYS + (
    "t_f_measured_s", "rmse_position_m", "rmse_velocity_m_s", "rmse_attitude", "rmse_mass_kg",
    "rmse_mass_rate_kg_s", "rmse_position_m_kdtree", "rmse_velocity_m_s_kdtree",
    "pr_q_attitude", "pr_q_mass_rate", "stale_commands", "rejected_commands",
)  # fmt: skip


def campaign_argv(*args: str) -> list[str]:
    return [sys.executable, str(CAMPAIGN), *args]


def run_campaign(env: dict, *args: str) -> subprocess.CompletedProcess:
    done = subprocess.run(
        campaign_argv(*args), env=env, capture_output=True, text=True, timeout=CAMPAIGN_TIMEOUT_S,
        cwd=ROOT,
    )  # fmt: skip
    return done


def results(folder: Path) -> dict[str, dict]:
    """The result files of a campaign folder, by job id."""
    return {p.stem: json.loads(p.read_text()) for p in sorted((folder / "results").glob("*.json"))}


def episodes(result: dict, keys=VERDICT_KEYS) -> list[dict]:
    return [{k: e.get(k) for k in keys} for e in result["episodes"]]


def wait_for(predicate, timeout_s: float, what: str, poll_s: float = 0.05):
    """Poll ``predicate`` until it returns something true; fail naming ``what`` on timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")


#: Figures of a row measured on the clock (they differ between two flights of the same draw).
CLOCK_KEYS = ("wall_time_s", "replan_cpu_mean_ms", "replan_cpu_max_ms")


def without_clock(row: dict) -> dict:
    """A result row without its clock-measured figures."""
    return {k: v for k, v in row.items() if k not in CLOCK_KEYS}
