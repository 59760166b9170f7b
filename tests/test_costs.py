"""The cost kernels against NumPy on random poses and synthetic contact rows (CPU)."""

import numpy as np
import warp as wp

from wmppi.kernels import costs as k


def _quat_xyzw(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _rotate(q, v):
    x, y, z, w = q
    u = np.array([x, y, z])
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def _quat_mul(a, b):  # xyzw
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def _yaw(q):
    x, y, z, w = q
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _wrap(a, symmetry):
    period = 2 * np.pi / symmetry
    return (a + period / 2) % period - period / 2


def _reference_terms(p, q, row, reference, goal, goal_yaw, scale=0.0, fixed=None, offset=(0.0, 0.0, 0.0)):
    kind, body, target, option = row
    pb = p[body] + _rotate(q[body], np.asarray(offset))  # the point ``offset`` of the body's frame
    pt, qt = (p[target], q[target]) if target >= 0 else (fixed[:3], fixed[3:])
    if kind == k.CLEARANCE:
        d = pb - pt
        return max(scale - np.linalg.norm(d[:2] if option else d), 0.0)
    if kind == k.BODY_DISTANCE:
        d = pb - pt
        return np.linalg.norm(d[:2] if option else d)
    if kind == k.GOAL_DISTANCE:
        d = pb - goal
        return np.linalg.norm(d[:2] if option else d)
    if kind == k.GOAL_YAW:
        r = np.linalg.norm((pb - goal)[:2])
        fade = min(1.0, (scale / r) ** 2) if scale > 0 else 1.0
        return abs(_wrap(_yaw(q[body]) - goal_yaw, option)) * fade
    if kind == k.YAW_ALIGNMENT:
        return abs(_wrap(_yaw(q[body]) - _yaw(qt), option))
    if kind == k.PUSH_ALIGNMENT:
        a, b = (pt - pb)[:2], (goal - pb)[:2]
        fade = min(np.linalg.norm(b) / scale, 1.0) ** 2 if scale > 0 else 1.0
        return (a @ b / (np.linalg.norm(a) * np.linalg.norm(b) + 1e-6) + 1.0) * fade
    inv = reference * np.array([-1, -1, -1, 1])
    x, y, z, w = _quat_mul(q[body], inv)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    return np.hypot(roll, pitch)


def test_pose_terms_match_numpy():
    rng = np.random.default_rng(3)
    K, nb, T, column = 7, 3, 4, 2
    p = rng.uniform(-1, 1, size=(K, nb, 3))
    q = _quat_xyzw(rng, K * nb).reshape(K, nb, 4)
    rows = np.array([(k.BODY_DISTANCE, 0, 1, 1), (k.BODY_DISTANCE, 2, 0, 0), (k.GOAL_DISTANCE, 1, 1, 0),
                     (k.GOAL_DISTANCE, 2, 2, 1), (k.GOAL_YAW, 1, 1, 4), (k.GOAL_YAW, 0, 0, 1),
                     (k.YAW_ALIGNMENT, 0, 2, 4), (k.YAW_ALIGNMENT, 1, 0, 1),
                     (k.PUSH_ALIGNMENT, 1, 0, 0), (k.PUSH_ALIGNMENT, 2, 1, 0),
                     (k.CLEARANCE, 0, 1, 1), (k.CLEARANCE, 2, -1, 0), (k.BODY_DISTANCE, 1, -1, 1),
                     (k.YAW_ALIGNMENT, 2, -1, 1), (k.GOAL_YAW, 2, 2, 4), (k.ROLL_PITCH, 2, 2, 0)],
                    dtype=np.int32)
    # rows with target -1 measure to a fixed pose (an obstacle): one pose per row, identity for the others
    fixed = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (len(rows), 1))
    fixed[rows[:, 2] < 0] = [0.3, -0.2, 0.1, 0.0, 0.0, np.sin(0.4), np.cos(0.4)]
    weights = rng.uniform(0.1, 3.0, size=len(rows)).astype(np.float32)
    references = np.tile([0.0, 0.0, 0.0, 1.0], (len(rows), 1))
    references[-1] = [1.0, 0.0, 0.0, 0.0]  # gripper pointing down: a half turn about x
    scales = np.zeros(len(rows))
    scales[9] = 1.5  # the second alignment term fades: bodies are within 1.5 m of the goal (partly faded)
    scales[10:12] = 0.6, 0.9  # clearances: some pairs of bodies lie within these, some beyond
    scales[14] = 0.8  # the yaw term faded in: some bodies lie within 0.8 m of the goal in x-y, some beyond
    offsets = np.zeros((len(rows), 3))
    offsets[[0, 3, 9, 11]] = rng.uniform(-0.3, 0.3, size=(4, 3))  # points off the body's origin (a base's front)
    goal, goal_yaw = np.array([0.4, -0.3, 0.2]), 0.7
    costs = wp.full((K, T), 0.5, dtype=float)
    wp.launch(k.cost_pose_terms, dim=K, inputs=[
        wp.array(np.concatenate([p, q], axis=2).reshape(-1, 7).astype(np.float32), dtype=wp.transform), nb,
        wp.array(rows, dtype=wp.vec4i), wp.array(weights), wp.array(references.astype(np.float32), dtype=wp.quat),
        wp.array(scales.astype(np.float32)), wp.array(offsets.astype(np.float32), dtype=wp.vec3),
        wp.array(fixed.astype(np.float32), dtype=wp.transform), wp.array(goal[None].astype(np.float32), dtype=wp.vec3),
        wp.array([goal_yaw], dtype=float), column, costs])
    expected = np.full((K, T), 0.5)
    clearances = []
    for w in range(K):
        terms = [_reference_terms(p[w], q[w], rows[i], references[i], goal, goal_yaw, scales[i], fixed[i], offsets[i])
                 for i in range(len(rows))]
        clearances.append(terms[10:12])
        expected[w, column] += sum(weights[i] * terms[i] for i in range(len(rows)))
    clearances = np.array(clearances)
    r = np.linalg.norm(p[:, 2, :2] - goal[:2], axis=1)
    assert (r < scales[14]).any() and (r > scales[14]).any()
    assert (clearances > 0).any(0).all() and (clearances == 0).any(0).all()  # each row on both sides of its radius
    np.testing.assert_allclose(costs.numpy(), expected, rtol=2e-5, atol=2e-5)


def test_contact_cost_adds_force_and_penetration_of_the_group_only():
    # rows: world 0 shape 0 (group) vs shape 1; world 1 shape 2 (group) vs ground; world 1 shape 3 (other) vs 2;
    # world 0 shape 1 vs shape 0 beyond the live count
    shape0 = np.array([0, 2, 3, 1], dtype=np.int32)
    shape1 = np.array([1, 4, 2, 0], dtype=np.int32)  # shape 4 is the ground
    shape_world = np.array([0, 0, 1, 1, -1], dtype=np.int32)
    groups = np.array([1, 0, 1, 0, -1], dtype=np.int32)  # shapes 0 and 2 in group bit 1; shape 4 the ground
    distance = np.array([-0.01, -0.02, 0.005, -0.5], dtype=np.float32)
    force = np.zeros((4, 6), dtype=np.float32)
    force[:, :3] = [[3.0, 4.0, 0.0], [9.0, 0.0, 0.0], [0.0, 2.0, 0.0], [100.0, 0.0, 0.0]]
    K, margin, stiffness, weight = 2, 0.002, 1000.0, 0.5
    for with_force in (True, False):
        costs = wp.zeros((K, 1), dtype=float)
        f = wp.array(force, dtype=wp.spatial_vector) if with_force else wp.empty(0, dtype=wp.spatial_vector)
        wp.launch(k.cost_contact, dim=4, inputs=[wp.array([3], dtype=int), wp.array(shape0), wp.array(shape1),
                                                 wp.array(distance), f, wp.array(shape_world), wp.array(groups), 1,
                                                 margin, stiffness, wp.array([weight], dtype=float), 0, 0, costs])
        # world 0: row 0 (|f| 5, penetration 12 mm); world 1: row 2 (|f| 2, a 5 mm gap); ground and dead rows: none
        expected = weight * np.array([(5.0 if with_force else 0.0) + stiffness * 0.012,
                                      (2.0 if with_force else 0.0)])
        np.testing.assert_allclose(costs.numpy()[:, 0], expected, rtol=1e-5)


def test_grasp_closure_matches_numpy_and_rewards_closing_only_near_the_object():
    rng = np.random.default_rng(5)
    K, nb, ncoords, radius, weight = 6, 2, 4, 0.03, 6.0
    p = np.zeros((K, nb, 3))
    p[:, 1] = [0.5, 0.0, 0.4]  # the object
    p[:, 0] = p[:, 1] + np.array([[0.0, 0.0, d] for d in (0.0, 0.01, 0.02, 0.05, 0.2, 0.0)])  # the grasp point
    q = np.tile([0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0], (K * nb, 1))
    q[:, :3] = p.reshape(-1, 3)
    coords, lower, opening = np.array([1, 3]), np.array([0.0, 0.0]), np.array([0.038, 0.038])
    joint_q = rng.uniform(-0.01, 0.04, size=(K, ncoords))
    joint_q[5, coords] = opening  # world 5: the gripper at its opening, at the object
    costs = wp.zeros((K, 1), dtype=float)
    wp.launch(k.cost_grasp_closure, dim=K, inputs=[
        wp.array(q.astype(np.float32), dtype=wp.transform), nb, 0, 1, wp.array(joint_q.reshape(-1).astype(np.float32)),
        ncoords, wp.array(coords.astype(np.int32)), wp.array(lower.astype(np.float32)),
        wp.array(opening.astype(np.float32)), radius, wp.array([weight], dtype=float), 0, 0, costs])
    c = np.minimum((opening - joint_q[:, coords]) / (opening - lower), 1.0)
    d = np.linalg.norm(p[:, 0] - p[:, 1], axis=1)
    s = np.exp(-(d / radius) ** 2)
    expected = weight * ((1 - s) * np.maximum(0.0, (c ** 2).max(axis=1)) - s * np.maximum(0.0, c.min(axis=1)))
    np.testing.assert_allclose(costs.numpy()[:, 0], expected, rtol=1e-4, atol=1e-6)
    assert costs.numpy()[5, 0] == 0.0  # an open gripper costs nothing, even at the object

    def cost_at(distance, closure):
        p2 = q.copy()[:2]
        p2[0, :3] = [0.5, 0.0, 0.4 + distance]
        p2[1, :3] = [0.5, 0.0, 0.4]
        jq = np.full(ncoords, 0.038 * (1 - closure), dtype=np.float32)
        out = wp.zeros((1, 1), dtype=float)
        wp.launch(k.cost_grasp_closure, dim=1, inputs=[
            wp.array(p2.astype(np.float32), dtype=wp.transform), nb, 0, 1, wp.array(jq), ncoords,
            wp.array(coords.astype(np.int32)), wp.array(lower.astype(np.float32)), wp.array(opening.astype(np.float32)),
            radius, wp.array([weight], dtype=float), 0, 0, out])
        return float(out.numpy()[0, 0])

    assert cost_at(0.0, 0.8) < cost_at(0.0, 0.2) < 0.0  # at the object, closing pays
    assert cost_at(0.3, 0.8) > cost_at(0.3, 0.2) > 0.0  # far from it, closing costs
    # opened wider than the opening (closure < 0): nothing near the object, so approaching it never costs
    assert cost_at(0.0, -0.05) == 0.0
    assert cost_at(0.0, -0.05) < cost_at(0.02, -0.05) < cost_at(0.3, -0.05)


def _running_costs(sim, objective, state):
    """The objective's running cost of every world of ``sim`` reset to ``state`` (one column)."""
    sim.set_world_state(state)
    sim.reset()
    objective.bind(sim)
    costs = wp.zeros((sim.world_count, 1), dtype=float)
    objective.running(sim, None, 0, costs)
    return costs.numpy()[:, 0]


def test_push_box_objective_terms_reach_the_kernel_as_the_task_declares():
    """Binding push_box's objective: each declared term, its bodies and options, against NumPy on the sim's poses."""
    from wmppi.objective import WeightedSumObjective
    from wmppi.simulator import Simulator
    from wmppi.task import load_task

    task = load_task("push_box")
    sim = Simulator(task, 2)
    s = sim.initial_state.copy()
    b = sim.coord_index("box")
    s.joint_q[0:3] = (0.1, -0.2, 0.4)
    s.joint_q[b:b + 2] = (1.9, 0.22)  # 0.13 m from the goal: inside the alignment term's fade radius
    s.joint_q[b + 3:b + 7] = (0.0, 0.0, np.sin(0.6), np.cos(0.6))  # yaw 1.2 rad: 4-fold symmetry wraps it to -0.37
    costs = _running_costs(sim, WeightedSumObjective.from_task(task), s)

    robot, box = sim.body_poses("robot")[0], sim.body_poses("box")[0]
    goal = np.array([task.pose("1").goal[0], task.pose("1").goal[1], 0.0])
    goal_yaw = task.pose("1").goal[2]
    weights = {t.type: t.weight for t in task.objective}
    radius = next(t.radius for t in task.objective if t.type == "push_alignment")
    a, g = (robot[:3] - box[:3])[:2], (goal - box[:3])[:2]
    assert 0.0 < np.linalg.norm(g) < radius
    fade = (np.linalg.norm(g) / radius) ** 2
    expected = (weights["body_distance"] * np.linalg.norm((robot[:3] - box[:3])[:2])
                + weights["goal_distance"] * np.linalg.norm((box[:3] - goal)[:2])
                + weights["goal_yaw"] * abs(_wrap(_yaw(box[3:]) - goal_yaw, 4))
                + weights["push_alignment"] * (a @ g / (np.linalg.norm(a) * np.linalg.norm(g) + 1e-6) + 1.0) * fade)
    # the obstacles are far: the contact term adds nothing
    np.testing.assert_allclose(costs, expected, rtol=1e-4)


def test_pick_yaw_alignment_reaches_the_kernel_as_the_task_declares():
    """pick's gripper-to-cube yaw term: its bodies and the cube's 4-fold symmetry, against NumPy on the sim's poses."""
    from wmppi.objective import WeightedSumObjective
    from wmppi.simulator import Simulator
    from wmppi.task import load_task

    task = load_task("pick")
    (term,) = [t for t in task.objective if t.type == "yaw_alignment"]
    sim = Simulator(task, 1)
    s = sim.initial_state.copy()
    c = sim.coord_index("cube")
    s.joint_q[c + 3:c + 7] = (0.0, 0.0, np.sin(0.6), np.cos(0.6))  # yaw 1.2 rad: 4-fold symmetry wraps it to -0.37
    cost = _running_costs(sim, WeightedSumObjective([term]), s)[0]
    grasp, cube = sim.body_poses(term.actor)[0], sim.body_poses("cube")[0]
    error = _wrap(_yaw(grasp[3:]) - _yaw(cube[3:]), 4)
    assert 0.1 < abs(error) < np.pi / 4
    np.testing.assert_allclose(cost, term.weight * abs(error), rtol=1e-4)


def test_clearance_to_an_obstacle_costs_only_within_its_radius():
    """push_box's box against obstacle_1, a fixed actor: weight * max(0, radius - |p_box - p_obstacle|) in x-y."""
    from wmppi.objective import WeightedSumObjective
    from wmppi.simulator import Simulator
    from wmppi.task import TermConfig, load_task

    task = load_task("push_box")
    term = TermConfig(type="clearance", actor="box", target="obstacle_1", planar=True, weight=5.0, radius=0.55)
    sim = Simulator(task, 1, pose="2")  # obstacle_1 where pose 2 puts it, not where the default pose does
    obstacle = np.array(task.pose("2").actors["obstacle_1"][:2])
    assert not np.allclose(obstacle, task.pose("1").actors["obstacle_1"][:2])
    np.testing.assert_allclose(np.array(sim.fixed_pose("obstacle_1"))[:2], obstacle)
    assert sim.fixed_pose("goal") is None and sim.fixed_pose("box") is None
    b = sim.coord_index("box")
    found = []
    for offset in (0.4, 0.7):  # below the obstacle: 0.4 m (inside the radius), then 0.7 m (outside)
        s = sim.initial_state.copy()
        s.joint_q[b:b + 2] = obstacle - (0.0, offset)
        found.append(_running_costs(sim, WeightedSumObjective([term]), s)[0])
    np.testing.assert_allclose(found, [5.0 * (0.55 - 0.4), 0.0], rtol=1e-4, atol=1e-6)


def test_an_offset_measures_from_a_point_of_the_actor_that_turns_with_it():
    """body_distance with ``offset``: from the robot's front face (0.25 m ahead of its centre, turned by its yaw)."""
    from wmppi.objective import WeightedSumObjective
    from wmppi.simulator import Simulator
    from wmppi.task import TermConfig, load_task

    task = load_task("push_sphere")
    term = TermConfig(type="body_distance", actor="robot", target="ball", planar=True, weight=2.0,
                      offset=(0.25, 0.0, 0.0))
    sim = Simulator(task, 1)
    b = sim.coord_index("ball")

    def cost(yaw, ball_y):
        s = sim.initial_state.copy()
        s.joint_q[2] = yaw
        s.joint_q[b + 1] = ball_y
        c = _running_costs(sim, WeightedSumObjective([term]), s)[0]
        robot, ball = sim.body_poses("robot")[0], sim.body_poses("ball")[0]
        assert abs(_yaw(robot[3:]) - yaw) < 1e-5
        front = robot[:3] + _rotate(robot[3:], np.array([0.25, 0.0, 0.0]))
        return c, 2.0 * np.linalg.norm((front - ball[:3])[:2]), 2.0 * np.linalg.norm((robot[:3] - ball[:3])[:2])

    # the ball straight ahead: the front is 0.25 m nearer than the centre
    found, expected, centre = cost(0.0, 0.0)
    np.testing.assert_allclose([found, found], [expected, centre - 2.0 * 0.25], rtol=1e-5)
    # the ball ahead and to the left: turning towards it (+0.9 rad) brings the front nearer, turning away does not
    toward, expected_toward, _ = cost(0.9, 0.4)
    away, expected_away, _ = cost(-0.9, 0.4)
    np.testing.assert_allclose([toward, away], [expected_toward, expected_away], rtol=1e-5)
    assert away > toward + 0.3


def test_push_sphere_rates_the_last_push_above_a_stall():
    """A ball pushed from 6 cm to 1 cm of the goal (1 cm off the line) costs less than the ball left at 6 cm.

    Without the alignment term's fade the paper's cos(theta) + 1 turns 45 deg over that last push and the
    nearer ball costs more: the planner then stood still 5 to 9 cm out (RESULTS.md).
    """
    import dataclasses

    from wmppi.objective import WeightedSumObjective
    from wmppi.simulator import Simulator
    from wmppi.task import load_task

    task = load_task("push_sphere")
    goal = np.array(task.pose("1").goal[:2])
    sim = Simulator(task, 1)
    b = sim.coord_index("ball")

    def cost(objective, ball_offset):
        s = sim.initial_state.copy()
        ball = goal + ball_offset
        s.joint_q[b:b + 2] = ball
        s.joint_q[0:3] = (ball[0] - 0.40, ball[1], 0.0)  # behind it along x, the front face touching
        return _running_costs(sim, objective, s)[0]

    shipped = WeightedSumObjective.from_task(task)
    paper = WeightedSumObjective([dataclasses.replace(t, radius=0.0) if t.type == "push_alignment" else t
                                  for t in task.objective])
    stall, last_push = np.array([-0.06, 0.0]), np.array([-0.01, 0.01])
    assert cost(shipped, last_push) < cost(shipped, stall)
    assert cost(paper, last_push) > cost(paper, stall)


def test_each_term_type_is_described_once_and_consistently():
    import dataclasses

    from wmppi.kernels import costs as kernels
    from wmppi.objective import TERMS, TermSpec
    from wmppi.task import TermConfig

    fields = {f.name for f in dataclasses.fields(TermConfig)}
    for name, spec in TERMS.items():
        assert isinstance(spec, TermSpec) and spec.name == name and spec.doc
        assert set(spec.required) <= fields, (name, spec.required)
        # a pose term is a row of the one pose kernel; any other has its own kernel and launch
        assert (spec.pose_kind is not None) == (spec.kernel is kernels.cost_pose_terms) == (spec.launch is None), name
        assert spec.option in ("planar", "yaw_symmetry") and spec.radius in (None, "positive", "fade")
    kinds = [s.pose_kind for s in TERMS.values() if s.pose_kind is not None]
    assert len(kinds) == len(set(kinds)) == 7
    assert [n for n, s in TERMS.items() if s.needs_contacts] == ["contact"]
    assert {n for n, s in TERMS.items() if s.reads_joints} == {"joint_limits", "grasp_closure"}
