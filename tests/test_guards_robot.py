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
