"""The thesis figures of a run (chapter 7), drawn with matplotlib's Agg canvas and no pyplot state.

- :func:`plot_velocity_response`: base velocity (black) and EE velocity (black, dotted) along one
  axis of ``base_link`` with F_ext (red) and F_obs (blue) on a second y axis, as thesis Figs
  7.2–7.4,
  7.6, 7.9 and 7.11; :func:`plot_velocity_figure` stacks the axes that matter for the run.
- :func:`plot_costmap`: the local costmap (published 0–100 scale) at the closest approach with the
  base footprint and the true obstacle outlines, cells of the base and lethal cells shown as 120
  (dark red) as in thesis Fig. 7.7.
- :func:`plot_trajectory`: top-down paths of base, board and human over the obstacles.

Every plotting function takes a run (anything :func:`loadshare.report.rundata.load_run` accepts)
and an optional ``ax=``, and returns a small dataclass of what it drew. Figures are created with
:func:`new_figure` (a ``Figure`` on its own Agg canvas), never through ``pyplot``.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon, Rectangle
from matplotlib.path import Path as MplPath

from loadshare.errors import ParameterError
from loadshare.report.atomic import atomic_path
from loadshare.report.costmap_replay import CostmapReplay, CostmapSnapshot
from loadshare.report.rundata import RunData, load_run

Axis = Literal["x", "y", "yaw"]
EeVelocity = Literal["absolute", "relative"]
# axis -> (index in the base twist, index in the 6-vector twist/wrench, index in F_obs (fx, fy, τz))
_AXIS_INDEX: dict[str, tuple[int, int, int]] = {"x": (0, 0, 0), "y": (1, 1, 1), "yaw": (2, 5, 2)}
_AXIS_LABEL = {
    "x": ("v_x [m/s]", "F_x [N]"),
    "y": ("v_y [m/s]", "F_y [N]"),
    "yaw": ("ω_z [rad/s]", "τ_z [N·m]"),
}
COLOR_FEXT = "#d62728"  # red, as the thesis
COLOR_FOBS = "#1f4fd6"  # blue, as the thesis
COLOR_OBSTACLE = "#8c6d46"
COLOR_BOARD = "#a0522d"
COLOR_HUMAN = "#2a7ab0"
FIG7_7_LETHAL_DISPLAY = 120  # thesis Fig. 7.7 shows base and obstacle cells as 120 (dark red)


def new_figure(width_in: float = 8.0, height_in: float = 4.0, dpi: float = 100.0) -> Figure:
    """A figure on its own Agg canvas (no pyplot, no global state)."""
    fig = Figure(figsize=(width_in, height_in), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def figure_png(fig: Figure, dpi: float | None = None) -> bytes:
    """The figure as PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def save_figure(fig: Figure, path: Path, dpi: float | None = None) -> Path:
    """Save ``fig`` as PNG at ``path`` atomically."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return path


def _axes(ax: Axes | None, width_in: float = 8.0, height_in: float = 4.0) -> Axes:
    return ax if ax is not None else new_figure(width_in, height_in).add_subplot()


# --------------------------------------------------------------------------------------------------
# velocity responses (thesis Figs 7.2–7.4, 7.6, 7.9, 7.11)
# --------------------------------------------------------------------------------------------------
@dataclass
class VelocityPlot:
    """What :func:`plot_velocity_response` drew.

    Attributes:
        ax: the velocity axes; ``ax_force`` its twin with the forces.
        lines: ``base``, ``ee``, ``f_ext``, ``f_obs`` lines (x data: time [s]).
        axis: the axis drawn.
    """

    ax: Axes
    ax_force: Axes
    lines: dict[str, Line2D]
    axis: str


def velocity_signals(run: object, axis: Axis, ee: EeVelocity = "absolute") -> dict[str, np.ndarray]:
    """Time and the four signals of one velocity-response plot, all in ``base_link`` axes.

    Args:
        run: a run (see :func:`load_run`).
        axis: ``x``, ``y`` (linear) or ``yaw`` (angular z).
        ee: ``absolute`` grasp velocity (world velocity of the EE in base axes) or ``relative``
            to the
            base (the Ẋ_ee of (6.4)).

    Returns:
        ``t_s``, ``base``, ``ee`` [m/s or rad/s], ``f_ext``, ``f_obs`` [N or N·m].
    """
    if axis not in _AXIS_INDEX:
        raise ParameterError("axis", axis, f"must be one of {', '.join(_AXIS_INDEX)}")
    if ee not in ("absolute", "relative"):
        raise ParameterError("ee", ee, "must be 'absolute' or 'relative'")
    r = load_run(run)
    i3, i6, iobs = _AXIS_INDEX[axis]
    ee_key = "grasp_twist_base" if ee == "absolute" else "grasp_twist_rel_base"
    return {
        "t_s": r.t_s,
        "base": np.asarray(r["base_twist_base"])[:, i3],
        "ee": np.asarray(r[ee_key])[:, i6],
        "f_ext": np.asarray(r["wrench_ext"])[:, i6],
        "f_obs": np.asarray(r["wrench_obs"])[:, iobs],
    }


def plot_velocity_response(
    run: object, axis: Axis = "x", *, ee: EeVelocity = "absolute", ax: Axes | None = None
) -> VelocityPlot:
    """Velocity of base and EE with F_ext and F_obs along one ``base_link`` axis over time.

    Thesis colours: base black, EE black dotted, F_ext red, F_obs blue (Figs 7.6, 7.9, 7.11).
    """
    s = velocity_signals(run, axis, ee)
    ax = _axes(ax)
    v_label, f_label = _AXIS_LABEL[axis]
    lines = {
        "base": ax.plot(s["t_s"], s["base"], color="black", lw=1.4, label="base")[0],
        "ee": ax.plot(s["t_s"], s["ee"], color="black", lw=1.4, ls=":", label="EE")[0],
    }
    ax.set_xlabel("t [s]")
    ax.set_ylabel(v_label)
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.grid(True, alpha=0.3)
    ax_f = ax.twinx()
    lines["f_ext"] = ax_f.plot(s["t_s"], s["f_ext"], color=COLOR_FEXT, lw=1.0, label="F_ext")[0]
    lines["f_obs"] = ax_f.plot(s["t_s"], s["f_obs"], color=COLOR_FOBS, lw=1.0, label="F_obs")[0]
    ax_f.set_ylabel(f_label)
    _align_zero(ax, ax_f)
    ax.legend(
        handles=list(lines.values()),
        loc="lower left",
        bbox_to_anchor=(0.0, 1.0),
        fontsize=8,
        ncol=4,
        frameon=False,
        borderaxespad=0.1,
    )
    return VelocityPlot(ax=ax, ax_force=ax_f, lines=lines, axis=axis)


def _align_zero(ax1: Axes, ax2: Axes) -> None:
    """Put zero at the same height on both y axes (so force and velocity signs read together)."""
    lims = []
    for a in (ax1, ax2):
        lo, hi = a.get_ylim()
        m = max(abs(lo), abs(hi), 1e-9)
        lims.append((min(lo, 0.0) / m, max(hi, 0.0) / m, m))
    lo = min(l[0] for l in lims)
    hi = max(l[1] for l in lims)
    for a, (_, _, m) in zip((ax1, ax2), lims, strict=True):
        a.set_ylim(lo * m, hi * m)


def thesis_axes(run: object, share: float = 0.2) -> tuple[Axis, ...]:
    """The axes worth a velocity panel: peak |F_ext| or |F_obs| at least ``share`` of the largest.

    Torques count as forces at 1 m lever. At least ``x`` is returned (a run with no force at all).
    """
    r = load_run(run)
    ext = np.abs(np.asarray(r["wrench_ext"])) if len(r.t_s) else np.zeros((1, 6))
    obs = np.abs(np.asarray(r["wrench_obs"])) if len(r.t_s) else np.zeros((1, 3))
    peak = {
        a: max(float(ext[:, i6].max(initial=0.0)), float(obs[:, io].max(initial=0.0)))
        for a, (_, i6, io) in _AXIS_INDEX.items()
    }
    top = max(peak.values())
    axes: tuple[Axis, ...] = ("x", "y", "yaw")
    chosen = tuple(a for a in axes if top > 0 and peak[a] >= share * top)
    return chosen or ("x",)


def plot_velocity_figure(
    run: object,
    axes: tuple[Axis, ...] | None = None,
    *,
    ee: EeVelocity = "absolute",
    fig: Figure | None = None,
) -> Figure:
    """One figure with a velocity-response panel per axis (TOP x, BOTTOM y, as Figs 7.9/7.11)."""
    r = load_run(run)
    axes = thesis_axes(r) if axes is None else axes
    fig = fig if fig is not None else new_figure(9.0, 2.8 * len(axes) + 0.6, 100.0)
    grid = fig.subplots(len(axes), 1, sharex=True, squeeze=False)
    for a, ax in zip(axes, grid[:, 0], strict=True):
        plot_velocity_response(r, a, ee=ee, ax=ax)
        if ax is not grid[-1, 0]:
            ax.set_xlabel("")
    fig.suptitle(
        f"{r.name}: velocity response of base and EE to F_ext and F_obs ({ee} EE velocity)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------------------------
# costmap at the closest approach (thesis Fig. 7.7)
# --------------------------------------------------------------------------------------------------
@dataclass
class CostmapPlot:
    """What :func:`plot_costmap` drew.

    Attributes:
        ax: the axes; ``image`` the costmap (display values: cost 0–100, base and lethal cells 120).
        snapshot: the costmap shown; ``row``: the recording row of the robot pose drawn.
        footprint: the base outline; ``obstacles``: the true obstacle outlines.
    """

    ax: Axes
    image: AxesImage
    snapshot: CostmapSnapshot
    row: int
    footprint: Polygon
    obstacles: list[Polygon] = field(default_factory=list)


def fig7_7_display_grid(snapshot: CostmapSnapshot, footprint_odom: np.ndarray) -> np.ndarray:
    """Costs as thesis Fig. 7.7 shows them: lethal cells and the base's cells 120, unknown NaN."""
    g = snapshot.grid.astype(np.float64)
    ny, nx = g.shape
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny))
    centres = np.stack(
        [
            snapshot.origin_m[0] + (ii.ravel() + 0.5) * snapshot.resolution_m,
            snapshot.origin_m[1] + (jj.ravel() + 0.5) * snapshot.resolution_m,
        ],
        axis=1,
    )
    under = MplPath(footprint_odom).contains_points(centres).reshape(ny, nx)
    out = g.copy()
    out[(g >= 100) | under] = FIG7_7_LETHAL_DISPLAY
    out[g < 0] = np.nan
    return out


def plot_costmap(
    run: object,
    *,
    t_s: float | None = None,
    snapshot: CostmapSnapshot | None = None,
    ax: Axes | None = None,
) -> CostmapPlot:
    """The local costmap at ``t_s`` (default: the closest approach) with footprint and obstacles.

    Args:
        run: a run.
        t_s: time to show; default the row of smallest clearance.
        snapshot: a costmap to show instead of replaying one (its time picks the robot pose).
        ax: axes to draw in.
    """
    r = load_run(run)
    if snapshot is None:
        k = (
            r.closest_approach_index()
            if t_s is None
            else int(np.clip(np.searchsorted(r.t_s, t_s), 0, len(r.t_s) - 1))
        )
        snapshot = CostmapReplay(r).at(float(r.t_s[k]))
    else:
        k = int(np.clip(np.searchsorted(r.t_s, snapshot.t_s), 0, len(r.t_s) - 1))
    ax = _axes(ax, 6.0, 5.2)
    fp = r.footprint_outline_m(k)
    shown = fig7_7_display_grid(snapshot, fp)
    image = ax.imshow(
        shown,
        origin="lower",
        extent=snapshot.extent_m,
        cmap="jet",
        vmin=0.0,
        vmax=FIG7_7_LETHAL_DISPLAY,
        interpolation="nearest",
    )
    ax.figure.colorbar(
        image, ax=ax, label="cost (0–100; base and lethal cells shown as 120)", shrink=0.85
    )
    footprint = Polygon(fp, closed=True, fill=False, ec="white", lw=1.5, ls="--", label="footprint")
    ax.add_patch(footprint)
    obstacles = []
    for o in r.obstacle_outlines_m(k):
        patch = Polygon(o, closed=True, fill=False, ec="white", lw=1.2)
        ax.add_patch(patch)
        obstacles.append(patch)
    x0, x1, y0, y1 = snapshot.extent_m
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (odom) [m]")
    ax.set_ylabel("y (odom) [m]")
    clearance = float(r["clearance_m"][k]) if "clearance_m" in r else float("nan")
    ax.set_title(
        f"{r.name}: costmap at t = {r.t_s[k]:.2f} s, clearance {clearance:.3f} m "
        f"({snapshot.resolution_m * 100:.0f} cm cells, from {snapshot.source})",
        fontsize=9,
    )
    return CostmapPlot(
        ax=ax, image=image, snapshot=snapshot, row=k, footprint=footprint, obstacles=obstacles
    )


# --------------------------------------------------------------------------------------------------
# top-down trajectory
# --------------------------------------------------------------------------------------------------
@dataclass
class TrajectoryPlot:
    """What :func:`plot_trajectory` drew.

    Attributes:
        ax: the axes.
        base, human, hand: paths of the base centre, the human's body and hand (odom x, y).
        boards: board segments (grasp to board end) every ``every_s``.
        footprints: base outlines every ``every_s``; ``obstacles``: obstacle outlines at the start.
    """

    ax: Axes
    base: Line2D
    human: Line2D
    hand: Line2D
    boards: LineCollection
    footprints: list[Polygon] = field(default_factory=list)
    obstacles: list[Polygon] = field(default_factory=list)


def _region_patch(region: Any, **kw: Any) -> Rectangle | None:
    if not region:
        return None
    (x0, x1), (y0, y1) = region["x_m"], region["y_m"]
    return Rectangle((x0, y0), x1 - x0, y1 - y0, **kw)


def scene_bounds_m(run: object, margin_m: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper (x, y) corners [m] of everything a top-down view of the run shows."""
    r = load_run(run)
    n = len(r.t_s)
    pts = (
        [
            np.asarray(r["base_pose_odom"])[:, :2],
            np.asarray(r["board_end_position_odom"])[:, :2],
            np.asarray(r["human_body_position_odom"])[:, :2],
        ]
        if n
        else []
    )
    pts += [r.footprint_outline_m(k) for k in (0, n - 1)] if n else []
    pts += [o for k in ((0, n - 1) if n else ()) for o in r.obstacle_outlines_m(k)]
    allp = np.concatenate(pts) if pts else np.zeros((1, 2))
    return allp.min(axis=0) - margin_m, allp.max(axis=0) + margin_m


def plot_trajectory(run: object, *, every_s: float = 2.0, ax: Axes | None = None) -> TrajectoryPlot:
    """Top-down paths of base, board and human over the obstacles (odom frame)."""
    r = load_run(run)
    ax = _axes(ax, 8.0, 6.0)
    t = r.t_s
    n = len(t)
    for key, color, label in (
        ("success_region", "tab:green", "success region"),
        ("passage_region", "0.5", "passage"),
    ):
        region = _region_patch(r.meta.get(key), fill=False, ec=color, ls="--", lw=1.0, label=label)
        if region is not None:
            ax.add_patch(region)
    obstacles = []
    for o in r.obstacle_outlines_m(0) if n else []:
        patch = Polygon(o, closed=True, fc=COLOR_OBSTACLE, ec="black", lw=0.8, alpha=0.9)
        ax.add_patch(patch)
        obstacles.append(patch)
    if (
        n
        and "obstacle_positions_odom" in r
        and np.ptp(np.asarray(r["obstacle_positions_odom"])[..., :2], axis=0).max(initial=0.0)
        > 1e-6
    ):
        for o in r.obstacle_outlines_m(n - 1):
            ax.add_patch(Polygon(o, closed=True, fill=False, ec=COLOR_OBSTACLE, ls=":", lw=0.8))
    step = max(1, round(every_s / (t[1] - t[0]))) if n > 1 else 1
    rows = list(range(0, n, step)) + ([n - 1] if n and (n - 1) % step else [])
    footprints = []
    for k in rows:
        patch = Polygon(r.footprint_outline_m(k), closed=True, fill=False, ec="0.55", lw=0.7)
        ax.add_patch(patch)
        footprints.append(patch)
    grasp = np.asarray(r["grasp_position_odom"])[:, :2] if n else np.zeros((0, 2))
    end = np.asarray(r["board_end_position_odom"])[:, :2] if n else np.zeros((0, 2))
    boards = LineCollection(
        [np.stack([grasp[k], end[k]]) for k in rows], colors=COLOR_BOARD, lw=2.0, label="board"
    )
    ax.add_collection(boards)
    pose = np.asarray(r["base_pose_odom"]) if n else np.zeros((0, 3))
    body = np.asarray(r["human_body_position_odom"]) if n else np.zeros((0, 2))
    hand_xy = np.asarray(r["human_hand_position_odom"])[:, :2] if n else np.zeros((0, 2))
    base = ax.plot(pose[:, 0], pose[:, 1], color="black", lw=1.5, label="base centre")[0]
    human = ax.plot(body[:, 0], body[:, 1], color=COLOR_HUMAN, lw=1.2, label="human")[0]
    hand = ax.plot(hand_xy[:, 0], hand_xy[:, 1], color=COLOR_HUMAN, lw=0.8, ls=":", label="hand")[0]
    if n:
        ax.plot(*pose[0, :2], "o", color="black", ms=4)
        ax.plot(*pose[-1, :2], "s", color="black", ms=4)
    if n:
        lo, hi = scene_bounds_m(r)
        ax.update_datalim(np.array([lo, hi]))
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x (odom) [m]")
    ax.set_ylabel("y (odom) [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.set_title(f"{r.name}: top-down trajectory (outlines every {every_s:g} s)", fontsize=10)
    return TrajectoryPlot(
        ax=ax,
        base=base,
        human=human,
        hand=hand,
        boards=boards,
        footprints=footprints,
        obstacles=obstacles,
    )


# --------------------------------------------------------------------------------------------------
# the plots of one run, as files
# --------------------------------------------------------------------------------------------------
PLOT_FILES = ("velocity.png", "costmap_closest.png", "trajectory.png")


def run_figures(run: object) -> dict[str, Figure]:
    """The thesis figures of a run by file name (see :data:`PLOT_FILES`)."""
    r = load_run(run).require_rows("plots")
    figs: dict[str, Figure] = {"velocity.png": plot_velocity_figure(r)}
    fig = new_figure(6.4, 5.2)
    plot_costmap(r, ax=fig.add_subplot())
    fig.tight_layout()
    figs["costmap_closest.png"] = fig
    lo, hi = scene_bounds_m(r)
    span = np.maximum(hi - lo, 1e-3)
    fig = new_figure(9.0, float(np.clip(7.0 * span[1] / span[0], 3.0, 8.0)) + 1.0)
    plot_trajectory(r, ax=fig.add_subplot())
    fig.tight_layout()
    figs["trajectory.png"] = fig
    return figs


def write_plots(result_or_recording: object, out_dir: str | Path, dpi: float = 110.0) -> list[Path]:
    """Write the run's thesis figures as PNG files into ``out_dir`` (each atomically).

    Args:
        result_or_recording: a sim ``Result``, a ``Recording``, a run folder or arrays.
        out_dir: folder to write ``velocity.png``, ``costmap_closest.png``, ``trajectory.png`` into.
        dpi: resolution.

    Returns:
        The paths written.
    """
    out = Path(out_dir)
    return [
        save_figure(fig, out / name, dpi) for name, fig in run_figures(result_or_recording).items()
    ]


__all__ = [
    "PLOT_FILES",
    "CostmapPlot",
    "RunData",
    "TrajectoryPlot",
    "VelocityPlot",
    "figure_png",
    "new_figure",
    "plot_costmap",
    "plot_trajectory",
    "plot_velocity_figure",
    "plot_velocity_response",
    "run_figures",
    "save_figure",
    "scene_bounds_m",
    "thesis_axes",
    "velocity_signals",
    "write_plots",
]
