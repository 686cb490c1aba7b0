"""What the bringup's command lines share: the help layout and the printing of failures."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from pathlib import Path


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default once, and only when it says something: not for a default of
    None or False (the help text then says what happens), nor when the help already names it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "%(default)" in text or "default:" in text or action.default in (None, False):
            return text
        return super()._get_help_string(action)


def campaign_failures(results: list[dict], logs: Path | None = None) -> list[str]:
    """One line per episode that did not land (with its reason) and per input set whose run
    failed before its episodes ended (exit status 2, or no summary), in the order run; a
    result that says why it was not flown (``reason``) is listed with that reason."""
    lines = []
    for res in results:
        name, episodes = res["name"], res.get("episodes", [])
        for e in episodes:
            if not e.get("landed"):
                lines.append(
                    f"{name} episode {e.get('episode')}: {e.get('outcome')} ({e.get('reason')})"
                )
        if (res.get("exit_code") not in (0, 1) or not episodes) and res.get("reason"):
            lines.append(f"{name}: not flown after {len(episodes)} episode(s): {res['reason']}")
        elif res.get("exit_code") not in (0, 1) or not episodes:
            where = f"; see {logs / f'{name}.out'}" if logs is not None else ""
            lines.append(
                f"{name}: run_all.py exited with status {res.get('exit_code')} after "
                f"{len(episodes)} episode(s){where}"
            )
    return lines


@contextlib.contextmanager
def silenced_fd(fd: int):
    """Silences what C code writes to file descriptor ``fd`` (1: standard output, 2: standard
    error) inside the block, such as pybullet's build-time banner on import. Python's own stream
    for it is flushed first; a Python exception raised inside still propagates (and prints)."""
    stream = {1: sys.stdout, 2: sys.stderr}.get(fd)
    if stream is not None:
        stream.flush()
    try:
        saved = os.dup(fd)
    except OSError:  # no such descriptor at all
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


def description(doc: str) -> str:
    """A command's ``--help`` description from its module docstring's first line, without the
    ``command``: prefix that the docstring writes in reStructuredText."""
    first = doc.strip().splitlines()[0]
    text = first.split(": ", 1)[1] if first.startswith("``") and ": " in first else first
    return text[:1].upper() + text[1:]
