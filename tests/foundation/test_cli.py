"""What the command lines print: defaults once, the recording's real name, campaign failures."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lander_bringup.cli import campaign_failures

pytestmark = pytest.mark.pure


def _help(module) -> str:
    return " ".join(module.build_parser().format_help().split())  # argparse wraps lines


@pytest.mark.parametrize("name", ["run", "campaign"])
def test_help_shows_each_default_once_and_never_none(name):
    import importlib

    text = _help(importlib.import_module(f"lander_bringup.{name}"))
    assert "(default: None)" not in text and "(default: False)" not in text
    assert not re.search(r"\(default: [^)]*\) \(default:", text), text


def test_run_all_help_names_the_recording_as_written():
    from lander_bringup import run

    assert "runs/<time>_<scenario>_<mode>.mcap" in _help(run)


def test_campaign_failures_name_each_failed_episode_and_each_broken_set():
    results = [
        {"name": "table2-1", "exit_code": 0, "episodes": [{"episode": 1, "landed": True}]},
        {
            "name": "table2-2",
            "exit_code": 1,
            "episodes": [
                {"episode": 1, "landed": True},
                {"episode": 2, "landed": False, "outcome": "tilt", "reason": "tilt 15.1 deg"},
            ],
        },
        {"name": "table2-3", "exit_code": 2, "episodes": []},
    ]
    lines = campaign_failures(results, Path("out/logs"))
    assert lines == [
        "table2-2 episode 2: tilt (tilt 15.1 deg)",
        "table2-3: run_all.py exited with status 2 after 0 episode(s); see out/logs/table2-3.out",
    ]
    assert campaign_failures(results[:1]) == []
