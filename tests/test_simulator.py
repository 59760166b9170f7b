"""The simulator wrapper on push_box (CPU, small K)."""

import dataclasses
import math

import numpy as np
import pytest
import warp as wp

from wmppi.actors import ControlConfig, DifferentialConfig, RobotConfig
from wmppi.simulator import Simulator, WorldState
from wmppi.task import load_task


@pytest.fixture(scope="module")
def task():
    return load_task("push_box")


def _observed(sim, *, robot_xy=(0.1, -0.05), yaw=0.3, box_xy=(0.9, 0.2), box_v=(0.05, 0.0)):
    s = sim.initial_state.copy()
    b = sim.coord_index("box")
    s.joint_q[0:3] = (*robot_xy, yaw)
    s.joint_q[b:b + 2] = box_xy
    s.joint_qd[0:3] = (0.2, -0.1, 0.05)
    s.joint_qd[sim.dof_index("box"):sim.dof_index("box") + 2] = box_v
    return s


def test_reset_puts_every_world_in_the_observed_state(task):
    sim = Simulator(task, 5)
    observed = _observed(sim)
    sim.set_world_state(observed)
    sim.reset()
    q = sim.state.joint_q.numpy().reshape(5, -1)
    qd = sim.state.joint_qd.numpy().reshape(5, -1)
    np.testing.assert_allclose(q, np.tile(observed.joint_q, (5, 1)), atol=1e-6)
    np.testing.assert_allclose(qd, np.tile(observed.joint_qd, (5, 1)), atol=1e-6)
    # body coordinates agree: the base at (x, y, height) with the yaw, the box at its pose
    base = sim.body_poses("robot/base")
    box = sim.body_poses("box")
    np.testing.assert_allclose(base[:, :3], np.tile([0.1, -0.05, 0.105], (5, 1)), atol=1e-5)
    np.testing.assert_allclose(base[:, 3:], np.tile([0, 0, math.sin(0.15), math.cos(0.15)], (5, 1)), atol=1e-5)
    np.testing.assert_allclose(box[:, :2], np.tile([0.9, 0.2], (5, 1)), atol=1e-5)
    # body velocities follow the joint velocities
    bqd = sim.state.body_qd.numpy().reshape(5, sim.bodies_per_world, 6)
    np.testing.assert_allclose(bqd[:, sim.body_index("robot/base"), :2], np.tile([0.2, -0.1], (5, 1)), atol=1e-4)
    # and the state read back is the state written
    back = sim.world_state(3)
    np.testing.assert_allclose(back.joint_q, observed.joint_q, atol=1e-5)


def test_nan_in_the_observed_state_is_a_clear_error(task):
    sim = Simulator(task, 2)
    s = sim.initial_state.copy()
    s.joint_q[4] = np.nan
    with pytest.raises(ValueError, match=r"NaN or infinite values at joint_q\[4\]"):
        sim.set_world_state(s)
    with pytest.raises(ValueError, match="joint_q of"):
        sim.set_world_state(WorldState(np.zeros(3), np.zeros(3)))


def test_controls_drive_the_base_and_contact_appears_only_while_pushing(task):
    sim = Simulator(task, 2)
    s = sim.initial_state.copy()
    s.joint_q[sim.coord_index("box"):sim.coord_index("box") + 2] = (0.45, 0.0)  # 2.5 cm in front of the base
    sim.set_world_state(s)
    sim.reset()
    group = sim.contact_group(["box"])
    controls = wp.array(np.array([[[0.4, 0.0, 0.0]], [[-0.4, 0.0, 0.0]]], dtype=np.float32), device=sim.device)
    force = wp.zeros(2, dtype=float, device=sim.device)
    totals = np.zeros(2)
    for _ in range(15):
        sim.apply_controls(controls, 0)
        sim.launch_steps()
        force.zero_()
        sim.launch_contact_measure(group, force, stiffness=task.simulation.contact_ke)
        totals += force.numpy()
    assert totals[0] > 1.0, totals  # world 0 drives into the box: a contact force [N]
    assert totals[1] == 0.0, totals  # world 1 backs away: none
    base = sim.body_poses("robot/base")
    assert base[0, 0] > 0.1 and base[1, 0] < -0.1
    assert sim.body_poses("box")[0, 0] > 0.5  # the box was pushed


def test_randomization_within_bounds_and_different_per_world(task):
    sim = Simulator(task, 16)
    drawn = sim.randomize(3)
    m = sim.model
    box = sim.body_index("box")
    mass = m.body_mass.numpy().reshape(16, -1)[:, box]
    assert np.all(mass >= 5.0 * 0.7 - 1e-4) and np.all(mass <= 5.0 * 1.3 + 1e-4)
    assert np.unique(np.round(mass, 5)).size == 16
    np.testing.assert_allclose(mass, 5.0 * drawn["box.mass"], rtol=1e-5)
    inv = m.body_inv_mass.numpy().reshape(16, -1)[:, box]
    np.testing.assert_allclose(inv * mass, 1.0, rtol=1e-5)
    mu = m.shape_material_mu.numpy()[: 16 * sim.shapes_per_world].reshape(16, -1)
    box_shape = sim._actor_shapes["box"][0]
    assert np.all(mu[:, box_shape] >= 0.5 * 0.7 - 1e-6) and np.all(mu[:, box_shape] <= 0.5 * 1.3 + 1e-6)
    assert np.unique(np.round(mu[:, box_shape], 6)).size == 16
    size = drawn["box.size"]
    assert np.all(np.abs(size - 0.15) < 0.15 * 0.5) and size.std() > 1e-4
    # the randomized box rests on the ground with its own half height after a reset
    sim.reset()
    z = sim.body_poses("box")[:, 2]
    np.testing.assert_allclose(z, size[:, 2], atol=1e-5)
    # restoring gives the nominal model back
    sim.randomize(0, enabled=False)
    np.testing.assert_allclose(m.body_mass.numpy().reshape(16, -1)[:, box], 5.0, rtol=1e-6)


def test_differential_drive_command_mapping(task):
    robot = RobotConfig(name="robot", urdf="diffdrive_base.urdf", base="differential", base_height=0.14,
                        controls=(ControlConfig(joint="v", lower=-1, upper=1),
                                  ControlConfig(joint="omega", lower=-2, upper=2)),
                        differential=DifferentialConfig(left_wheel="left_wheel_joint", right_wheel="right_wheel_joint",
                                                        wheel_radius=0.08, track=0.5))
    t = dataclasses.replace(task, robots=(robot,), objects=task.objects[:1], objective=(),
                            poses={"1": dataclasses.replace(task.poses["1"], actors={"robot": (0, 0, 0),
                                                                                     "box": (2, 0, 0)})})
    sim = Simulator(t, 3)
    v = np.array([0.4, 0.0, -0.2])
    w = np.array([0.0, 1.0, 0.5])
    controls = wp.array(np.stack([v, w], axis=1)[:, None, :].astype(np.float32), device=sim.device)
    sim.apply_controls(controls, 0)
    target = sim.control.joint_target_qd.numpy().reshape(3, -1)
    left = sim.model.joint_qd_start.numpy()[sim._robot_joints["left_wheel_joint"]]
    right = sim.model.joint_qd_start.numpy()[sim._robot_joints["right_wheel_joint"]]
    np.testing.assert_allclose(target[:, left], (v - w * 0.25) / 0.08, rtol=1e-5)
    np.testing.assert_allclose(target[:, right], (v + w * 0.25) / 0.08, rtol=1e-5)


def test_solver_contact_forces_while_pushing(task):
    sim = Simulator(task, 2)  # push_box runs XPBD, which reports contact forces
    assert sim.has_contact_forces
    s = sim.initial_state.copy()
    s.joint_q[sim.coord_index("box"):sim.coord_index("box") + 2] = (0.45, 0.0)
    sim.set_world_state(s)
    sim.reset()
    group = sim.contact_group(["box"])
    controls = wp.array(np.array([[[0.4, 0.0, 0.0]], [[-0.4, 0.0, 0.0]]], dtype=np.float32), device=sim.device)
    force = wp.zeros(2, dtype=float, device=sim.device)
    pushing = []
    for _ in range(15):
        sim.apply_controls(controls, 0)
        sim.launch_steps()
        force.zero_()
        sim.launch_contact_force(group, force)
        pushing.append(force.numpy().copy())
    pushing = np.array(pushing)
    # steady pushing of a 5 kg box with friction 0.5 on ground 0.5 needs about mu m g = 24.5 N
    assert 10.0 < pushing[-5:, 0].mean() < 80.0, pushing[:, 0]
    assert np.all(pushing[:, 1] == 0.0)


def test_contact_groups_of_links_and_actors(task):
    sim = Simulator(task, 2)
    robot_bit = sim.contact_group(["robot"])
    link_bit = sim.contact_group(["robot/base"])
    assert robot_bit != link_bit
    groups = sim.shape_groups.numpy()
    base_shapes = [w * sim.shapes_per_world + s for w in range(2) for s in sim._actor_shapes["robot"]]
    assert all(groups[s] & link_bit and groups[s] & robot_bit for s in base_shapes)
    assert groups[-1] == -1  # the ground
    from wmppi.config import ConfigError

    with pytest.raises(ConfigError, match="no link 'arm'"):
        sim.contact_group(["robot/arm"])


def test_gravity_compensation_holds_the_arm():
    task = load_task("pick")
    sag = {}
    for compensate in (True, False):
        robot = dataclasses.replace(task.robot, gravity_compensation=compensate)
        from wmppi.world import SimulatedWorld

        world = SimulatedWorld(dataclasses.replace(task, robots=(robot,)), randomize=False)
        q0 = world.observe().joint_q.copy()
        for _ in range(25):
            world.apply(np.zeros(len(robot.controls)))
            world.advance()
        q = world.observe().joint_q
        assert np.all(np.isfinite(q))
        sag[compensate] = np.abs(q[3:10] - q0[3:10]).max()  # the 7 arm joints
    assert sag[True] < 0.01 and sag[False] > 3 * sag[True], sag


@pytest.mark.parametrize("solver", ["semi_implicit", "featherstone", "mujoco"])
def test_every_solver_drives_the_base_and_pushes(task, solver):
    if solver == "mujoco":
        pytest.importorskip("mujoco_warp", reason="SolverMuJoCo needs the mujoco extra")
    options = {"semi_implicit": {"joint_attach_ke": 1.0e4, "joint_attach_kd": 1.0e3}}.get(solver, {})
    t = dataclasses.replace(task, simulation=dataclasses.replace(task.simulation, solver=solver,
                                                                 solver_options=options))
    sim = Simulator(t, 2)
    s = sim.initial_state.copy()
    s.joint_q[sim.coord_index("box"):sim.coord_index("box") + 2] = (0.45, 0.0)
    sim.set_world_state(s)
    sim.reset()
    controls = wp.array(np.array([[[0.3, 0.0, 0.0]], [[0.0, 0.0, 0.0]]], dtype=np.float32), device=sim.device)
    for _ in range(25):  # 1 s
        sim.apply_controls(controls, 0)
        sim.launch_steps()
    base = sim.body_poses("robot/base")
    box = sim.body_poses("box")
    assert np.all(np.isfinite(base)) and np.all(np.isfinite(box))
    assert 0.15 < base[0, 0] < 0.4 and abs(base[1, 0]) < 0.02  # driven at 0.3 m/s; world 1 holds still
    assert box[0, 0] > 0.5 and abs(box[1, 0] - 0.45) < 0.01  # world 0 pushed the box, world 1 left it


def test_per_world_views_share_the_state(task):
    sim = Simulator(task, 3)
    sim.reset()
    v = sim.views()
    assert v["body_q"].shape == (3, sim.bodies_per_world) and v["joint_qd"].shape == (3, sim.dofs_per_world)
    box = sim.body_index("box")
    np.testing.assert_allclose(v["body_q"].numpy()[:, box], sim.body_poses("box"), atol=1e-7)
    v["joint_q"].fill_(0.25)  # a view, not a copy
    assert np.all(sim.state.joint_q.numpy() == 0.25)


def test_contacts_once_per_step_push_like_every_substep(task):
    """collide: step reuses a step's contacts over its substeps: the push and the resting box agree within mm."""
    def push(collide_mode):
        t = dataclasses.replace(task, simulation=dataclasses.replace(task.simulation, collide=collide_mode))
        sim = Simulator(t, 2)
        s = sim.initial_state.copy()
        s.joint_q[sim.coord_index("box"):sim.coord_index("box") + 2] = (0.45, 0.0)
        sim.set_world_state(s)
        sim.reset()
        collide, calls = sim.pipeline.collide, []
        sim.pipeline.collide = lambda *a, **k: (calls.append(1), collide(*a, **k))
        controls = wp.array(np.array([[[0.3, 0.0, 0.0]], [[0.0, 0.0, 0.0]]], dtype=np.float32), device=sim.device)
        for _ in range(25):  # 1 s
            sim.apply_controls(controls, 0)
            sim.launch_steps()
        assert len(calls) == 25 * (sim.substeps if collide_mode == "substep" else 1)
        return sim.body_poses("box")

    every_substep, once = push("substep"), push("step")
    assert np.all(np.isfinite(once))
    assert once[0, 0] > 0.5  # pushed
    assert abs(once[1, 2] - every_substep[1, 2]) < 2e-3  # the resting box neither sinks nor floats
    np.testing.assert_allclose(once[:, :3], every_substep[:, :3], atol=0.02)


def test_contact_buffer_capacity_per_world(task):
    t = dataclasses.replace(task, simulation=dataclasses.replace(task.simulation, contacts_per_world=12))
    sim = Simulator(t, 3)
    assert sim.contacts.rigid_contact_max == 36
    assert sim.contact_distance.shape == (36,)


def test_control_modes_set_the_dof_target_modes():
    """MuJoCo installs the actuator of a DOF's target mode: velocity controls need VELOCITY, position POSITION."""
    import newton

    task = load_task("pick")
    controls = list(task.robot.controls)
    j1, j2 = (next(i for i, c in enumerate(controls) if c.joint == name) for name in ("panda_joint1", "panda_joint2"))
    controls[j1] = dataclasses.replace(controls[j1], mode="position", damping=5.0)
    controls[j2] = dataclasses.replace(controls[j2], mode="effort")
    sim = Simulator(dataclasses.replace(task, robots=(dataclasses.replace(task.robot, controls=tuple(controls)),)), 1)
    mode = sim.model.joint_target_mode.numpy()
    dof = {name: sim.model.joint_qd_start.numpy()[j] for name, j in sim._robot_joints.items()}
    assert mode[dof["panda_joint1"]] == newton.JointTargetMode.POSITION
    assert mode[dof["panda_joint2"]] == newton.JointTargetMode.EFFORT
    assert mode[dof["panda_joint3"]] == newton.JointTargetMode.VELOCITY
    assert mode[dof["panda_finger_joint1"]] == newton.JointTargetMode.EFFORT  # pick's fingers are force-driven
    assert np.all(mode[sim.dof_index("robot"):sim.dof_index("robot") + 3] == newton.JointTargetMode.VELOCITY)


def test_armature_is_added_to_the_driven_joints_only():
    task = load_task("pick")
    plain = Simulator(task, 1).model.joint_armature.numpy()
    sim = Simulator(dataclasses.replace(task, simulation=dataclasses.replace(task.simulation, armature=0.5)), 1)
    added = sim.model.joint_armature.numpy() - plain
    dof = {name: sim.model.joint_qd_start.numpy()[j] for name, j in sim._robot_joints.items()}
    driven = [dof[c.joint] for c in task.robot.controls if c.joint in dof]
    assert len(driven) == 9  # the arm's 7 joints and the 2 fingers (the base's planar DOFs are not URDF joints)
    np.testing.assert_allclose(added[driven], 0.5)
    np.testing.assert_allclose(np.delete(added, driven), 0.0)


def test_differential_wheels_roll_past_pi_under_xpbd():
    """The wheel joints turn about their frame's X (XPBD's twist), the casters ride on ball joints."""
    from pathlib import Path

    import newton

    task = load_task(Path(__file__).resolve().parents[1] / "tasks" / "push_box_diffdrive.yaml")
    assert task.simulation.solver == "xpbd"
    pose = task.poses[task.default_pose]
    task = dataclasses.replace(task, poses={task.default_pose: dataclasses.replace(
        pose, actors=dict(pose.actors, box=(5.0, 5.0, 0.0)))})  # nothing in the way
    sim = Simulator(task, 1)
    m = sim.model
    d = task.robot.differential
    wheels = [m.joint_qd_start.numpy()[sim._robot_joints[w]] for w in (d.left_wheel, d.right_wheel)]
    assert np.all(m.joint_target_mode.numpy()[wheels] == newton.JointTargetMode.VELOCITY)
    np.testing.assert_allclose(m.joint_axis.numpy()[wheels], [[1, 0, 0], [1, 0, 0]])
    for caster in d.casters:
        assert m.joint_type.numpy()[sim._robot_joints[f"{caster}_joint"]] == newton.JointType.BALL
    controls = wp.array(np.array([[[0.3, 0.0]]], dtype=np.float32), device=sim.device)
    x0 = sim.body_poses("robot/base")[0, 0]
    for _ in range(int(round(3.2 / sim.dt))):  # the wheels turn through pi, 3 pi (about 12 rad)
        sim.apply_controls(controls, 0)
        sim.launch_steps()
    speed = sim.world_state().joint_qd[wheels]
    assert sim.body_poses("robot/base")[0, 0] - x0 > 0.85  # 0.3 m/s for 3.2 s; it stalled at 0.6 m before
    assert np.all(speed > 0.9 * 0.3 / d.wheel_radius), speed


def test_rolling_friction_slows_a_rolling_ball():
    """An object's rolling_friction [m] reaches the solver: a ball rolled at 1 m/s stops sooner with it."""
    base = load_task("push_sphere")

    def travel(rolling):
        objects = tuple(dataclasses.replace(o, rolling_friction=rolling) if o.name == "ball" else o
                        for o in base.objects)
        sim = Simulator(dataclasses.replace(base, objects=objects), 1)
        s = sim.initial_state.copy()
        b, d = sim.coord_index("ball"), sim.dof_index("ball")
        s.joint_q[b:b + 2] = (-2.0, -2.0)  # clear of the robot and the walls
        s.joint_qd[d + 1] = 1.0  # 1 m/s along y
        sim.set_world_state(s)
        sim.reset()
        controls = wp.zeros((1, 1, 3), dtype=float, device=sim.device)
        for _ in range(50):  # 2 s
            sim.apply_controls(controls, 0)
            sim.launch_steps()
        p = sim.body_poses("ball")[0]
        assert np.all(np.isfinite(p))
        return p[1] + 2.0

    free, resisted = travel(None), travel(0.02)
    assert free > 1.0, free  # about 0.7 m/s once rolling: it keeps going
    assert resisted < 0.8 * free, (resisted, free)


def test_a_caster_that_is_not_a_fixed_sphere_link_is_named():
    from wmppi.config import ConfigError

    task = load_task("push_box_diffdrive")
    robot = task.robots[0]
    bad = dataclasses.replace(robot, differential=dataclasses.replace(robot.differential,
                                                                      casters=("front_caster", "left_wheel")))
    with pytest.raises(ConfigError, match=r"field 'robots.differential.casters\[1\]': 'left_wheel' must be a link"):
        Simulator(dataclasses.replace(task, robots=(bad,)), 1)
