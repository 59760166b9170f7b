"""Task and actor configuration: every error names the file and the field."""

import re

import pytest
import yaml

from wmppi.config import ConfigError
from wmppi.simulator import Simulator
from wmppi.task import TASKS_DIR, load_task


def _write(tmp_path, edit):
    data = yaml.safe_load((TASKS_DIR / "push_box.yaml").read_text())
    data["mppi"]["beta_max"] = 1.0e4  # PyYAML writes floats back in a form it reads
    data["mppi"]["beta_min"] = 1.0e-4
    edit(data)
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_shipped_task_loads():
    task = load_task("push_box")
    assert task.robot.base == "omnidirectional" and len(task.robot.controls) == 3
    c = task.mppi_config()
    assert (c.samples, c.horizon, c.nu) == (300, 8, 3)
    assert task.pose("2").goal[2] == 0.5
    assert task.mppi_config(samples=64).samples == 64


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(colour=1), "colour"),
    (lambda d: d["robots"][0].update(urdf="missing.urdf"), "robots.urdf"),
    (lambda d: d["objects"][0].update(mass="heavy"), "objects[0].mass"),
    (lambda d: d["objects"][0].update(size=[0.3, 0.3]), "objects[0].size"),
    (lambda d: d["robots"][0]["controls"][0].update(mode="torque"), "robots[0].controls[0].mode"),
    (lambda d: d["robots"][0]["controls"][0].update(lower=1.0, upper=0.0), "robots[0].controls[0].lower"),
    (lambda d: d["simulation"].update(solver="bullet"), "simulation.solver"),
    (lambda d: d["simulation"].update(substeps=1.5), "simulation.substeps"),
    (lambda d: d["simulation"].update(collide="sometimes"), "simulation.collide"),
    (lambda d: d["simulation"].update(contacts_per_world=0), "simulation.contacts_per_world"),
    (lambda d: d["simulation"].update(armature=-0.1), "simulation.armature"),
    (lambda d: d["simulation"].update(xpbd={"rollout_iterations": 0}), "simulation.xpbd.rollout_iterations"),
    (lambda d: d["simulation"].update(xpbd={"rollout_iterations": 2.5}), "simulation.xpbd.rollout_iterations"),
    (lambda d: d["simulation"].update(xpbd={"rollout_iterations": True}), "simulation.xpbd.rollout_iterations"),
    (lambda d: d["simulation"].update(solver="semi_implicit", xpbd={"rollout_iterations": 4}), "simulation.xpbd"),
    (lambda d: d["simulation"].update(solver="mujoco", xpbd={}), "simulation.xpbd"),
    (lambda d: d["simulation"].update(xpbd={"lean_solves": "yes"}), "simulation.xpbd.lean_solves"),
    (lambda d: d["simulation"].update(xpbd={"listed_mimics": 1}), "simulation.xpbd.listed_mimics"),
    (lambda d: d["simulation"].update(xpbd={"fused": False, "jacobi": True}), "simulation.xpbd.jacobi"),
    (lambda d: d["simulation"].update(xpbd={"fuse": True}), "simulation.xpbd.fuse"),
    (lambda d: d["simulation"].update(concurrent_collision="on"), "simulation.concurrent_collision"),
    (lambda d: d["simulation"].update(rollout_substeps=0), "simulation.rollout_substeps"),
    (lambda d: d["simulation"].update(rollout_substeps=2.0), "simulation.rollout_substeps"),
    (lambda d: d["simulation"].update(rollout_substeps=True), "simulation.rollout_substeps"),
    (lambda d: d["objective"][0].update(target="tabel"), "objective[0].target"),
    (lambda d: d["objective"][0].update(offset=[0.25, 0.0]), "objective[0].offset"),
    (lambda d: d["objective"][0].update(offset=[0.25, 0.0, float("nan")]), "objective[0].offset[2]"),
    (lambda d: d["poses"]["1"]["actors"].update(ghost=[0, 0, 0]), "poses.1.actors.ghost"),
    (lambda d: d["mppi"].update(samplez=3), "samplez"),
    (lambda d: d["mppi"].update(nu=4), "mppi.nu"),
    (lambda d: d["mppi"].update(horizon=0), "horizon"),
    (lambda d: d["success"].update(actor="ball"), "success.actor"),
    (lambda d: d.pop("success"), "success"),
    (lambda d: d["success"].update(yaw_symmetry=0), "success.yaw_symmetry"),
    (lambda d: d["success"].update(max_time=0.0), "success.max_time"),
    (lambda d: d["success"].update(hold_time=-0.1), "success.hold_time"),
    (lambda d: d["success"].update(hold_time=30.0, max_time=30.0), "success.hold_time"),
    (lambda d: d["mppi"].update(samples=4), "eta_lower"),
])
def test_bad_task_names_file_and_field(tmp_path, edit, field):
    path = _write(tmp_path, edit)
    with pytest.raises(ConfigError) as e:
        load_task(path)
    message = str(e.value)
    assert str(path) in message and f"'{field}'" in message, message


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["objective"][0].update(type="grasp_closure", joints=["base_x"], radius=0.0), "objective[0].radius"),
    (lambda d: d["objective"][0].update(type="grasp_closure", radius=0.03), "objective[0].joints"),
    (lambda d: d["objective"][0].update(type="push_alignment", target="robot", radius=-0.1), "objective[0].radius"),
    (lambda d: d["objective"][0].update(type="clearance", target="obstacle_1"), "objective[0].radius"),
    (lambda d: d["objective"][0].update(type="goal_yaw", radius=-0.5), "objective[0].radius"),
    (lambda d: d["objective"][0].update(type="clearance", target=None, radius=0.5), "objective[0].target"),
    (lambda d: d["objective"][0].update(type="goal_yaw", offset=[0.25, 0.0, 0.0]), "objective[0].offset"),
])
def test_bad_cost_terms_name_file_and_field(tmp_path, edit, field):
    from wmppi.objective import WeightedSumObjective

    path = _write(tmp_path, edit)
    with pytest.raises(ConfigError) as e:
        WeightedSumObjective.from_task(load_task(path))
    message = str(e.value)
    assert str(path) in message and f"'{field}'" in message, message


@pytest.mark.parametrize("offset", [(0.1, 0.2), (0.1, 0.2, float("inf")), ("front", 0.0, 0.0)])
def test_an_offset_built_in_code_is_checked_too(offset):
    from wmppi.objective import WeightedSumObjective
    from wmppi.task import TermConfig

    term = TermConfig(type="body_distance", actor="robot", target="box", offset=offset)
    with pytest.raises(ConfigError, match=r"field 'objective\[0\]\.offset': must be 3 finite numbers"):
        WeightedSumObjective([term])


@pytest.mark.parametrize("edit, why", [
    (lambda d: d["objective"][0].update(type="clearance", target="goal", radius=0.5), "goal marker"),
    (lambda d: d["objective"][0].update(type="grasp_closure", target="obstacle_1", radius=0.03,
                                        joints=["base_x"]), "fixed"),
    (lambda d: d["objective"][0].update(target="shelf"), "unknown actor"),  # caught when the file is read
])
def test_a_target_without_a_body_is_named_with_the_reason(tmp_path, edit, why):
    from wmppi.planner import Planner

    path = _write(tmp_path, edit)
    with pytest.raises(ConfigError, match=re.escape(str(path)) + r": field 'objective\[0\].target': .*" + why):
        Planner(load_task(path), samples=8, capture=False)


def test_unknown_link_and_joint_names_are_named(tmp_path):
    path = _write(tmp_path, lambda d: d["objective"][0].update(actor="robot/wheel"))
    task = load_task(path)
    from wmppi.planner import Planner

    with pytest.raises(ConfigError, match=re.escape(str(path)) + r": field 'objective\[0\].actor': no link 'wheel'"):
        Planner(task, samples=8, capture=False)
    path = _write(tmp_path, lambda d: d["robots"][0]["controls"].append({"joint": "elbow"}))
    with pytest.raises(ConfigError, match=r"'robots\[0\].controls\[3\].joint': 'elbow' is not a driven DOF "
                                          r"\(not a joint of the URDF\)"):
        Simulator(load_task(path), 1)


def test_unknown_task_name_lists_the_shipped_ones():
    with pytest.raises(ConfigError, match="shipped tasks: .*push_box"):
        load_task("push_boxx")


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_task(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError, match=f"{re.escape(str(bad))}: not valid YAML"):
        load_task(bad)


@pytest.mark.parametrize("old, new, value", [("fused_xpbd", "xpbd.fused", False),
                                             ("jacobi_xpbd", "xpbd.jacobi", True),
                                             ("rollout_iterations", "xpbd.rollout_iterations", 4),
                                             ("block_dim", "xpbd.block_dim", 128)])
def test_a_moved_simulation_field_says_where_it_went(tmp_path, old, new, value):
    path = _write(tmp_path, lambda d: d["simulation"].update({old: value}))
    with pytest.raises(ConfigError, match=rf"{re.escape(str(path))}: field 'simulation.{old}': moved to "
                                          rf"simulation\.{re.escape(new)}$"):
        load_task(path)
