"""Gradient-refined MPPI: tape gradients against finite differences, refinement lowers the cost, steps=0 is MPPI."""

import dataclasses

import numpy as np
import pytest
import warp as wp

from wmppi.analytic import PointMassRollout
from wmppi.config import ConfigError
from wmppi.planner import Planner
from wmppi.refine import TapeRefiner
from wmppi.refine_config import RefineConfig
from wmppi.task import load_task
from wmppi.world import SimulatedWorld


@wp.kernel
def _total(step_costs: wp.array2d[float], terminal: wp.array[float], out: wp.array[float]):
    k, t = wp.tid()
    wp.atomic_add(out, k, step_costs[k, t])
    if t == 0:
        wp.atomic_add(out, k, terminal[k])


def test_point_mass_tape_gradient_matches_finite_differences(rng):
    K, T = 3, 10
    rollout = PointMassRollout(start=[0.1, -0.2, 0.3, 0.0], goal=[1.0, 2.0], dt=0.1, weights=[1.0, 0.5, 0.1, 3.0])
    controls = wp.array(rng.normal(size=(K, T, 2)).astype(np.float32), requires_grad=True)
    step_costs = wp.zeros((K, T), dtype=float, requires_grad=True)
    terminal = wp.zeros(K, dtype=float, requires_grad=True)
    total = wp.zeros(K, dtype=float, requires_grad=True)
    tape = wp.Tape()
    with tape:
        rollout.rollout(controls, step_costs, terminal)
        wp.launch(_total, dim=(K, T), inputs=[step_costs, terminal, total])
    tape.backward(grads={total: wp.ones_like(total)})
    grad = controls.grad.numpy()
    assert np.abs(grad).max() > 0.1

    def cost(u):
        sc, te, to = wp.zeros((K, T), dtype=float), wp.zeros(K, dtype=float), wp.zeros(K, dtype=float)
        rollout.rollout(wp.array(u.astype(np.float32)), sc, te)
        wp.launch(_total, dim=(K, T), inputs=[sc, te, to])
        return to.numpy().astype(np.float64)

    u0 = controls.numpy().astype(np.float64)
    eps = 1e-2
    for k, t, i in [(0, 0, 0), (1, 4, 1), (2, 9, 0), (0, 7, 1)]:
        a, b = u0.copy(), u0.copy()
        a[k, t, i] += eps
        b[k, t, i] -= eps
        fd = (cost(a)[k] - cost(b)[k]) / (2 * eps)
        assert grad[k, t, i] == pytest.approx(fd, rel=0.1, abs=1e-3)


@pytest.fixture(scope="module")
def task():
    return load_task("push_box")


@pytest.mark.parametrize("solver", ["featherstone", "semi_implicit"])
def test_newton_tape_gradient_matches_finite_differences_without_contact(task, solver):
    # the box far away: the base moves freely, the cost is smooth in its commands
    pose = dataclasses.replace(task.poses["1"], actors=dict(task.poses["1"].actors, box=(-3.0, 3.0, 0.0)))
    t = dataclasses.replace(task, poses={"1": pose},
                            objective=tuple(o for o in task.objective if o.type in ("body_distance", "goal_distance")))
    options = {"joint_attach_ke": 1.0e4, "joint_attach_kd": 1.0e3} if solver == "semi_implicit" else {}
    refiner = TapeRefiner(t, RefineConfig(steps=1, solver=solver, solver_options=options), horizon=6)
    plan = np.tile([0.2, -0.1, 0.3], (6, 1))
    cost, grad = refiner.gradient(plan)
    assert np.isfinite(cost) and np.all(np.isfinite(grad))
    eps = 2e-2
    checked = 0
    for step, i in [(0, 0), (1, 1), (2, 0), (3, 2)]:
        a, b = plan.copy(), plan.copy()
        a[step, i] += eps
        b[step, i] -= eps
        fd = (refiner.plan_cost(a) - refiner.plan_cost(b)) / (2 * eps)
        if abs(fd) > 1e-3:
            assert grad[step, i] == pytest.approx(fd, rel=0.1), (step, i, grad[step, i], fd)
            checked += 1
    assert checked >= 2


def test_refinement_lowers_the_cost_of_the_plan(task, device):
    # on every device the refinement steps, forward and backward, replay inside the iteration's captured graph
    planner = Planner(task, samples=16, device=device, seed=3, refine={"steps": 3, "learning_rate": 0.1})
    assert planner.mppi.captured
    world = SimulatedWorld(task, device=device, seed=3)
    for _ in range(3):
        world.apply(planner.compute_action(world.observe()))
        world.advance()
    d = planner.refine_diagnostics()
    assert d.accepted_steps > 0 and d.steps == 3
    assert d.cost_after < d.cost_before
    # and the plan kept is the refined one: its cost in the refinement model is the reported one
    kept = planner.mppi.plan_star_numpy()
    assert planner.refiner.plan_cost(kept) == pytest.approx(d.cost_after, rel=1e-4)


def test_refinement_off_is_plain_mppi_bit_for_bit(task):
    plans = []
    for refine in (None, {"steps": 0}):
        planner = Planner(task, samples=16, device="cpu", seed=2, refine=refine)
        world = SimulatedWorld(task, device="cpu", seed=2)
        us = []
        for _ in range(4):
            u = planner.compute_action(world.observe())
            us.append(u)
            world.apply(u)
            world.advance()
        assert planner.refiner is None and planner.refine_diagnostics() is None
        plans.append(np.array(us))
    np.testing.assert_array_equal(plans[0], plans[1])


def test_refinement_of_pick_stays_finite_and_a_diverging_model_changes_nothing():
    # pick's refinement model (Featherstone) needs its refine section's armature: without it the rollout diverges, and
    # then the refinement must leave MPPI's plan exactly as it was (no NaN leaves the planner)
    task = load_task("pick")
    plans = {}
    for name, refine in (("plain", None), ("armature", {"steps": 1}), ("diverging", {"steps": 1, "armature": 0.0})):
        planner = Planner(task, samples=8, device="cpu", seed=1, refine=refine)
        world = SimulatedWorld(task, device="cpu", seed=1)
        for _ in range(2):
            u = planner.compute_action(world.observe())
            world.apply(u)
            world.advance()
        plans[name] = planner.mppi.plan_star_numpy()
        d = planner.refine_diagnostics()
        if name == "armature":
            assert np.isfinite(d.cost_before) and d.accepted_steps == 1 and d.cost_after < d.cost_before
        if name == "diverging":
            assert not np.isfinite(d.cost_before) and d.accepted_steps == 0
    assert np.isfinite(plans["armature"]).all()
    np.testing.assert_array_equal(plans["diverging"], plans["plain"])
    assert np.abs(plans["armature"] - plans["plain"]).max() > 0.0


def test_refinement_model_takes_its_own_substeps_and_armature(task):
    planner = Planner(task, samples=8, device="cpu", refine={"steps": 1, "substeps": 6, "armature": 0.25})
    sim = planner.refiner.sim
    assert sim.substeps == 6 and planner.rollout.sim.substeps == task.simulation.substeps
    assert len(sim.step_solvers) == 6 * planner.config.horizon
    assert sim.task.simulation.armature == 0.25 and planner.rollout.sim.task.simulation.armature == 0.0


def test_bad_refine_options_name_the_field(task):
    with pytest.raises(ConfigError, match=r"'refine.solver'"):
        task.refine_config(solver="xpbd")
    with pytest.raises(ConfigError, match=r"'refine.steps'"):
        task.refine_config(steps=-1)
    with pytest.raises(ConfigError, match=r"'refine.lr'"):
        task.refine_config(lr=0.1)
    with pytest.raises(ConfigError, match=r"'refine.substeps'"):
        task.refine_config(substeps=0)
    with pytest.raises(ConfigError, match=r"'refine.armature'"):
        task.refine_config(armature=-1.0)


ARM_URDF = """<?xml version="1.0"?>
<robot name="planar_arm">
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <link name="upper"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.002" iyy="0.015" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="fore"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"><inertial><mass value="0.05"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="50" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="30" velocity="2"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="fore"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""

ARM_TASK = """
name: reach
simulation: {solver: featherstone, dt: 0.04, substeps: 4}
robots:
  - name: arm
    urdf: planar_arm.urdf
    base: fixed
    collapse_fixed_joints: false
    gravity_compensation: false
    initial_joints: {elbow: 0.8}
    controls:
      - {joint: shoulder, mode: velocity, lower: -1.5, upper: 1.5, gain: 5.0}
      - {joint: elbow, mode: velocity, lower: -1.5, upper: 1.5, gain: 2.0}
objects:
  - {name: target, shape: sphere, size: [0.03], goal_marker: true}
poses:
  "1": {actors: {arm: [0, 0, 0]}, goal: [0.2, 0.45, 0.0], goal_height: 0.1}
objective:
  - {type: goal_distance, actor: arm/tip, weight: 1.0}
mppi: {samples: 16, horizon: 6, n_knots: 3}
success: {actor: arm/tip, position_tolerance: 0.03}
"""


def test_featherstone_gradient_with_a_changing_mass_matrix(tmp_path):
    # a two-link arm: its mass matrix changes with the elbow angle at every substep, so a solver that shared
    # its factorisation across the recorded steps would give wrong gradients
    (tmp_path / "planar_arm.urdf").write_text(ARM_URDF)
    (tmp_path / "reach.yaml").write_text(ARM_TASK)
    task = load_task(tmp_path / "reach.yaml")
    refiner = TapeRefiner(task, RefineConfig(steps=1, solver="featherstone"), horizon=6)
    plan = np.tile([0.8, -1.2], (6, 1))
    cost, grad = refiner.gradient(plan)
    eps = 1e-2
    for step, i in [(0, 0), (0, 1), (2, 1), (4, 0)]:
        a, b = plan.copy(), plan.copy()
        a[step, i] += eps
        b[step, i] -= eps
        fd = (refiner.plan_cost(a) - refiner.plan_cost(b)) / (2 * eps)
        assert abs(fd) > 1e-3
        assert grad[step, i] == pytest.approx(fd, rel=0.1), (step, i, grad[step, i], fd)
