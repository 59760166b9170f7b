"""A robot of the user's own, built into worlds: controls on driven DOFs only, self-collision, URDF limits,
gravity compensation and a pose's starting joints."""

import pytest

from wmppi.config import ConfigError
from wmppi.simulator import Simulator
from wmppi.task import load_task

from guard_arm import write_arm_task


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
