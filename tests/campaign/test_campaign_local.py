"""Campaigns on the offline engine and the local backend: each written scenario flies again as
the offline runner flies it, an interrupted campaign resumes without flying a finished job
again, a killed worker loses only its job, and the Table 2 preset still runs."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from campaign_helpers import (
    ROOT,
    campaign_argv,
    episodes,
    results,
    run_campaign,
    wait_for,
    without_clock,
)

from lander_bringup.ray_local import cmdline, descendants

pytestmark = pytest.mark.sim

SEED = 5
ENVELOPE = ("--preset", "envelope", "--seed", str(SEED), "--engine", "offline")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted offline campaign of four draws on two local workers."""
    from lander_msgs_py.rosenv import child_env

    folder = tmp_path_factory.mktemp("reference") / "campaign"
    env = child_env(domain_id=int(os.environ["ROS_DOMAIN_ID"]), log_dir=folder.parent / "ros")
    done = run_campaign(env, *ENVELOPE, "--episodes", "4", "--jobs", "2", "--out", str(folder))
    assert done.returncode == 0, done.stderr[-3000:]
    return folder, results(folder)


def test_each_draw_flies_again_from_its_file_as_the_offline_runner_flies_it(reference, child_env):
    folder, found = reference
    assert sorted(found) == [f"envelope-s{SEED}-{i:05d}" for i in range(4)]
    for name in sorted(found)[:2]:
        again = subprocess.run(
            [sys.executable, "-m", "lander_bringup.offline", "--scenario",
             str(folder / "scenarios" / f"{name}.yaml"), "--json"],
            env=child_env, capture_output=True, text=True, timeout=300, cwd=ROOT,
        )  # fmt: skip
        alone = without_clock(json.loads(again.stdout))
        (episode,) = found[name]["episodes"]
        assert episode["episode"] == 1
        # bit for bit: a fresh planner and the campaign's reused one
        assert {k: episode[k] for k in alone} == alone
        # and the campaign analysed the episode as a recording is analysed
        assert episode["rmse_position_m"] > 0 and episode["n_commands"] > 0
        # (lockstep order, nothing injected: every step flies the command of its own state)
        assert list(episode["command_age_histogram"]) == ["0"]
    plan = json.loads((folder / "campaign.json").read_text())
    assert plan["summary"]["draws"] == 4
    assert sum(plan["summary"]["counts"].values()) == 4
    for name in ("envelope.md", "envelope.csv", "envelope_map.png", "envelope_histograms.png"):
        assert (folder / name).is_file(), name


def test_the_improved_gnc_flies_each_draw_as_the_offline_runner_flies_it(reference, child_env,
                                                                         tmp_path):  # fmt: skip
    _, paper = reference
    folder = tmp_path / "improved"
    done = run_campaign(child_env, *ENVELOPE, "--episodes", "2", "--gnc", "improved",
                        "--out", str(folder))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    header = (folder / "envelope.md").read_text().splitlines()[0]
    assert "gnc improved, allocation miqp, reference time, attitude thrust" in header, header
    found = results(folder)
    assert sorted(found) == sorted(paper)[:2]  # the same draws as the paper's GNC flew
    for name, result in found.items():
        path = folder / "scenarios" / f"{name}.yaml"
        assert f"--scenario {name}.yaml --mode lockstep --gnc improved" in path.read_text()
        again = subprocess.run(
            [sys.executable, "-m", "lander_bringup.offline", "--scenario", str(path),
             "--gnc", "improved", "--json"],
            env=child_env, capture_output=True, text=True, timeout=300, cwd=ROOT,
        )  # fmt: skip
        alone = without_clock(json.loads(again.stdout))
        (episode,) = result["episodes"]
        assert alone["gnc"] == "improved"
        assert {k: episode[k] for k in alone} == alone
        # another controller and plan flew the same draw: its own time of flight and propellant
        (by_paper,) = paper[name]["episodes"]
        assert by_paper["gnc"] == "paper"
        assert episode["fuel_used_kg"] != by_paper["fuel_used_kg"]
    with (folder / "envelope.csv").open() as stream:
        assert {row["gnc"] for row in csv.DictReader(stream)} == {"improved"}


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_an_interrupted_campaign_resumes_without_flying_a_finished_job(
    reference, child_env, tmp_path, signame
):
    _, uninterrupted = reference
    folder = tmp_path / "campaign"
    argv = campaign_argv(*ENVELOPE, "--episodes", "4", "--jobs", "1", "--out", str(folder))
    proc = subprocess.Popen(argv, env=child_env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        wait_for(lambda: len(list((folder / "results").glob("*.json"))) >= 1, 240, "a result")
        helpers = descendants(proc.pid)  # its worker, flying the next job
        assert helpers
        proc.send_signal(getattr(signal, signame))  # Ctrl-C, or a stop from outside
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err[-2000:]
    assert "--resume" in err
    deadline = time.monotonic() + 10.0  # the campaign waits for its workers; give the rest time
    while (left := [p for p in helpers if Path(f"/proc/{p}").exists()]) and (
        time.monotonic() < deadline
    ):
        time.sleep(0.2)
    assert left == [], [cmdline(p) for p in left]
    first = {p.name: p.read_bytes() for p in (folder / "results").glob("*.json")}
    assert 1 <= len(first) < 4

    done = run_campaign(child_env, "--resume", str(folder), "--jobs", "2")
    assert done.returncode == 0, done.stderr[-3000:]
    assert {p.name: p.read_bytes() for p in (folder / "results").glob("*.json")
            if p.name in first} == first  # fmt: skip
    resumed = results(folder)
    assert sorted(resumed) == sorted(uninterrupted)
    for name in uninterrupted:
        assert episodes(resumed[name]) == episodes(uninterrupted[name])
    runs = json.loads((folder / "campaign.json").read_text())["runs"]
    assert [r["interrupted"] for r in runs] == [True, False]


def test_a_killed_worker_loses_only_its_job(reference, child_env, tmp_path):
    _, uninterrupted = reference
    folder = tmp_path / "campaign"
    argv = campaign_argv(*ENVELOPE, "--episodes", "2", "--jobs", "1", "--out", str(folder))
    proc = subprocess.Popen(argv, env=child_env, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:

        def worker():
            return [p for p in descendants(proc.pid) if "spawn_main" in cmdline(p)]

        (victim,) = wait_for(worker, 120, "the worker process")
        assert not list((folder / "results").glob("*.json"))  # it holds the first job
        os.kill(victim, signal.SIGKILL)
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-3000:]
    found = results(folder)
    first = found[f"envelope-s{SEED}-00000"]
    assert first["status"] == "done" and first["attempts"] == 2
    assert f"worker process {victim} exited" in first["lost_attempts"][0]
    assert first["worker"]["pid"] != victim
    for name, result in found.items():
        assert episodes(result) == episodes(uninterrupted[name])


def test_table2_preset_on_the_offline_engine(child_env, tmp_path):
    folder = tmp_path / "campaign"
    done = run_campaign(child_env, "--preset", "table2", "--sets", "table2-1", "--episodes", "1",
                        "--engine", "offline", "--out", str(folder))  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    table = (folder / "table2.md").read_text()
    assert "engine offline" in table and "| table2-1 | wind1 | (40, 40, 60) | 1/1 |" in table
    assert "time of flight the paper's (13 s)" in table.splitlines()[0]
    assert "| t_f guidance (s) |" in table and "| 13.00 / 13.00 |" in table
    # the scheduling table: every step flew the command of its own state
    (timing,) = [line for line in table.splitlines() if line.startswith("| table2-1 | 0 / 0 / 0 |")]
    assert "| 100.0 % / 100.0 % |" in timing
    assert (folder / "table2.csv").is_file() and (folder / "table2.png").is_file()
    (result,) = results(folder).values()
    assert result["episodes"][0]["guidance_status"] == "optimal"
    assert json.loads((folder / "campaign.json").read_text())["rows"][0]["landed"] == 1


def test_injected_command_age_flies_as_the_offline_runner_flies_it_and_compares(
    child_env, tmp_path
):
    plain, late = tmp_path / "plain", tmp_path / "late"
    common = ("--preset", "table2", "--sets", "table2-2", "--episodes", "2", "--engine", "offline")
    done = run_campaign(child_env, *common, "--out", str(plain))
    assert done.returncode in (0, 1), done.stderr[-3000:]
    latency = ("--latency", "dist:0=1,3=1", "--latency-seed", "7")
    done = run_campaign(child_env, *common, *latency, "--out", str(late))
    assert done.returncode in (0, 1), done.stderr[-3000:]
    again = subprocess.run(
        [sys.executable, "-m", "lander_bringup.offline", "--scenario", "table2-2",
         "--episodes", "2", *latency, "--json"],
        env=child_env, capture_output=True, text=True, timeout=300, cwd=ROOT,
    )  # fmt: skip
    alone = json.loads(again.stdout)
    found = results(late)["table2-2"]["episodes"]
    for row, flown in zip(found, map(without_clock, alone), strict=True):
        assert {k: row[k] for k in flown} == flown  # seeded with (7, episode) alike
        assert {"0", "3"} <= set(row["command_age_histogram"]) <= {"0", "1", "2", "3"}
        assert row["command_age_max_ticks"] == 3
    assert found[0]["command_age_histogram"] != found[1]["command_age_histogram"]
    header = (late / "table2.md").read_text().splitlines()[0]
    assert "injected command age dist:0=1,3=1 (seed 7)" in header

    done = run_campaign(child_env, "--compare", str(plain), str(late))
    assert done.returncode == 0, done.stderr
    compared = (plain / "compare.md").read_text()
    assert compared == done.stdout.rstrip("\n") + "\n"
    (row,) = [line for line in compared.splitlines() if line.startswith("| table2-2 |")]
    reference, injected = row.split("|")[-2].strip().split(" / ")  # p50 p95 max, in ticks
    assert reference == "0 0 0" and injected.split()[2] == "3", row


def test_bad_options_stop_before_anything_runs(child_env, tmp_path):
    for args, message in (
        (("--engine", "offline", "--mode", "fast"), "flies in lockstep order"),
        (("--preset", "envelope", "--envelope", "nothing-here"), "unknown envelope"),
        (
            (
                "--sets",
                "table2-9",
            ),
            "not in preset",
        ),
        (("--resume", str(tmp_path / "none")), "not a campaign folder"),
        (("--backend", "ray", "--engine", "offline", "--sets", "table2-1"), "--address"),
        (("--engine", "offline", "--free-clock"), "--free-clock: an option of the graph engine"),
        (("--engine", "offline", "--bridge"), "--bridge: an option of the graph engine"),
        (("--mode", "realtime", "--latency", "fixed:1"), "not realtime"),
        (("--engine", "offline", "--latency", "fixed:-1"), "--latency"),
        (("--preset", "envelope", "--tof", "paper"), "--tof paper: an envelope draw"),
        (("--compare", str(tmp_path / "none")), "no campaign.json"),
    ):
        done = run_campaign(child_env, *args, "--out", str(tmp_path / "c"))
        assert done.returncode == 2, (args, done.stderr)
        assert message in done.stderr, (args, done.stderr)
