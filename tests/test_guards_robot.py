"""A robot of the user's own, built into worlds: controls on driven DOFs only, self-collision, URDF limits,
gravity compensation and a pose's starting joints."""

import pytest
from guard_arm import write_arm_task

from wmppi.config import ConfigError
from wmppi.simulator import Simulator
from wmppi.task import load_task


@pytest.mark.parametrize("joint, why", [
    ("tip_joint", "'tip_joint' is not a driven DOF (a fixed joint, which has no DOF)"),
    ("fixed_base", "'fixed_base' is not a driven DOF (not a joint of the URDF)"),  # the base's own joint
])
def test_building_a_world_refuses_a_control_that_is_not_a_driven_dof(tmp_path, joint, why):
    task = load_task(write_arm_task(tmp_path, joint=joint))
    with pytest.raises(ConfigError) as e:
        Simulator(task, 1, device="cpu")
    msg = str(e.value)
    assert f"{tmp_path / 'reach.yaml'}: field 'robots[0].controls[1].joint': {why}" in msg
    assert "driven joints of the URDF: shoulder, elbow" in msg


def test_samples_that_cannot_fit_in_memory_are_refused_before_building(tmp_path):
    path = write_arm_task(tmp_path)
    path.write_text(path.read_text().replace("samples: 64", "samples: 100000000"))
    task = load_task(path)
    from wmppi.planner import Planner

    with pytest.raises(ConfigError) as e:
        Planner(task, device="cpu")
    msg = str(e.value)
    assert f"{path}: field 'mppi.samples': 100000000 worlds need at least" in msg
    assert "GiB is free" in msg and "4 bodies, 4 shapes" in msg


def test_the_estimate_is_checked_against_the_free_memory(tmp_path, monkeypatch):
    import wmppi.memory

    task = load_task(write_arm_task(tmp_path))
    per_world = wmppi.memory.world_bytes(bodies=4, shapes=4, joints=4, coords=2, dofs=2, contacts=4)
    monkeypatch.setattr(wmppi.memory, "free_memory", lambda device: 64 * per_world)  # below 64 worlds' need
    with pytest.raises(ConfigError, match=r"field 'mppi.samples': 64 worlds need at least .* at most about \d+ "):
        Simulator(task, 64, device="cpu")
    Simulator(task, 8, device="cpu")  # what fits is built


# an arm whose forearm hangs to the height of the base, 0.6 m long: a half turn of the elbow sweeps it through
# the base (0.4 m wide), which it first meets near 2.36 rad (its corner at (0.2, 0.2) seen from the elbow)
_FOLDING_ARM = """<?xml version="1.0"?>
<robot name="folding_arm">
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/>
    </inertial><collision><geometry><box size="0.4 0.4 0.1"/></geometry></collision></link>
  <link name="upper"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.002" iyy="0.015" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.05 0.05"/></geometry></collision></link>
  <link name="fore"><inertial><origin xyz="0.3 0 -0.1"/><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.015" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.3 0 -0.1"/><geometry><box size="0.6 0.04 0.04"/></geometry></collision></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="30" velocity="2"/></joint>
</robot>
"""


def _folding_task(tmp_path, extra):
    (tmp_path / "folding_arm.urdf").write_text(_FOLDING_ARM)
    path = tmp_path / "fold.yaml"
    path.write_text(f"""
name: fold
simulation: {{solver: xpbd, dt: 0.04, substeps: 4, solver_options: {{}}}}
robots:
  - name: arm
    urdf: folding_arm.urdf
    base: fixed
    base_height: 0.06
    gravity_compensation: true
{extra}    controls:
      - {{joint: shoulder, mode: velocity, lower: -1.5, upper: 1.5, gain: 50.0}}
      - {{joint: elbow, mode: velocity, lower: -1.5, upper: 1.5, gain: 20.0}}
objects:
  - {{name: target, shape: sphere, size: [0.03], goal_marker: true}}
poses:
  "1": {{actors: {{arm: [0, 0, 0]}}, goal: [0.2, 0.45, 0.0]}}
objective:
  - {{type: goal_distance, actor: arm/fore, weight: 1.0}}
mppi: {{samples: 8, horizon: 4, n_knots: 4}}
success: {{actor: arm/fore, position_tolerance: 0.03, max_time: 10.0}}
""")
    return load_task(path)


def _elbow_after_folding(task):
    from wmppi.world import SimulatedWorld

    world = SimulatedWorld(task, device="cpu")
    elbow = world.sim.joint_index("elbow")
    q = int(world.sim.model.joint_q_start.numpy()[elbow])
    for _ in range(75):  # 3 s at 1.5 rad/s: past the base, into the limit
        world.apply([0.0, 1.5])
        world.advance()
    return float(world.observe().joint_q[q])


def test_self_collision_is_off_by_default_and_a_robot_option(tmp_path):
    assert _folding_task(tmp_path, "").robot.self_collision is False
    through = _elbow_after_folding(_folding_task(tmp_path, ""))
    stopped = _elbow_after_folding(_folding_task(tmp_path, "    self_collision: true\n"))
    assert through > 2.6, through  # the forearm passes through its own base, on towards the joint limit
    assert 2.0 < stopped < 2.45, stopped  # the base stops it


def _edited(tmp_path, old, new):
    path = write_arm_task(tmp_path)
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return path


_ELBOW = "      - {joint: elbow, mode: velocity, lower: -1.5, upper: 1.5, noise_sigma: 0.8, gain: 20.0}\n"


def test_an_arm_under_velocity_drives_without_gravity_compensation_is_warned_of(tmp_path, recwarn):
    path = _edited(tmp_path, "    gravity_compensation: true\n", "")
    with pytest.warns(UserWarning, match=r"field 'robots\[0\].gravity_compensation': not set, so off, while "
                                         r"'shoulder', 'elbow' are velocity-driven: .* the arm sags"):
        load_task(path)
    for setting in ("true", "false"):  # set either way, it is what the user chose
        path.write_text(write_arm_task(tmp_path).read_text().replace("gravity_compensation: true",
                                                                     f"gravity_compensation: {setting}"))
        recwarn.clear()
        load_task(path)
        assert not [w for w in recwarn if "gravity_compensation" in str(w.message)]
    load_task("push_box")  # a base's velocity drives carry no arm
    assert not [w for w in recwarn if "gravity_compensation" in str(w.message)]


@pytest.mark.parametrize("mode, bounds", [("velocity", (-2.0, 2.0)), ("effort", (-30.0, 30.0)),
                                          ("position", (-2.5, 2.5))])
def test_a_control_without_bounds_takes_the_urdf_limit(tmp_path, capsys, mode, bounds):
    path = _edited(tmp_path, _ELBOW, f"      - {{joint: elbow, mode: {mode}, noise_sigma: 0.8, gain: 20.0}}\n")
    task = load_task(path)
    c = task.robot.controls[1]
    assert (c.lower, c.upper) == bounds
    assert (task.robot.controls[0].lower, task.robot.controls[0].upper) == (-1.5, 1.5)  # set: kept
    assert task.mppi_config().u_max[1] == pytest.approx(bounds[1])
    from wmppi.cli import main

    assert main(["check", str(path)]) == 0
    what = {"velocity": "velocity limit [rad/s]", "effort": "effort limit [N m]", "position": "position limits [rad]"}
    assert f"(lower and upper from the URDF's {what[mode]}: the file does not set them)" in capsys.readouterr().out


def test_one_bound_left_out_is_taken_from_the_urdf(tmp_path):
    task = load_task(_edited(tmp_path, "lower: -1.5, upper: 1.5, noise_sigma: 0.8, gain: 20.0",
                             "upper: 1.0, noise_sigma: 0.8, gain: 20.0"))
    assert (task.robot.controls[1].lower, task.robot.controls[1].upper) == (-2.0, 1.0)


def test_a_control_wider_than_the_urdf_limit_is_warned_of_when_the_task_is_read(tmp_path):
    path = _edited(tmp_path, "lower: -1.5, upper: 1.5, noise_sigma: 0.8, gain: 20.0",
                   "lower: -1.5, upper: 2.5, noise_sigma: 0.8, gain: 20.0")
    with pytest.warns(UserWarning, match=r"field 'robots\[0\].controls\[1\]': the range \[-1.5, 2.5\] of 'elbow' is "
                                         r"wider than the URDF's velocity limit \[rad/s\] \[-2, 2\]"):
        load_task(path)


def test_a_pose_sets_the_starting_joints_over_the_robots(tmp_path):
    path = _edited(tmp_path, "    gravity_compensation: true\n",
                   "    gravity_compensation: true\n    initial_joints: {shoulder: 0.1, elbow: 0.2}\n")
    path.write_text(path.read_text().replace('goal_height: 0.1}', 'goal_height: 0.1, joints: {elbow: 0.5}}\n'
                                             '  "2": {actors: {arm: [0, 0, 0]}, goal: [0.2, 0.45, 0.0]}'))
    task = load_task(path)
    for pose, expected in (("1", (0.1, 0.5)), ("2", (0.1, 0.2))):
        sim = Simulator(task, 1, pose=pose, device="cpu")
        q = sim.initial_state.joint_q
        starts = sim.model.joint_q_start.numpy()
        assert (q[starts[sim.joint_index("shoulder")]], q[starts[sim.joint_index("elbow")]]) == \
            pytest.approx(expected), pose


@pytest.mark.parametrize("name, why", [("elbw", "no such joint"), ("tip_joint", "a fixed joint, which has no DOF")])
def test_a_pose_naming_what_is_not_a_driven_joint_is_refused(tmp_path, name, why):
    path = _edited(tmp_path, 'goal_height: 0.1}', f'goal_height: 0.1, joints: {{{name}: 0.5}}}}')
    with pytest.raises(ConfigError, match=rf"field 'poses.1.joints.{name}': '{name}' is not a driven joint of "
                                          rf"planar_arm.urdf \({why}; driven joints: shoulder, elbow\)"):
        load_task(path)


def test_the_progress_line_prints_what_the_success_criterion_measures(tmp_path, capsys):
    from wmppi.cli import main
    from wmppi.progress import goal_error_text
    from wmppi.task import SuccessConfig

    assert goal_error_text(SuccessConfig(actor="box"), 0.25, 0.5) == "distance  0.250 m"
    assert goal_error_text(SuccessConfig(actor="box", yaw_tolerance=0.2), 0.25, 0.5) == \
        "distance  0.250 m  yaw error 0.500 rad"
    main(["run", str(write_arm_task(tmp_path)), "--max-time", "1.0", "--device", "cpu"])  # no yaw tolerance
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("t=")]
    assert lines and all("arm/tip distance" in line for line in lines), out
    assert "yaw error" not in out, out
