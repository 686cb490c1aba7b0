"""One figure per episode, laid out like the paper's Figures 8-10 (matplotlib, Agg backend).

Panels: position and velocity against the time-indexed reference, mass against the plan, mass
rate against the planned rate, attitude error, the eight applied thrusts, the tick ratio
simCnt/ctrlCnt with the scheduling series T (one lane per value), |Q|, and the 3-D path against
the plan; below them the command age of every step and its distribution
(:mod:`lander_analysis.timing`). Time axes run from release to the end of the episode (past
touchdown, marked by a dotted line), so what happens after touchdown shows; the plan is dashed.
Each in-flight re-plan that took over is a thin violet vertical line in every time panel.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from lander_analysis.episode import EpisodeAnalysis, EpisodeReport, EpisodeSeries  # noqa: E402

AXES = ("x", "y", "z")
COLOURS = ("tab:red", "tab:green", "tab:blue")
#: How the plan and the touchdown are drawn in every time panel.
PLAN_STYLE = {"ls": "--", "lw": 0.9}
TOUCHDOWN_STYLE = {"color": "0.35", "lw": 0.9, "ls": ":"}
REPLAN_STYLE = {"color": "tab:purple", "lw": 0.6, "alpha": 0.6}
LEGEND = {"fontsize": 7, "loc": "best"}


def _plan_handle():
    return Line2D([], [], color="0.2", label="plan (dashed)", **PLAN_STYLE)


def _touchdown_handle():
    return Line2D([], [], label="touchdown", **TOUCHDOWN_STYLE)


def _time_axis(ax, s: EpisodeSeries) -> None:
    """Runs from release to the end of the episode, with the touchdown marked."""
    end = s.whole.end_s if s.whole is not None else np.nan
    if np.isfinite(end) and end > 0.0:
        ax.set_xlim(0.0, end)
    if np.isfinite(s.t_f_measured_s):
        ax.axvline(s.t_f_measured_s, **TOUCHDOWN_STYLE)
    for t in s.replan_t_s:
        ax.axvline(t, **REPLAN_STYLE)
    ax.set_xlabel("t (s)")


def _legend(ax, *, plan: bool = False, **kwargs) -> None:
    handles, _labels = ax.get_legend_handles_labels()
    if plan:
        handles.append(_plan_handle())
    handles.append(_touchdown_handle())
    ax.legend(handles=handles, **{**LEGEND, **kwargs})


def _flown(s: EpisodeSeries, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, values) of a flown series over the whole episode (the window when not known)."""
    if s.whole is not None:
        return s.whole.t_s, getattr(s.whole, name)
    return s.t_s, getattr(s, name)


def _position(ax, s: EpisodeSeries, r: EpisodeReport) -> None:
    t, pos = _flown(s, "pos_world_m")
    for j in range(3):
        ax.plot(t, pos[:, j], color=COLOURS[j], label=f"r_{AXES[j]}")
        ax.plot(s.t_s, s.pos_ref_m[:, j], color=COLOURS[j], **PLAN_STYLE)
    ax.set(title=f"position (RMSE {r.rmse_position_m:.2f} m)", ylabel="m")
    _time_axis(ax, s)
    _legend(ax, plan=True)


def _velocity(ax, s: EpisodeSeries, r: EpisodeReport) -> None:
    t, vel = _flown(s, "vel_world_m_s")
    for j in range(3):
        ax.plot(t, vel[:, j], color=COLOURS[j], label=f"v_{AXES[j]}")
        ax.plot(s.t_s, s.vel_ref_m_s[:, j], color=COLOURS[j], **PLAN_STYLE)
    ax.set(title=f"velocity (RMSE {r.rmse_velocity_m_s:.2f} m/s)", ylabel="m/s")
    _time_axis(ax, s)
    _legend(ax, plan=True)


def _mass(ax, s: EpisodeSeries, r: EpisodeReport) -> None:
    t, mass = _flown(s, "mass_kg")
    ax.plot(t, mass, label="m")
    ax.plot(s.t_s, s.mass_ref_kg, color="tab:orange", label="m_ref (plan)", **PLAN_STYLE)
    ax.set(title=f"mass (RMSE {r.rmse_mass_kg:.1f} kg)", ylabel="kg")
    _time_axis(ax, s)
    _legend(ax)


def _mass_rate(ax, s: EpisodeSeries, r: EpisodeReport) -> None:
    ax.plot(s.t_mass_rate_s, s.mass_rate_kg_s, lw=0.8, label="m_dot (to touchdown)")
    ax.plot(
        s.t_mass_rate_s, s.mass_rate_ref_kg_s, color="tab:orange", label="m_dot_ref", **PLAN_STYLE
    )
    ax.set(title=f"mass rate (RMSE {r.rmse_mass_rate_kg_s:.1f} kg/s)", ylabel="kg/s")
    _time_axis(ax, s)
    _legend(ax)


def _attitude(ax, s: EpisodeSeries, r: EpisodeReport) -> None:
    t, angle = _flown(s, "attitude_error_deg")
    ax.plot(t, angle, color="tab:purple", label="angle from the reference attitude")
    ax.set(title=f"attitude error angle (RMSE {r.rmse_attitude_deg:.2f} deg)", ylabel="deg")
    _time_axis(ax, s)
    _legend(ax)


def _thrusts(ax, s: EpisodeSeries) -> None:
    w = s.whole
    t, upper, lower = (
        (w.applied_t_s, w.applied_upper_n, w.applied_lower_n)
        if w is not None
        else (s.applied_t_s, s.applied_upper_n, s.applied_lower_n)
    )
    for i in range(upper.shape[1]):
        ax.plot(t, upper[:, i], lw=0.7, label=f"upper {i + 1}")
    for i in range(lower.shape[1]):
        ax.plot(t, lower[:, i], lw=0.7, ls="--", label=f"lower {i + 1}")
    ax.set(title="applied thrusts", ylabel="N")
    _time_axis(ax, s)
    _legend(ax, fontsize=6, ncol=3)


def _scheduling(fig, cell, s: EpisodeSeries) -> None:
    """The tick ratio on top; below it, T in three lanes (0, 1, 2), one mark per sim tick."""
    inner = cell.subgridspec(2, 1, height_ratios=(3, 1), hspace=0.08)
    ax = fig.add_subplot(inner[0])
    lanes = fig.add_subplot(inner[1], sharex=ax)
    ax.plot(s.applied_t_s, s.tick_ratio, lw=0.8, label="simCnt / ctrlCnt")
    finite = np.isfinite(s.sched)
    share = np.mean(s.sched[finite] == 2.0) if finite.any() else np.nan
    ax.set(title=f"scheduling (T = 2 on {100 * share:.0f} % of ticks)", ylabel="tick ratio")
    ax.tick_params(labelbottom=False)
    _legend(ax, loc="lower right")
    if np.isfinite(s.t_f_measured_s):
        ax.axvline(s.t_f_measured_s, **TOUCHDOWN_STYLE)
    for value, colour in ((0.0, "tab:blue"), (1.0, "0.5"), (2.0, "tab:orange")):
        at = finite & (s.sched == value)
        lanes.plot(s.applied_t_s[at], s.sched[at], "|", color=colour, ms=6, mew=0.6)
    lanes.set_ylim(-0.6, 2.6)
    lanes.set_yticks([0, 1, 2])
    lanes.set_ylabel("T")
    _time_axis(lanes, s)


def _residual(ax, s: EpisodeSeries) -> None:
    ax.plot(s.applied_t_s, s.residual_q_n, lw=0.8, color="tab:brown", label="|Q|")
    ax.set(title="allocation residual |Q|", ylabel="|Q| (N)")
    _time_axis(ax, s)
    _legend(ax)


def _path_3d(ax, s: EpisodeSeries) -> None:
    """The plan wide and light, the flight thin on top of it."""
    if s.path_pos_m is not None:
        ax.plot(*s.path_pos_m.T, color="tab:orange", lw=4.0, alpha=0.4, label="planned")
    t, pos = _flown(s, "pos_world_m")
    if pos.shape[0]:
        ax.plot(*pos.T, color="tab:blue", lw=1.1, label="flown")
        ax.scatter(*pos[0], color="tab:blue", marker="o", s=18, label="release")
        if np.isfinite(s.t_f_measured_s):
            k = int(np.searchsorted(t, s.t_f_measured_s))
            k = min(k, pos.shape[0] - 1)
            ax.scatter(*pos[k], color="k", marker="x", s=30, label="touchdown")
    ax.set(title="path", xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.legend(fontsize=7, loc="upper left")


def _command_age(ax, s: EpisodeSeries, r: EpisodeReport) -> None:
    ax.step(s.applied_t_s, s.command_age_ticks, where="post", lw=0.8, color="tab:gray")
    misses = "n/a" if r.deadline_misses is None else r.deadline_misses
    ax.set(
        title=f"command age (p50 / p95 / max {r.command_age_p50_ticks:.0f} / "
        f"{r.command_age_p95_ticks:.0f} / {r.command_age_max_ticks:.0f} ticks; "
        f"{misses} deadline misses, {r.stale_ticks} stale ticks)",
        xlabel="t (s)",
        ylabel="ticks",
    )


def _age_histogram(ax, r: EpisodeReport) -> None:
    hist = r.command_age_histogram
    total = sum(hist.values()) or 1
    ax.bar(list(hist), [100.0 * n / total for n in hist.values()], color="tab:gray")
    ax.set(title="command age distribution", xlabel="ticks", ylabel="% of steps")


def episode_figure(analysis: EpisodeAnalysis, out: str | Path) -> Path:
    """Draws the figure of one episode into ``out`` (PNG) and returns its path."""
    s, r = analysis.series, analysis.report
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(15, 14), dpi=90)
    grid = fig.add_gridspec(4, 3, hspace=0.4, wspace=0.28)
    _position(fig.add_subplot(grid[0, 0]), s, r)
    _velocity(fig.add_subplot(grid[0, 1]), s, r)
    _mass(fig.add_subplot(grid[0, 2]), s, r)
    _mass_rate(fig.add_subplot(grid[1, 0]), s, r)
    _attitude(fig.add_subplot(grid[1, 1]), s, r)
    _thrusts(fig.add_subplot(grid[1, 2]), s)
    _scheduling(fig, grid[2, 0], s)
    _residual(fig.add_subplot(grid[2, 1]), s)
    _path_3d(fig.add_subplot(grid[2, 2], projection="3d"), s)
    _command_age(fig.add_subplot(grid[3, :2]), s, r)
    _age_histogram(fig.add_subplot(grid[3, 2]), r)
    fig.suptitle(
        f"episode {r.episode}: {r.outcome}"
        + (f" ({r.reason})" if r.reason else "")
        + f"; t_f guidance {r.t_f_guidance_s:.2f} s, "
        f"measured {r.t_f_measured_s:.2f} s"
        + (f"; {len(r.replan_t_s)} re-plans (violet lines)" if r.replan_t_s else "")
    )
    fig.savefig(out)
    plt.close(fig)
    return out
