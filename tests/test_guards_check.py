"""``wmppi check``: a task file validated completely (names, URDF, world, terms) without planning."""

import pytest
from guard_arm import write_arm_task

from wmppi.check import check_task
from wmppi.cli import main


def _task(tmp_path, joint="elbow", tip="arm/tip"):
    return write_arm_task(tmp_path, joint=joint, tip=tip)


def test_a_good_task_is_described_and_exits_0(tmp_path, capsys):
    assert main(["check", str(_task(tmp_path))]) == 0
    out = capsys.readouterr().out
    assert "robot 'arm'" in out and "base fixed" in out and "root link 'base'" in out
    assert "shoulder: revolute, position [-2.5, 2.5] rad, velocity 2 rad/s, effort 50 N m" in out
    assert "fixed joints (no DOF): tip_joint" in out
    assert "base -> tip: shoulder, elbow" in out  # the kinematic chain
    assert "[1] elbow: velocity, [-1.5, 1.5], noise sigma 0.8, gain 20; URDF velocity limit [rad/s]: [-2, 2]" in out
    assert "target: sphere 0.03 m, goal marker" in out
    assert "goal_distance: weight 1, actor=arm/tip" in out and "control_effort: weight 0.01" in out
    assert "one world built" in out
    assert out.strip().splitlines()[-1] == f"ok: {tmp_path / 'reach.yaml'} is a valid task"


@pytest.mark.parametrize("joint, why", [
    ("tip_joint", "'tip_joint' is not a driven DOF (a fixed joint, which has no DOF)"),
    ("fixed_base", "'fixed_base' is not a driven DOF (not a joint of the URDF)"),
])
def test_a_control_that_is_not_a_driven_dof_is_an_error(tmp_path, capsys, joint, why):
    path = _task(tmp_path, joint=joint)
    assert main(["check", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"error: {path}: field 'robots[0].controls[1].joint': {why}" in err
    assert "driven joints of the URDF: shoulder, elbow" in err and "1 error(s)" in err


def test_a_misspelled_link_in_a_term_is_found_by_building_the_world(tmp_path):
    report = check_task(_task(tmp_path, tip="arm/tipp"))
    assert not report.ok and len(report.errors) == 1
    assert "no link 'tipp' on 'arm'" in report.errors[0]


def test_a_control_wider_than_the_urdf_limit_is_a_warning(tmp_path, capsys):
    path = _task(tmp_path)
    path.write_text(path.read_text().replace("lower: -1.5, upper: 1.5, noise_sigma: 0.8, gain: 20.0",
                                             "lower: -3.0, upper: 1.5, noise_sigma: 0.8, gain: 20.0"))
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert (f"warning: {path}: field 'robots[0].controls[1]': the range [-3, 1.5] of 'elbow' is wider than the "
            f"URDF's velocity limit [rad/s] [-2, 2]") in out
    assert "(1 warning(s))" in out


def test_names_in_the_robot_section_are_checked_against_the_urdf(tmp_path):
    path = _task(tmp_path)
    path.write_text(path.read_text().replace("    collapse_fixed_joints: false\n",
                                             "    collapse_fixed_joints: false\n    initial_joints: {elbw: 0.3}\n"
                                             "    link_friction: {paddle: 0.1}\n"))
    errors = check_task(path).errors
    assert any("robots[0].initial_joints.elbw': not a driven joint" in e for e in errors)
    assert any("robots[0].link_friction.paddle': no link 'paddle'" in e for e in errors)


def test_file_errors_exit_1(tmp_path, capsys):
    assert main(["check", "no_such_task"]) == 1
    assert "unknown task 'no_such_task'" in capsys.readouterr().err
    path = _task(tmp_path)
    path.write_text(path.read_text().replace("goal_distance", "goal_distnace"))
    assert main(["check", str(path)]) == 1
    assert "objective[0].type': unknown term 'goal_distnace'" in capsys.readouterr().err


def test_an_actor_without_a_start_pose_is_a_warning(tmp_path):
    path = _task(tmp_path)
    path.write_text(path.read_text().replace('{actors: {arm: [0, 0, 0]}', '{actors: {}'))
    report = check_task(path)
    assert report.ok
    assert any("poses.1.actors': no start pose for 'arm': it starts at (0, 0, 0)" in w for w in report.warnings)


def test_a_field_a_term_does_not_read_is_a_warning(tmp_path):
    path = _task(tmp_path)
    path.write_text(path.read_text().replace("{type: control_effort, weight: 0.01}",
                                             "{type: control_effort, weight: 0.01, planar: true}"))
    report = check_task(path)
    assert report.ok
    assert any("objective[1].planar': a control_effort term does not read it" in w for w in report.warnings)


def test_the_success_actor_must_be_a_body(tmp_path):
    path = _task(tmp_path)
    path.write_text(path.read_text().replace("success: {actor: arm/tip", "success: {actor: arm/tipp"))
    report = check_task(path)
    assert not report.ok and "field 'success.actor': no link 'tipp' on 'arm'" in report.errors[0]


def test_every_term_type_has_its_fields_listed():
    from wmppi.check import _TERM_FIELDS
    from wmppi.objective import TERMS

    assert set(_TERM_FIELDS) == set(TERMS)
