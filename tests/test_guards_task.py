"""Task files: bad values of every kind are found by load_task, before a planner is built, naming file and field."""

import re

import pytest
import yaml

from wmppi.config import ConfigError
from wmppi.task import ROBOTS_DIR, TASKS_DIR, load_task


def _write(tmp_path, edit, task="push_box"):
    data = yaml.safe_load((TASKS_DIR / f"{task}.yaml").read_text())
    data["mppi"]["beta_max"] = 1.0e4  # PyYAML writes floats back in a form it reads
    data["mppi"]["beta_min"] = 1.0e-4
    edit(data)
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _fails(path, field, why):
    with pytest.raises(ConfigError) as e:
        load_task(path)
    message = str(e.value)
    assert message.startswith(f"{path}: field '{field}'"), message
    assert re.search(why, message), message
    return message


def test_a_misspelled_term_type_is_found_when_the_file_is_read(tmp_path):
    path = _write(tmp_path, lambda d: d["objective"][1].update(type="goal_distnace"))
    message = _fails(path, "objective[1].type", "unknown term 'goal_distnace'")
    assert "did you mean 'goal_distance'?" in message and "goal_yaw" in message
    path = _write(tmp_path, lambda d: d.update(terminal=[{"type": "bogus"}]))
    _fails(path, "terminal[0].type", "unknown term 'bogus'")


def test_an_empty_objective_is_refused(tmp_path):
    _fails(_write(tmp_path, lambda d: d.update(objective=[])), "objective", "at least one cost term")


def test_an_objective_of_zero_weights_is_refused(tmp_path):
    def zero(d):
        for term in d["objective"]:
            term["weight"] = 0.0
    _fails(_write(tmp_path, zero), "objective", "weight 0")


@pytest.mark.parametrize("edit, field, why", [
    (lambda d: d["objective"][0].update(margin=-0.1), "objective[0].margin", "must be >= 0"),
    (lambda d: d["objective"][0].update(radius=-1.0), "objective[0].radius", "must be >= 0"),
    (lambda d: d["objective"][0].update(yaw_symmetry=0), "objective[0].yaw_symmetry", "must be >= 1"),
    (lambda d: d["poses"]["1"].update(goal_height=-0.2), "poses.1.goal_height", "must be >= 0"),
    (lambda d: d["robots"][0].update(yaw_gain_scale=-1.0), "robots[0].yaw_gain_scale", "must be >= 0"),
    (lambda d: d["robots"][0].update(link_friction={"base": -0.5}), "robots[0].link_friction.base", "must be >= 0"),
    (lambda d: d["robots"][0].update(color=[0.2, 2.0, 0.1]), "robots[0].color", r"RGB in \[0, 1\]"),
    (lambda d: d["objects"][0].update(color=[-1, 0, 0]), "objects[0].color", r"RGB in \[0, 1\]"),
    (lambda d: d["mppi"].update(seed=-1), "mppi", "seed"),
    (lambda d: d["mppi"].update(halton_scramble="yes"), "mppi", "halton_scramble"),
])
def test_more_bad_values(tmp_path, edit, field, why):
    path = _write(tmp_path, edit)
    if field == "mppi":  # the MPPI section's messages read "FILE: mppi: field 'NAME'"
        with pytest.raises(ConfigError, match=rf"^{re.escape(str(path))}: mppi: field '{why}'"):
            load_task(path)
    else:
        _fails(path, field, why)


def _urdf_task(tmp_path, text):
    (tmp_path / "mine.urdf").write_text(text)
    return _write(tmp_path, lambda d: d["robots"][0].update(urdf="mine.urdf"))


@pytest.mark.parametrize("text, why", [
    ('<?xml version="1.0"?>\n<link name="a"/>\n', r"has no <robot> element: the root element is <link>"),
    ("<robot name='r'><link name='a'>", "not well-formed XML"),
    ("<robot name='r'></robot>", "has no <link> element"),
    ("<robot name='r'><link name='a'/><link name='a'/></robot>", "links named twice: a"),
    ("<robot name='r'><link name='a'/><joint name='j' type='fixed'><parent link='a'/><child link='b'/></joint>"
     "</robot>", "joint 'j': child link 'b' is not a <link> of the file"),
    ("<robot name='r'><link name='a'/><joint name='j' type='fixed'><parent link='a'/></joint></robot>",
     r"joint 'j' has no <child link=\.\.\.>"),
])
def test_a_broken_urdf_gets_a_reason(tmp_path, text, why):
    message = _fails(_urdf_task(tmp_path, text), "robots[0].urdf", why)
    assert "mine.urdf" in message


def test_every_shipped_urdf_and_task_passes():
    for urdf in ROBOTS_DIR.glob("*.urdf"):
        from wmppi.urdf_file import check_urdf

        check_urdf(urdf, "shipped", "urdf")
    for task in TASKS_DIR.glob("*.yaml"):
        load_task(task)


@pytest.mark.parametrize("actor", ["box", "robot"])
def test_forbidden_contacts_cannot_name_the_robot_or_the_success_actor(tmp_path, actor):
    path = _write(tmp_path, lambda d: d["success"].update(forbidden_contacts=[actor]))
    _fails(path, "success.forbidden_contacts", "is the robot or the success actor")
