"""Every shipped task builds and runs a few planning steps on the CPU."""

import numpy as np
import pytest

from wmppi.planner import Planner
from wmppi.task import TASKS_DIR, load_task
from wmppi.world import SimulatedWorld

TASKS = sorted(p.stem for p in TASKS_DIR.glob("*.yaml"))


def test_the_paper_tasks_ship():
    assert {"push_box", "push_sphere", "push_box_diffdrive", "pick"} <= set(TASKS)


@pytest.mark.parametrize("name", TASKS)
def test_task_builds_and_plans(name):
    task = load_task(name)
    for pose in task.poses:
        task.pose(pose)
    planner = Planner(task, samples=8, device="cpu", trace_body=task.success.actor)
    world = SimulatedWorld(task, device="cpu")
    lower = np.array([c.lower for c in task.robot.controls])
    upper = np.array([c.upper for c in task.robot.controls])
    for _ in range(3):
        u = planner.compute_action(world.observe())
        assert np.all(np.isfinite(u)) and np.all(u >= lower - 1e-6) and np.all(u <= upper + 1e-6)
        world.apply(u)
        world.advance()
    d = planner.diagnostics()
    assert d.iteration == 3 and np.isfinite(d.min_cost) and d.bad_samples == 0
    trace = planner.best_trace()
    assert trace.shape == (task.mppi_config().horizon, 3) and np.all(np.isfinite(trace))
    assert np.all(np.isfinite(world.observe().joint_q))
