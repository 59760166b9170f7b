"""wmppi.robot and the shipped URDFs: Newton's import agrees with pytorch-kinematics, the manipulator is a Panda."""

import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import newton
import numpy as np
import pytest
import warp as wp

from wmppi.robot import RobotDescription

ROBOTS = Path(__file__).resolve().parent.parent / "robots"
URDFS = sorted(ROBOTS.glob("*.urdf"))
MANIPULATOR = ROBOTS / "mobile_manipulator.urdf"

ARM = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGERS = ("panda_finger_joint1", "panda_finger_joint2")
# franka_description panda_arm.urdf / panda_hand.urdf: (lower, upper) [rad or m], velocity, effort
PANDA_LIMITS = {
    "panda_joint1": (-2.8973, 2.8973, 2.1750, 87.0),
    "panda_joint2": (-1.7628, 1.7628, 2.1750, 87.0),
    "panda_joint3": (-2.8973, 2.8973, 2.1750, 87.0),
    "panda_joint4": (-3.0718, -0.0698, 2.1750, 87.0),
    "panda_joint5": (-2.8973, 2.8973, 2.6100, 12.0),
    "panda_joint6": (-0.0175, 3.7525, 2.6100, 12.0),
    "panda_joint7": (-2.8973, 2.8973, 2.6100, 12.0),
    "panda_finger_joint1": (0.0, 0.04, 0.2, 20.0),
    "panda_finger_joint2": (0.0, 0.04, 0.2, 20.0),
}


def _quat_xyzw_to_matrix(q):
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _rotation_angle(r):
    """The angle of a rotation matrix, accurate near zero (unlike acos of the trace)."""
    s = np.linalg.norm([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / 2.0
    return math.atan2(s, (np.trace(r) - 1.0) / 2.0)


def _sample(robot, rng, n):
    """n configurations uniformly within the joint limits; [-pi, pi] for a continuous joint."""
    lower, upper = robot.joint_limits
    lower = np.where(np.isfinite(lower), lower, -math.pi)
    upper = np.where(np.isfinite(upper), upper, math.pi)
    return rng.uniform(lower, upper, size=(n, robot.dof))


def _newton_model(path):
    builder = newton.ModelBuilder()
    builder.add_urdf(str(path), floating=False, collapse_fixed_joints=False)
    return builder.finalize(device="cpu")


def test_the_shipped_robots_are_all_tested():
    assert {p.name for p in URDFS} >= {"omni_base.urdf", "diffdrive_base.urdf", "mobile_manipulator.urdf"}


@pytest.mark.parametrize("path", URDFS, ids=[p.stem for p in URDFS])
def test_newton_import_matches_pytorch_kinematics(path, rng):
    robot = RobotDescription.from_urdf(path)
    model = _newton_model(path)
    # every URDF link is a Newton body: labels are "<robot name>/<link name>"
    body_links = [label.split("/")[-1] for label in model.body_label]
    assert sorted(body_links) == sorted(robot.link_names)
    assert all(label.split("/")[0] == robot.name for label in model.body_label)
    # the joint order is mapped by name: each actuated URDF joint has one coordinate in Newton
    joint_names = [label.split("/")[-1] for label in model.joint_label]
    q_start = model.joint_q_start.numpy()
    n_coords = np.diff(q_start)
    newton_actuated = {name for name, n in zip(joint_names, n_coords) if n > 0}
    assert newton_actuated == set(robot.joint_names)
    assert all(n_coords[joint_names.index(name)] == 1 for name in robot.joint_names)
    coord = np.array([q_start[joint_names.index(name)] for name in robot.joint_names], dtype=int)
    assert model.joint_coord_count == robot.dof  # fixed root: nothing else moves
    # Newton's joint limits are the URDF's where the URDF has them
    lower, upper = robot.joint_limits
    dof = np.array([model.joint_qd_start.numpy()[joint_names.index(name)] for name in robot.joint_names], dtype=int)
    finite = np.isfinite(lower)
    np.testing.assert_allclose(model.joint_limit_lower.numpy()[dof][finite], lower[finite], atol=1e-6)
    np.testing.assert_allclose(model.joint_limit_upper.numpy()[dof][finite], upper[finite], atol=1e-6)

    state = model.state()
    for q in _sample(robot, rng, 5):
        joint_q = np.zeros(model.joint_coord_count, dtype=np.float32)
        joint_q[coord] = q
        model.joint_q.assign(joint_q)
        state.joint_q.assign(joint_q)
        newton.eval_fk(model, state.joint_q, state.joint_qd, state)
        body_q = state.body_q.numpy().astype(np.float64)
        poses = robot.forward_kinematics(q)
        for i, link in enumerate(body_links):
            expected = poses[link]
            np.testing.assert_allclose(body_q[i, :3], expected[:3, 3], atol=1e-4, err_msg=f"{link} at q={q}")
            angle = _rotation_angle(_quat_xyzw_to_matrix(body_q[i, 3:]).T @ expected[:3, :3])
            assert angle < 1e-4, f"{link} at q={q}: orientations differ by {angle} rad"


def test_mobile_manipulator_is_a_panda_on_a_base():
    robot = RobotDescription.from_urdf(MANIPULATOR)
    assert robot.name == "mobile_manipulator"
    assert robot.root_link == "base"
    assert robot.joint_names == ARM + FINGERS  # 9 URDF joints; wmppi adds the 3 of the base
    lower, upper = robot.joint_limits
    velocity, effort = robot.velocity_limits, robot.effort_limits
    for i, name in enumerate(robot.joint_names):
        np.testing.assert_allclose((lower[i], upper[i], velocity[i], effort[i]), PANDA_LIMITS[name], err_msg=name)
    assert (lower[3], upper[3]) == (-3.0718, -0.0698)
    assert robot.chain("base", "panda_grasp") == ARM
    assert robot.chain("panda_link0", "panda_link4") == ARM[:4]
    assert robot.chain("panda_hand", "panda_leftfinger") == ("panda_finger_joint1",)
    assert robot.chain("base", "panda_rightfinger") == ARM + ("panda_finger_joint2",)
    assert robot.chain("base", "base") == ()
    assert robot.chain("panda_link7", "panda_grasp", include_fixed=True) == ("panda_hand_joint", "panda_grasp_joint")
    with pytest.raises(ValueError, match="not below"):
        robot.chain("panda_grasp", "base")
    with pytest.raises(ValueError, match="no link 'panda_link8'"):
        robot.chain("base", "panda_link8")


def _modified_dh(a, d, alpha, theta):
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array([[ct, -st, 0.0, a],
                     [st * ca, ct * ca, -sa, -d * sa],
                     [st * sa, ct * sa, ca, d * ca],
                     [0.0, 0.0, 0.0, 1.0]])


def test_mobile_manipulator_arm_follows_the_panda_dh_parameters(rng):
    """The flange pose against Franka's published (Craig) DH table, an independent statement of the kinematics."""
    robot = RobotDescription.from_urdf(MANIPULATOR)
    dh = [(0.0, 0.333, 0.0), (0.0, 0.0, -math.pi / 2), (0.0, 0.316, math.pi / 2), (0.0825, 0.0, math.pi / 2),
          (-0.0825, 0.384, -math.pi / 2), (0.0, 0.0, math.pi / 2), (0.088, 0.0, math.pi / 2)]
    mount = np.eye(4)
    mount[:3, 3] = (0.2, 0.0, 0.15)  # on the base's top face, 0.2 m forward
    hand = _modified_dh(0.0, 0.0, 0.0, -math.pi / 4)  # the hand is turned -45 deg about the flange's z
    for q in _sample(robot, rng, 5):
        t = mount.copy()
        for (a, d, alpha), theta in zip(dh, q[:7]):
            t = t @ _modified_dh(a, d, alpha, theta)
        t = t @ _modified_dh(0.0, 0.107, 0.0, 0.0) @ hand
        poses = robot.forward_kinematics(q)
        np.testing.assert_allclose(poses["panda_link0"], mount, atol=1e-9)
        np.testing.assert_allclose(poses["panda_hand"], t, atol=1e-6)
        grasp = t @ _modified_dh(0.0, 0.1034, 0.0, 0.0)
        np.testing.assert_allclose(poses["panda_grasp"], grasp, atol=1e-6)
    # the familiar zero pose: flange at (0.088, 0, 0.926) above panda_link0, pointing down
    zero = robot.forward_kinematics(np.zeros(robot.dof))["panda_hand"]
    np.testing.assert_allclose(zero[:3, 3], (0.2 + 0.088, 0.0, 0.15 + 0.926), atol=1e-6)
    np.testing.assert_allclose(zero[:3, 2], (0.0, 0.0, -1.0), atol=1e-6)


def test_mobile_manipulator_fingers_open_symmetrically():
    robot = RobotDescription.from_urdf(MANIPULATOR)
    q = np.zeros(robot.dof)
    q[3], q[5] = -1.5, 1.5
    q[7:] = 0.03
    poses = robot.forward_kinematics(q)
    hand, grasp = poses["panda_hand"], poses["panda_grasp"]
    left = np.linalg.solve(hand, poses["panda_leftfinger"])[:3, 3]
    right = np.linalg.solve(hand, poses["panda_rightfinger"])[:3, 3]
    np.testing.assert_allclose(left, (0.0, 0.03, 0.0584), atol=1e-9)
    np.testing.assert_allclose(right, (0.0, -0.03, 0.0584), atol=1e-9)
    # the grasp frame lies between the fingers, on the hand's axis
    np.testing.assert_allclose(np.linalg.solve(hand, grasp)[:3, 3], (0.0, 0.0, 0.1034), atol=1e-9)
    ancestor, offset = robot.fixed_ancestor("panda_grasp")
    assert ancestor == "panda_link7"  # where Newton merges it with collapse_fixed_joints=True
    np.testing.assert_allclose(poses["panda_link7"] @ offset, grasp, atol=1e-6)
    assert robot.fixed_ancestor("panda_link3") == ("panda_link3", pytest.approx(np.eye(4)))


def test_mobile_manipulator_physical_properties():
    root = ET.parse(MANIPULATOR).getroot()
    assert root.find(".//mesh") is None  # primitives only
    arm_links = {f"panda_link{i}" for i in range(1, 8)}
    total = 0.0
    for link in root.findall("link"):
        name = link.get("name")
        inertial = link.find("inertial")
        assert inertial is not None, name
        mass = float(inertial.find("mass").get("value"))
        el = inertial.find("inertia")
        ixx, iyy, izz, ixy, ixz, iyz = (float(el.get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"))
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        eig = np.linalg.eigvalsh(inertia)
        assert mass > 0.0, name
        floor = 1e-4 if "finger" in name or name == "panda_grasp" else 1e-3
        assert eig.min() >= floor * 0.999, (name, eig)
        assert eig[0] + eig[1] >= eig[2] * (1 - 1e-9), (name, eig)  # a physical inertia
        if name in arm_links:
            total += mass
        shapes = [g for c in link.findall("collision") for g in c.find("geometry")]
        assert all(g.tag in ("box", "cylinder", "sphere") for g in shapes), name
        if name != "panda_grasp":
            assert shapes, f"{name} has no collision geometry"
    assert 15.0 < total < 21.0  # the Panda's links 1-7 weigh about 18 kg
    base = root.find("link[@name='base']")
    assert float(base.find("inertial/mass").get("value")) == pytest.approx(50.0)
    assert base.find("collision/geometry/box").get("size") == "0.6 0.5 0.3"
    # each finger has a thin flat pad whose inner face is the finger's y = 0 plane
    for finger, sign in (("panda_leftfinger", 1.0), ("panda_rightfinger", -1.0)):
        boxes = [(c.find("origin"), c.find("geometry/box")) for c in root.findall(f"link[@name='{finger}']/collision")]
        pads = [(np.array(o.get("xyz").split(), float), np.array(b.get("size").split(), float))
                for o, b in boxes if b is not None and float(b.get("size").split()[1]) <= 0.005]
        assert len(pads) == 1, finger
        (centre, size), = pads
        assert centre[1] - sign * size[1] / 2 == pytest.approx(0.0, abs=1e-9)
        assert size[0] >= 0.015 and size[2] >= 0.015


def test_manipulator_holds_a_pose_in_xpbd():
    """Half a second under SolverXPBD(iterations=4), dt 0.01, on the omnidirectional base, with gravity compensated."""
    builder = newton.ModelBuilder()
    Dof = newton.ModelBuilder.JointDofConfig
    builder.add_urdf(str(MANIPULATOR), xform=wp.transform((0.0, 0.0, 0.15), wp.quat_identity()),
                     collapse_fixed_joints=True, enable_self_collisions=False,
                     base_joint={"joint_type": newton.JointType.D6,
                                 "linear_axes": [Dof(axis=newton.Axis.X, target_kd=3000.0),
                                                 Dof(axis=newton.Axis.Y, target_kd=3000.0)],
                                 "angular_axes": [Dof(axis=newton.Axis.Z, target_kd=60.0)]})
    names = [label.split("/")[-1] for label in builder.joint_label]
    target = dict(zip(ARM + FINGERS, (0.4, -0.6, 0.3, -2.2, 0.2, 1.9, 0.8, 0.03, 0.03)))
    start = {n: v + (0.2 if n in ARM else 0.0) for n, v in target.items()}  # the arm starts 0.2 rad off
    coords = []
    for name, value in target.items():
        j = names.index(name)
        c, d = builder.joint_q_start[j], builder.joint_qd_start[j]
        coords.append(c)
        builder.joint_q[c] = start[name]
        builder.joint_target_q[c] = value
        builder.joint_target_ke[d] = 1000.0
        builder.joint_target_kd[d] = 100.0
    model = builder.finalize(device="cpu")
    solver = newton.solvers.SolverXPBD(model, iterations=4)
    s0, s1, control = model.state(), model.state(), model.control()
    newton.eval_fk(model, model.joint_q, model.joint_qd, s0)
    lift = np.zeros((model.body_count, 6), dtype=np.float32)
    lift[:, 2] = model.body_mass.numpy() * 9.81  # m g up at each body's centre of mass (force first)
    lift = wp.array(lift, dtype=wp.spatial_vector, device="cpu")
    for _ in range(100):
        wp.copy(s0.body_f, lift)
        solver.step(s0, s1, control, None, 0.01)
        s0, s1 = s1, s0
    joint_q, joint_qd = wp.zeros_like(model.joint_q), wp.zeros_like(model.joint_qd)
    newton.eval_ik(model, s0, joint_q, joint_qd)
    q = joint_q.numpy()
    assert np.all(np.isfinite(s0.body_q.numpy()))
    np.testing.assert_allclose(q[coords], list(target.values()), atol=0.05)
    np.testing.assert_allclose(q[:3], 0.0, atol=0.02)  # the base stays put


def test_errors_name_the_file(tmp_path):
    missing = tmp_path / "no_such_robot.urdf"
    with pytest.raises(ValueError, match="no_such_robot.urdf: URDF file not found"):
        RobotDescription.from_urdf(missing)
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'")
    with pytest.raises(ValueError, match="broken.urdf: not a valid URDF"):
        RobotDescription.from_urdf(broken)
    dangling = tmp_path / "dangling.urdf"
    dangling.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
                        "<parent link='a'/><child link='b'/><axis xyz='0 0 1'/></joint></robot>")
    with pytest.raises(ValueError, match="dangling.urdf: not a valid URDF: joint 'j' names an unknown link 'b'"):
        RobotDescription.from_urdf(dangling)


def test_forward_kinematics_shapes_and_checks():
    robot = RobotDescription.from_urdf(MANIPULATOR)
    lower, upper = robot.joint_limits
    q = np.stack([lower, upper, (lower + upper) / 2])
    batch = robot.forward_kinematics(q)
    assert set(batch) == set(robot.link_names)
    assert all(m.shape == (3, 4, 4) for m in batch.values())
    single = robot.forward_kinematics(q[2])
    np.testing.assert_allclose(single["panda_grasp"], batch["panda_grasp"][2], atol=1e-12)
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        robot.forward_kinematics(np.zeros(7))
    with pytest.raises(ValueError, match="finite"):
        robot.forward_kinematics(np.full(9, np.nan))
    base = RobotDescription.from_urdf(ROBOTS / "omni_base.urdf")  # no joints at all
    assert base.dof == 0 and base.joint_names == () and base.link_names == ("base",)
    np.testing.assert_allclose(base.forward_kinematics(np.zeros(0))["base"], np.eye(4))


def test_import_is_light():
    code = "import sys, wmppi.robot; assert 'torch' not in sys.modules and 'pytorch_kinematics' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)
