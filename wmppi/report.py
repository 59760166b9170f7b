"""The report of an evaluation: the paper's Table I in Markdown, the plot, and the files written.

```python
from wmppi.evaluation import evaluate
from wmppi.report import write_results

result = evaluate("push_box", runs=5, samples=64, device="cpu")
print(write_results(result, "out/eval/push_box"))
```
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from wmppi.evaluation import EvaluationResult, PoseSummary

__all__ = ["markdown_table", "plot", "write_results"]


def _fmt_time(summary: PoseSummary) -> str:
    if summary.time_to_goal_mean is None:
        return "-"
    return f"{summary.time_to_goal_mean:.2f} ± {summary.time_to_goal_std:.2f}"


def markdown_table(result: EvaluationResult) -> str:
    """The paper's Table I as Markdown: one row per pose, then a line with the device and K.

    Time to goal is the mean ± sample standard deviation over the successful runs only, ``-`` when none
    succeeded.

    Args:
        result: the evaluation.

    Returns:
        The table, ending in a newline.
    """
    lines = ["| task | pose | runs | success rate | time to goal [s] |",
             "|---|---|---|---|---|"]
    for s in result.summaries():
        lines.append(f"| {result.task_name} | {s.pose} | {s.runs} | {s.successes}/{s.runs} "
                     f"({100.0 * s.success_rate:.0f}%) | {_fmt_time(s)} |")
    commit = f", commit {result.commit[:12]}" if result.commit else ""
    lines += ["", f"Device: {result.device} ({result.device_name}), K = {result.samples}, "
              f"time limit {result.max_time:g} s, seeds {result.seed}..{result.seed + result.runs - 1} per pose"
              f"{commit}. Time to goal: mean ± std over the successful runs"
              + (f"; a success held {result.hold_time:g} s." if result.hold_time > 0.0 else ".")]
    return "\n".join(lines) + "\n"


def _footprint(half, yaw):
    hx, hy = half[0], half[1]
    corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
    c, s = math.cos(yaw), math.sin(yaw)
    return corners @ np.array([[c, s], [-s, c]])


def plot(result: EvaluationResult, path: str | Path) -> Path:
    """Draw the evaluation into a PNG: the object's x-y paths, and its minimum cost and eta over time.

    The top panel shows every episode's path of the success actor (solid: success, dashed: failure), its start
    (circle) and the goal (star), and the task's fixed obstacles where the task is known; the bottom panels
    show the minimum rollout cost and eta against simulated time (``step * dt``).

    Args:
        result: the evaluation.
        path: the PNG file to write.

    Returns:
        ``path``.
    """
    # The Agg canvas directly, without pyplot: no GUI backend, no global figure state, the caller's backend
    # is left alone.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    path = Path(path)
    fig = Figure(figsize=(11, 9), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, height_ratios=(1.4, 1.0))
    ax_xy = fig.add_subplot(grid[0, :])
    ax_cost = fig.add_subplot(grid[1, 0])
    ax_eta = fig.add_subplot(grid[1, 1])
    poses = list(result.poses) or list(dict.fromkeys(e.pose for e in result.episodes))
    colors = {p: f"C{i % 10}" for i, p in enumerate(poses)}
    task = result.task
    if task is not None:
        for p in poses:
            pose = task.poses.get(p)
            if pose is None:
                continue
            for obj in task.objects:
                if obj.fixed and obj.name in pose.actors:
                    x, y, yaw = pose.actors[obj.name]
                    xy = _footprint(obj.half_extents, yaw) + (x, y)
                    ax_xy.fill(xy[:, 0], xy[:, 1], color=colors[p], alpha=0.15, lw=1.0, ec=colors[p])
            gx, gy, _ = pose.goal
            ax_xy.plot([gx], [gy], marker="*", ms=16, color=colors[p], mec="k", ls="none", zorder=5)
    for e in result.episodes:
        c = colors.get(e.pose, "k")
        ls = "-" if e.success else "--"
        if len(e.path):
            ax_xy.plot(e.path[:, 0], e.path[:, 1], ls=ls, color=c, lw=1.0, alpha=0.8)
            ax_xy.plot([e.path[0, 0]], [e.path[0, 1]], marker="o", ms=6, color=c, mec="k", ls="none", zorder=4)
        t = (np.arange(len(e.costs)) + 1) * result.dt
        if len(e.costs):
            ax_cost.plot(t, e.costs, ls=ls, color=c, lw=0.8, alpha=0.8)
        t = (np.arange(len(e.etas)) + 1) * result.dt
        if len(e.etas):
            ax_eta.plot(t, e.etas, ls=ls, color=c, lw=0.8, alpha=0.8)
    handles = [Line2D([], [], color=colors[p], label=f"pose {p}") for p in poses]
    handles += [Line2D([], [], color="k", ls="-", label="success"),
                Line2D([], [], color="k", ls="--", label="failure"),
                Line2D([], [], color="grey", marker="o", ls="none", mec="k", label="start"),
                Line2D([], [], color="grey", marker="*", ms=12, ls="none", mec="k", label="goal")]
    ax_xy.legend(handles=handles, loc="best", fontsize="small")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x [m]")
    ax_xy.set_ylabel("y [m]")
    ax_xy.grid(True, alpha=0.3)
    summary = ", ".join(f"pose {s.pose}: {s.successes}/{s.runs}" for s in result.summaries())
    ax_xy.set_title(f"{result.task_name}: object paths ({summary}; K = {result.samples}, {result.device})")
    costs = np.concatenate([e.costs for e in result.episodes if len(e.costs)] or [np.zeros(0)])
    if costs.size and np.all(np.isfinite(costs)) and np.all(costs > 0.0):
        ax_cost.set_yscale("log")
    ax_cost.set_xlabel("time [s]")
    ax_cost.set_ylabel("min rollout cost")
    ax_cost.grid(True, alpha=0.3)
    ax_cost.set_title("minimum cost")
    if task is not None:
        cfg = task.mppi_config()
        for bound in (cfg.eta_lower, cfg.eta_upper):
            ax_eta.axhline(bound, color="grey", ls=":", lw=1.0)
    ax_eta.set_xlabel("time [s]")
    ax_eta.set_ylabel("eta")
    ax_eta.grid(True, alpha=0.3)
    ax_eta.set_title("eta (dotted: target band)" if task is not None else "eta")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=100)
    return path


def write_results(result: EvaluationResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``results.json``, ``table.md`` and ``TASK.png`` into ``out_dir`` (created if missing).

    Args:
        result: the evaluation.
        out_dir: the folder.

    Returns:
        ``{"json": ..., "table": ..., "plot": ...}``: the paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "results.json", "table": out / "table.md", "plot": out / f"{result.task_name}.png"}
    tmp = paths["json"].with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result.to_dict(), indent=2, allow_nan=False) + "\n")
    os.replace(tmp, paths["json"])
    paths["table"].write_text(markdown_table(result))
    plot(result, paths["plot"])
    return paths
