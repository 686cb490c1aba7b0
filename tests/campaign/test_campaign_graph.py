"""Campaigns on the graph engine: a worker's graph, reused across draws, flies each draw as
``run_all.py --scenario FILE`` flies it alone, and as the offline engine does (lockstep); the
Table 2 preset keeps its outputs."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from campaign_helpers import FIGURE_KEYS, ROOT, episodes, results, run_campaign
from mcap.reader import make_reader

from lander_bringup.graph_engine import GraphEngine
from lander_msgs_py import rosenv, topics

pytestmark = pytest.mark.graph

SEED = 5


def test_lockstep_draws_fly_as_run_all_and_the_offline_engine_fly_them(child_env, tmp_path):
    graph, offline = tmp_path / "graph", tmp_path / "offline"
    common = ("--preset", "envelope", "--seed", str(SEED), "--episodes", "2", "--jobs", "1")
    done = run_campaign(child_env, *common, "--engine", "graph", "--mode", "lockstep",
                        "--out", str(graph))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    done = run_campaign(child_env, *common, "--engine", "offline", "--out", str(offline))
    assert done.returncode == 0, done.stderr[-3000:]
    by_graph, by_offline = results(graph), results(offline)
    assert sorted(by_graph) == sorted(by_offline) == [f"envelope-s{SEED}-0000{i}" for i in (0, 1)]
    for name in by_graph:
        assert episodes(by_graph[name]) == episodes(by_offline[name]), name
        assert (graph / "recordings" / f"{name}.mcap").stat().st_size > 10_000
    # the second draw flew in the graph the first one started: fly it alone
    name = f"envelope-s{SEED}-00001"
    assert by_graph[name]["episodes"][0]["graph_episode"] == 2
    summary = tmp_path / "alone.json"
    alone = subprocess.run(
        [sys.executable, str(ROOT / "bringup" / "run_all.py"), "--scenario",
         str(graph / "scenarios" / f"{name}.yaml"), "--mode", "lockstep",
         "--domain-id", child_env["ROS_DOMAIN_ID"], "--record", str(tmp_path / "alone.mcap"),
         "--summary-json", str(summary), "--quiet"],
        env=child_env, capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert alone.returncode in (0, 1), alone.stderr[-3000:]
    (row,) = json.loads(summary.read_text())["episodes"]
    (campaign_row,) = episodes(by_graph[name], FIGURE_KEYS)
    keys = [k for k in FIGURE_KEYS if k != "guidance_status"]  # run_all does not report it
    assert {k: row.get(k) for k in keys} == {k: campaign_row[k] for k in keys}


def test_table2_preset_on_the_graph_engine_keeps_its_outputs(child_env, tmp_path):
    folder = tmp_path / "campaign"
    done = run_campaign(child_env, "--preset", "table2", "--sets", "table2-1", "--episodes", "1",
                        "--mode", "lockstep", "--bridge", "--out", str(folder))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    table = (folder / "table2.md").read_text()
    assert "mode lockstep" in table and "| table2-1 | wind1 | (40, 40, 60) | 1/1 |" in table
    assert "time of flight the paper's (13 s)" in table.splitlines()[0]
    # the scheduling table, from the recording's timing reports: lockstep misses nothing
    (timing,) = [line for line in table.splitlines() if line.startswith("| table2-1 | 0 / 0 / 0 |")]
    assert "| 100.0 % / 100.0 % | 0 | 0 | 0 |" in timing
    assert (folder / "table2-1.mcap").stat().st_size > 10_000
    assert list((folder / "figures" / "table2-1").glob("*.png"))
    (result,) = results(folder).values()
    (episode,) = result["episodes"]
    assert episode["landed"] and episode["guidance_status"] == "optimal"
    assert episode["rmse_position_m"] is not None
    assert episode["t_f_guidance_s"] == 13.0
    # --bridge: the standard messages were published and recorded
    assert len(list((folder / "logs").glob("worker-*/graph-1/viz.log"))) == 1
    with open(folder / "table2-1.mcap", "rb") as stream:
        recorded = {c.topic for c in make_reader(stream).get_summary().channels.values()}
    assert {topics.ODOMETRY.name, topics.BODY_TRANSFORM.name} <= recorded, sorted(recorded)


def test_workers_on_one_machine_hold_domains_of_their_own():
    first, second = GraphEngine(), GraphEngine()
    try:
        assert first.domain_id != second.domain_id
        # held while the workers live: every probe on this machine sees them taken
        assert {first.domain_id, second.domain_id} <= rosenv.domains_in_use()
        assert first._run_token != second._run_token
    finally:
        first.close()
        second.close()
