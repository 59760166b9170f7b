"""Simulator paths no other test pins: odd and non-4 substep counts, initial yaw, randomized inertia."""

import math

import numpy as np
import pytest
import yaml

from wmppi.episode import yaw_of
from wmppi.simulator import Simulator
from wmppi.task import TASKS_DIR, load_task

G = 9.81


def _task(tmp_path, edit, name="push_box"):
    data = yaml.safe_load((TASKS_DIR / f"{name}.yaml").read_text())
    data["mppi"]["beta_max"] = 1.0e4  # PyYAML writes floats back in a form it reads
    data["mppi"]["beta_min"] = 1.0e-4
    edit(data)
    path = tmp_path / "task.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_task(path)


def _dropped(data, solver, substeps, rollout_substeps=None):
    data["simulation"].update(solver=solver, substeps=substeps, solver_options={})
    data["simulation"].pop("rollout_iterations", None)
    data["simulation"].pop("block_dim", None)
    data["simulation"].pop("jacobi_xpbd", None)
    if rollout_substeps is not None:
        data["simulation"]["rollout_substeps"] = rollout_substeps
    for pose in data["poses"].values():
        pose["heights"] = {"box": 2.0}  # in the air, far from anything: a free fall


@pytest.mark.parametrize("solver, substeps, rollout_substeps", [
    ("featherstone", 3, None), ("semi_implicit", 3, None), ("semi_implicit", 5, None), ("featherstone", 1, None),
    ("xpbd", 4, 2),  # pick's rollouts: 2 substeps in a period of 4
])
def test_a_free_fall_over_any_substep_count(tmp_path, solver, substeps, rollout_substeps):
    task = _task(tmp_path, lambda d: _dropped(d, solver, substeps, rollout_substeps))
    sim = Simulator(task, 1, device="cpu")
    n = substeps if rollout_substeps is None else rollout_substeps
    assert sim.substeps == n
    dt = task.simulation.dt
    sim.reset()
    z0 = sim.body_poses("box")[0][2]
    b = sim.dof_index("box")
    for period in (1, 2):  # two periods: the states alternate through an odd count
        sim.launch_steps()
        h = dt / n
        steps = period * n
        # semi-implicit Euler: v_i = -g h i, z_n = z0 - g h^2 n (n + 1) / 2
        z = sim.body_poses("box")[0][2]
        assert z0 - z == pytest.approx(G * h * h * steps * (steps + 1) / 2, rel=2e-3), (period, z0 - z)
        qd = sim.world_state(0).joint_qd
        assert qd[b:b + 6][np.argmax(np.abs(qd[b:b + 6]))] == pytest.approx(-G * period * dt, rel=2e-3)


def _yawed(data):
    pose = data["poses"]["1"]["actors"]
    pose["box"] = [pose["box"][0], pose["box"][1], 0.7]
    pose["obstacle_1"] = [pose["obstacle_1"][0], pose["obstacle_1"][1], -0.5]
    pose["robot"] = [pose["robot"][0], pose["robot"][1], 2.5]


def test_a_non_zero_initial_yaw_of_an_object_an_obstacle_and_the_base(tmp_path):
    task = _task(tmp_path, _yawed)
    sim = Simulator(task, 1, device="cpu")
    sim.reset()
    box = sim.body_poses("box")[0]
    assert yaw_of(box[3:7]) == pytest.approx(0.7, abs=1e-5)
    np.testing.assert_allclose(np.linalg.norm(box[3:7]), 1.0, atol=1e-6)
    assert sim.initial_state.joint_q[0:3][2] == pytest.approx(2.5)  # the omnidirectional base: x, y, yaw
    assert yaw_of(sim.body_poses("robot")[0][3:7]) == pytest.approx(2.5, abs=1e-5)
    pose = sim.fixed_pose("obstacle_1")
    q = np.array([pose[3], pose[4], pose[5], pose[6]])
    assert yaw_of(q) == pytest.approx(-0.5, abs=1e-5)
    # and the obstacle's collision shape is turned as well
    labels = list(sim.model.shape_label)
    shape = next(i for i, label in enumerate(labels) if label.endswith("obstacle_1"))
    assert yaw_of(sim.model.shape_transform.numpy()[shape][3:7]) == pytest.approx(-0.5, abs=1e-5)


def test_a_differential_base_starts_at_its_yaw(tmp_path):
    def edit(data):
        actors = data["poses"]["1"]["actors"]
        actors["robot"] = [actors["robot"][0], actors["robot"][1], 1.1]
    sim = Simulator(_task(tmp_path, edit, "push_box_diffdrive"), 1, device="cpu")
    sim.reset()
    assert yaw_of(sim.body_poses("robot")[0][3:7]) == pytest.approx(1.1, abs=1e-5)


def test_randomized_inertia_keeps_its_inverse(tmp_path):
    task = load_task("push_box")  # the box: mass +-30 %, size sigma 5 mm (inertia follows both)
    sim = Simulator(task, 16, device="cpu")
    drawn = sim.randomize(3)
    assert np.ptp(drawn["box.mass"]) > 0.1
    m = sim.model
    inertia, inverse = m.body_inertia.numpy().astype(np.float64), m.body_inv_inertia.numpy().astype(np.float64)
    mass, inv_mass = m.body_mass.numpy().astype(np.float64), m.body_inv_mass.numpy().astype(np.float64)
    box = np.arange(16) * sim.bodies_per_world + sim.body_index("box")
    nominal = sim._nominal["body_inertia"][box[0]]
    assert not np.allclose(inertia[box], nominal)  # it was randomized
    for i in range(len(mass)):
        if mass[i] > 0.0:
            assert mass[i] * inv_mass[i] == pytest.approx(1.0, rel=1e-5)
            np.testing.assert_allclose(inertia[i] @ inverse[i], np.eye(3), atol=1e-4)
    # restoring brings the nominal values back, inverse included
    sim.randomize(3, enabled=False)
    np.testing.assert_allclose(m.body_inertia.numpy()[box], np.broadcast_to(nominal, (16, 3, 3)), rtol=1e-6)
    assert math.isclose(float(m.body_inv_mass.numpy()[box[0]]), 1.0 / float(m.body_mass.numpy()[box[0]]),
                        rel_tol=1e-5)
