"""Can pick's world hold and carry the cube at all? Two planner-free checks in one simulated world.

``grip``: the cube is placed between the pads in the air and the fingers are commanded shut; the hand is held
still for 2 s, lifted for 1 s (panda_joint2 -0.4 rad/s, panda_joint4 +0.4 rad/s) and carried for 1 s by the
base (0.3 m/s in x and in y). Each trial draws the world's randomization (mass, friction, size) from its seed
and offsets the cube by up to 5 mm sideways and 20 deg in yaw. A trial carries the cube if, at the end, it is
above 0.9 m and within 3 cm of the grasp point sideways.

``scripted``: a resolved-rate inverse-kinematics controller (finite-difference Jacobian of pytorch-kinematics'
forward kinematics, damped least squares, hand speed at most ``--speed``) drives the base 1 s forward, puts the
hand 6 cm above the cube, squares it to the cube's faces, descends, closes the fingers for 0.5 s, lifts to
0.6 m and carries the cube to the goal. It prints the phases and the time the cube reaches the goal (5 cm).

    python benchmarks/pick_physics.py grip --fingers velocity effort:10 --trials 8
    python benchmarks/pick_physics.py scripted --iterations 8 12
    python benchmarks/pick_physics.py grip --trials 16 --order serial jacobi

Without ``--fingers`` the task's own finger controls are used; ``effort:F`` closes with F newtons per finger,
``velocity`` at the control's lower limit. ``--order``: Newton's (``serial``) or the rollouts' ``xpbd.jacobi``
(``jacobi``), each stepped in the world.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import sys
from pathlib import Path

import numpy as np
import warp as wp

from wmppi.actors import ControlConfig
from wmppi.episode import yaw_of
from wmppi.robot import RobotDescription
from wmppi.simulation_config import XPBDConfig
from wmppi.task import load_task
from wmppi.world import SimulatedWorld

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_planner import parse_fields  # noqa: E402

FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


def _variant(task, iterations, fingers, jacobi=False, substeps=0, options=""):
    """The task with its XPBD iterations, substeps and ``options`` (``NAME=VALUE,...`` of ``solver_options``), its
    finger controls and its solver order replaced; the closing command."""
    xpbd = task.simulation.xpbd or XPBDConfig()
    sim = dataclasses.replace(task.simulation, xpbd=dataclasses.replace(xpbd, jacobi=jacobi))
    if options:
        extra = parse_fields(options, f"pick_physics: --options {options!r}", "NAME")
        sim = dataclasses.replace(sim, solver_options={**sim.solver_options, **extra})
    if substeps:  # the one count of the check's world (a task's rollout_substeps would override it)
        sim = dataclasses.replace(sim, substeps=substeps, rollout_substeps=None)
    if iterations:  # the one count of the check's world (a task's rollout_iterations would override it)
        sim = dataclasses.replace(sim, solver_options={**sim.solver_options, "iterations": iterations},
                                  xpbd=dataclasses.replace(sim.xpbd, rollout_iterations=None))
    controls = list(task.robot.controls)
    for i, c in enumerate(controls):
        if c.joint in FINGERS and fingers != "task":
            if fingers == "velocity":
                controls[i] = ControlConfig(joint=c.joint, mode="velocity", lower=-0.1, upper=0.1, gain=100.0)
            else:
                force = float(fingers.split(":")[1])
                controls[i] = ControlConfig(joint=c.joint, mode="effort", lower=-force, upper=force)
    robot = dataclasses.replace(task.robot, controls=tuple(controls))
    close = [c.lower for c in controls if c.joint in FINGERS][0]
    return dataclasses.replace(task, simulation=sim, robots=(robot, *task.robots[1:])), close


def grip_trial(task, close, seed) -> bool:
    world = SimulatedWorld(task, seed=seed, device="cpu", model_physics=task.simulation.xpbd.jacobi)
    sim, rng = world.sim, np.random.default_rng(seed)
    names = [c.joint for c in task.robot.controls]
    s = world.observe()
    q = s.joint_q.copy()
    grasp = world.pose_of("robot/panda_grasp")
    c = sim.coord_index("cube")
    yaw = yaw_of(grasp[3:]) + rng.uniform(-0.35, 0.35)
    q[c:c + 3] = grasp[:3] + np.array([*rng.uniform(-0.005, 0.005, 2), 0.0])
    q[c + 3:c + 7] = (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2))
    for f in FINGERS:  # the pads just touching the cube
        q[int(sim.model.joint_q_start.numpy()[sim.joint_index(f)])] = 0.0255
    sim.set_world_state(type(s)(q, s.joint_qd.copy()))
    sim.reset()
    phases = ((2.0, {}), (1.0, {"panda_joint2": -0.4, "panda_joint4": 0.4}), (1.0, {"base_x": 0.3, "base_y": 0.3}))
    for duration, command in phases:
        for _ in range(int(round(duration / task.simulation.dt))):
            u = np.zeros(len(names))
            for f in FINGERS:
                u[names.index(f)] = close
            for k, v in command.items():
                u[names.index(k)] = v
            world.apply(u)
            world.advance()
    cube, hand = world.pose_of("cube")[:3], world.pose_of("robot/panda_grasp")[:3]
    return bool(cube[2] > 0.9 and np.hypot(*(cube - hand)[:2]) < 0.03)


def scripted(task, close, seed, speed, max_time=20.0):
    """Time [s] at which the cube reaches the goal under the scripted controller, or None."""
    world = SimulatedWorld(task, seed=seed, device="cpu", model_physics=task.simulation.xpbd.jacobi)
    sim = world.sim
    description = RobotDescription.from_urdf(task.resolve_urdf(task.robot.urdf))
    names = [c.joint for c in task.robot.controls]
    joints = list(description.joint_names)
    arm = [f"panda_joint{i}" for i in range(1, 8)]
    arm_index = [joints.index(a) for a in arm]
    starts = sim.model.joint_q_start.numpy()
    coord = {j: int(starts[sim.joint_index(j)]) for j in joints}
    height = np.array([0.0, 0.0, task.robot.base_height])

    def fk(q, arm_q=None):
        u = np.array([q[coord[j]] for j in joints])
        if arm_q is not None:
            u[arm_index] = arm_q
        t = description.forward_kinematics(u)["panda_grasp"]
        cy, sy = np.cos(q[2]), np.sin(q[2])
        base = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        return base @ t[:3, 3] + np.array([q[0], q[1], 0.0]) + height, base @ t[:3, :3]

    def rotation_error(r, target):
        return 0.5 * sum(np.cross(r[:, i], target[:, i]) for i in range(3))

    pose = task.pose(None)
    goal = np.array([pose.goal[0], pose.goal[1], pose.goal_height])
    phase, since, fingers = "base", 0.0, -close
    for step in range(int(max_time / task.simulation.dt)):
        q = world.observe().joint_q
        cube_pose = world.pose_of("cube")
        cube = cube_pose[:3]
        p, r = fk(q)
        arm_q = np.array([q[coord[a]] for a in arm])
        jac = np.zeros((6, 7))
        for k in range(7):
            d = arm_q.copy()
            d[k] += 1e-5
            p2, r2 = fk(q, d)
            jac[:3, k] = (p2 - p) / 1e-5
            jac[3:, k] = rotation_error(r, r2) / 1e-5
        hand_yaw = np.arctan2(r[1, 0], r[0, 0])
        dyaw = (yaw_of(cube_pose[3:]) - hand_yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4
        yd = hand_yaw + dyaw
        down = np.array([[np.cos(yd), -np.sin(yd), 0.0], [np.sin(yd), np.cos(yd), 0.0], [0.0, 0.0, 1.0]]) @ np.diag(
            [1.0, -1.0, -1.0])
        u = np.zeros(len(names))
        if phase == "base":
            u[names.index("base_x")], target = 0.25, cube + [0.0, 0.0, 0.08]
            if since > 1.0:
                phase, since = "above", 0.0
        elif phase == "above":
            target = cube + [0.0, 0.0, 0.06]
            if np.linalg.norm(p - target) < 0.005 and abs(dyaw) < 0.05:
                phase, since = "descend", 0.0
        elif phase == "descend":
            target = cube.copy()
            if abs(p[2] - cube[2]) < 0.004:
                phase, since = "close", 0.0
        elif phase == "close":
            target, fingers = cube.copy(), close
            if since > 0.5:
                phase, since = "lift", 0.0
        elif phase == "lift":
            target = np.array([cube[0], cube[1], 0.6])
            if p[2] > 0.58:
                phase, since = "carry", 0.0
        else:
            target = goal
        twist = np.concatenate([np.clip(2.0 * (target - p), -speed, speed), 2.0 * rotation_error(r, down)])
        qd = np.clip(jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), twist), -1.0, 1.0)
        for k, a in enumerate(arm):
            u[names.index(a)] = qd[k]
        for f in FINGERS:
            u[names.index(f)] = fingers
        world.apply(u)
        world.advance()
        since += task.simulation.dt
        if np.linalg.norm(world.pose_of("cube")[:3] - goal) < 0.05:
            return (step + 1) * task.simulation.dt, phase
    return None, phase


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("check", choices=("grip", "scripted"))
    p.add_argument("--task", default="pick")
    p.add_argument("--fingers", nargs="+", default=["task"], help="task, velocity or effort:NEWTONS")
    p.add_argument("--iterations", type=int, nargs="+", default=[0], help="XPBD iterations (0: the task's)")
    p.add_argument("--substeps", type=int, nargs="+", default=[0], help="solver steps a control period (0: the task's)")
    p.add_argument("--options", nargs="+", default=[""],
                   help="solver_options sets, each NAME=VALUE,... (e.g. joint_angular_relaxation=0.8)")
    p.add_argument("--trials", type=int, default=8, help="grip: randomized trials (seeds 1..N)")
    p.add_argument("--seeds", type=int, nargs="+", default=[0], help="scripted: world seeds")
    p.add_argument("--speed", type=float, default=0.15, help="scripted: hand speed limit [m/s]")
    p.add_argument("--order", nargs="+", default=["serial"], choices=("serial", "jacobi"),
                   help="XPBD's solver order: Newton's (serial) or the rollouts' xpbd.jacobi, stepped in the world")
    args = p.parse_args()
    for options in args.options:  # every set checked before the first trial runs
        parse_fields(options, f"pick_physics: --options {options!r}", "NAME")
    wp.config.quiet = True
    base = load_task(args.task)
    print("| check | fingers | substeps | XPBD iterations | options | order | result |\n|---|---|---|---|---|---|---|")
    for fingers, substeps, iterations, options, order in itertools.product(
            args.fingers, args.substeps, args.iterations, args.options, args.order):
        task, close = _variant(base, iterations, fingers, order != "serial", substeps, options)
        sim = task.simulation  # the model's physics (jacobi orders) steps rollout_* where a task sets them
        jacobi = sim.xpbd.jacobi
        its = (sim.xpbd.rollout_iterations if jacobi and sim.xpbd.rollout_iterations
               else sim.solver_options.get("iterations"))
        subs = sim.rollout_substeps if jacobi and sim.rollout_substeps else sim.substeps
        if args.check == "grip":
            ok = [grip_trial(task, close, seed) for seed in range(1, args.trials + 1)]
            result = f"carried {sum(ok)}/{len(ok)} ({''.join('x' if o else '.' for o in ok)})"
        else:
            runs = [scripted(task, close, seed, args.speed) for seed in args.seeds]
            result = ", ".join(f"seed {s}: " + (f"goal at {t:.2f} s" if t else f"not reached (ended in {ph})")
                               for s, (t, ph) in zip(args.seeds, runs))
        print(f"| {args.check} | {fingers} | {subs} | {its} | {options or '-'} | {order} | {result} |", flush=True)


if __name__ == "__main__":
    main()
