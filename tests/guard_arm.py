"""A fixed-base two-link arm with a tool tip (the one of docs/new_robot.md), written into a folder with a task."""

URDF = """<?xml version="1.0"?>
<robot name="planar_arm">
  <link name="base"><inertial><mass value="5"/><inertia ixx="0.05" iyy="0.05" izz="0.05" ixy="0" ixz="0" iyz="0"/>
    </inertial><collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link>
  <link name="upper"><inertial><origin xyz="0.2 0 0"/><mass value="1"/>
    <inertia ixx="0.002" iyy="0.015" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.05 0.05"/></geometry></collision></link>
  <link name="fore"><inertial><origin xyz="0.15 0 0"/><mass value="0.5"/>
    <inertia ixx="0.001" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.15 0 0"/><geometry><box size="0.3 0.04 0.04"/></geometry></collision></link>
  <link name="tip"><inertial><mass value="0.05"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/>
    </inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="50" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="30" velocity="2"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="fore"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""

TASK = """
name: reach
simulation: {solver: SOLVER, dt: 0.04, substeps: 4, solver_options: {}}
robots:
  - name: arm
    urdf: planar_arm.urdf
    base: fixed
    collapse_fixed_joints: false
    gravity_compensation: true
    controls:
      - {joint: shoulder, mode: velocity, lower: -1.5, upper: 1.5, noise_sigma: 0.8, gain: 50.0}
      - {joint: ELBOW, mode: velocity, lower: -1.5, upper: 1.5, noise_sigma: 0.8, gain: 20.0}
objects:
  - {name: target, shape: sphere, size: [0.03], goal_marker: true}
poses:
  "1": {actors: {arm: [0, 0, 0]}, goal: [0.2, 0.45, 0.0], goal_height: 0.1}
objective:
  - {type: goal_distance, actor: TIP, weight: 1.0}
  - {type: control_effort, weight: 0.01}
mppi: {samples: 64, horizon: 10, n_knots: 4}
success: {actor: arm/tip, position_tolerance: 0.03, max_time: 10.0}
"""


def write_arm_task(folder, *, joint="elbow", tip="arm/tip", solver="xpbd", extra=""):
    """Write ``planar_arm.urdf`` and ``reach.yaml`` into ``folder``; return the task file's path."""
    (folder / "planar_arm.urdf").write_text(URDF)
    path = folder / "reach.yaml"
    path.write_text(TASK.replace("ELBOW", joint).replace("TIP", tip).replace("SOLVER", solver) + extra)
    return path
