"""Draw the README's figures again from a campaign's result folder (nothing is flown).

    .venv/bin/python tools/docs_figures.py runs/campaign-table2-fast-STAMP [--episode table2-6:4]

Writes into ``docs/`` (or ``--docs DIR``):

- ``table2-<mode>-<profile>[-<gnc>].png``: the campaign's summary figure, from its
  ``campaign.json`` and the first line of its ``table2.md`` (which names the experiment);
- ``<input set>-episode-<N>[-<gnc>].png``: the episode figure of one episode, from that input
  set's recording (``-<gnc>``: a GNC other than the paper's).

Exit status: 0 when both were drawn, 2 when the folder, the input set or the episode is missing.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def draw(campaign_dir: Path, docs: Path, input_set: str, episode: int) -> list[Path]:
    """The two figures; raises FileNotFoundError or KeyError naming what is missing."""
    from lander_analysis.episode import analyse_episode
    from lander_analysis.figures import episode_figure
    from lander_analysis.recording import read_recording
    from lander_bringup.campaign import experiment_of, summary_figure
    from lander_control.gnc import DEFAULT_GNC
    from lander_core.profile import DEFAULT_PROFILE

    summary = json.loads((campaign_dir / "campaign.json").read_text())
    header = (campaign_dir / "table2.md").read_text().splitlines()[0]
    args = experiment_of(summary)
    docs.mkdir(parents=True, exist_ok=True)
    gnc = args.get("gnc") or DEFAULT_GNC
    suffix = "" if gnc == DEFAULT_GNC else f"-{Path(gnc).stem}"  # the paper's GNC: no suffix
    table = docs / f"table2-{args['mode']}-{args.get('profile') or DEFAULT_PROFILE}{suffix}.png"
    summary_figure(summary["rows"], table, header)

    record = campaign_dir / f"{input_set}.mcap"
    if not record.is_file():
        raise FileNotFoundError(f"no recording of {input_set} in {campaign_dir}")
    episodes = read_recording(record).episodes
    if episode not in episodes:
        raise KeyError(f"{record.name} holds episodes {sorted(episodes)}, not {episode}")
    analysis = analyse_episode(episodes[episode], mcap=str(record))
    figure = episode_figure(analysis, docs / f"{input_set}-episode-{episode}{suffix}.png")
    return [table, figure]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="tools/docs_figures.py", description=__doc__.splitlines()[0])
    p.add_argument("campaign", type=Path, help="a result folder of bringup/campaign.py")
    p.add_argument(
        "--episode",
        default="table2-6:4",
        metavar="SET:N",
        help="input set and episode of the episode figure (default: table2-6:4)",
    )
    p.add_argument("--docs", type=Path, default=ROOT / "docs", help="where to write")
    args = p.parse_args(argv)
    name, _, number = args.episode.partition(":")
    if not name or not number.isdigit():
        print(f"docs_figures: --episode wants SET:N, got {args.episode!r}", file=sys.stderr)
        return 2
    try:
        written = draw(args.campaign, args.docs, name, int(number))
    except (FileNotFoundError, KeyError, IndexError) as exc:
        print(f"docs_figures: {exc}", file=sys.stderr)
        return 2
    for path in written:
        print(f"docs_figures: wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
