"""Every command in README's ``sh`` blocks runs as written from the repository root.

The quick ones run here; the long ones (a whole graph, a campaign, the set-up itself) and those
that need something a test run does not have (a graph to look at, a recording named by a
placeholder) are skipped by the explicit list below, each with its reason. A command that is in
neither group fails the test, so a new README command is either run or consciously skipped.
"""

from __future__ import annotations

import importlib
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

#: Commands not run here (by their start, as written in README), and why.
LONG_OR_LIVE = {
    "make run": "sets up and flies a whole episode in real time",
    "make test": "runs this very suite",
    ".venv/bin/python bringup/run_all.py --scenario": "flies three episodes in the graph",
    ".venv/bin/python bringup/run_all.py --mode fast --rate 2": "a live run for the Foxglove app",
    ".venv/bin/python bringup/campaign.py --preset": "the campaign of Table 2 (minutes)",
    ".venv/bin/python bringup/campaign.py --compare runs/": "names campaign folders of the user's",
    ".venv/bin/python bringup/campaign.py --mode lockstep --latency from:runs/": (
        "a campaign (minutes) with the ages of a campaign folder of the user's"
    ),
    ".venv/bin/python bringup/campaign.py --gnc": "a campaign of Table 2 (minutes)",
    ".venv/bin/python bringup/campaign.py --profile": "a campaign of Table 2 (minutes)",
    "ROS_DOMAIN_ID=42": "looks at a running graph (the run's domain)",
    ".venv/bin/python -m lander_analysis report runs/RUN.mcap": "RUN.mcap is a placeholder",
    ".venv/bin/python -m lander_analysis recover runs/RUN.mcap": "RUN.mcap is a placeholder",
    ".venv/bin/python bringup/replay.py runs/RUN.mcap": "RUN.mcap is a placeholder",
}
#: Longest a quick command may take, s (on a loaded 2-core machine).
QUICK_TIMEOUT_S = 120


def readme_commands() -> list[str]:
    """The commands of the ``sh`` blocks, one per line, in order."""
    blocks = re.findall(r"```sh\n(.*?)```", README.read_text(), flags=re.S)
    return [line.strip() for block in blocks for line in block.splitlines() if line.strip()]


def _skipped(command: str) -> str | None:
    return next((why for start, why in LONG_OR_LIVE.items() if command.startswith(start)), None)


COMMANDS = readme_commands()


@pytest.mark.lint
def test_every_skipped_command_is_still_in_readme():
    unused = [s for s in LONG_OR_LIVE if not any(c.startswith(s) for c in COMMANDS)]
    assert not unused, f"skip entries match no README command any more: {unused}"


@pytest.mark.graph
@pytest.mark.parametrize("command", [c for c in COMMANDS if not _skipped(c)])
def test_readme_command_runs_as_written(command, child_env):
    done = subprocess.run(
        ["bash", "-c", command],
        cwd=ROOT,
        env=child_env,
        capture_output=True,
        text=True,
        timeout=QUICK_TIMEOUT_S,
        check=False,
    )
    assert done.returncode == 0, f"{command}\nstdout:\n{done.stdout}\nstderr:\n{done.stderr}"
    assert done.stdout.strip(), f"{command} printed nothing"


@pytest.mark.lint
def test_readme_runs_python_from_the_environment():
    # "python -m lander_..." fails outside the environment: README names its interpreter
    bare = [c for c in COMMANDS if re.match(r"^(ROS_DOMAIN_ID=\S+ )?python3? ", c)]
    assert not bare, bare
    inline = re.findall(r"`(python3? -m [^`]+)`", README.read_text())
    assert not inline, inline


def _resolves(dotted: str) -> bool:
    """Whether ``package.module.name...`` names a module or an attribute of one."""
    parts = dotted.split(".")
    for split in range(len(parts), 0, -1):
        try:
            target = importlib.import_module(".".join(parts[:split]))
        except ImportError:
            continue
        for name in parts[split:]:
            if not hasattr(target, name):
                return False
            target = getattr(target, name)
        return True
    return False


@pytest.mark.lint
def test_every_dotted_name_in_readme_exists():
    # the equation index and the prose name modules, classes and functions: they must not drift
    names = set(re.findall(r"`(lander_[a-z_]+(?:\.[A-Za-z_]\w*)+)`", README.read_text()))
    assert len(names) > 20
    missing = sorted(name for name in names if not _resolves(name))
    assert not missing, f"README names code that does not exist: {missing}"
