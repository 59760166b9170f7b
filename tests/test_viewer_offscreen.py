"""Off-screen frames of a task's scene (ViewerGL headless, Mesa's EGL where there is no GPU)."""

import numpy as np
import pytest

pytest.importorskip("pyglet", reason="the viewer extra")

from wmppi.recorder import Recorder, scene_camera  # noqa: E402
from wmppi.task import load_task  # noqa: E402
from wmppi.world import SimulatedWorld  # noqa: E402

W, H = 320, 240


def _matrix(m) -> np.ndarray:
    return np.asarray(m, dtype=np.float64).reshape(4, 4).T  # pyglet's Mat4 is column-major


def project(camera, point) -> tuple[int, int]:
    """Pixel (column, row from the top) of a world point [m]."""
    clip = _matrix(camera.get_projection_matrix()) @ _matrix(camera.get_view_matrix()) @ np.append(point, 1.0)
    ndc = clip[:3] / clip[3]
    return int(round((ndc[0] + 1.0) * 0.5 * W)), int(round((1.0 - ndc[1]) * 0.5 * H))


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    task = load_task("push_box")
    world = SimulatedWorld(task, device="cpu")
    goal = np.array([*task.pose(None).goal[:2], 0.005])
    position, target = scene_camera([world.pose_of("box")[:3], world.pose_of("robot")[:3], goal])
    camera = (position + (0.3, 0.0, 0.0), target + (0.3, 0.0, 0.5))  # the scene off the image's centre
    rec = Recorder(tmp_path_factory.mktemp("frames") / "still.png", world.sim.model, width=W, height=H, camera=camera)
    yield task, world, rec, goal
    rec.close()


def frame(rec, world):
    rec.record(world.sim.state, time=world.time)
    return rec.last_frame().astype(np.float64)


def test_frame_is_not_blank_and_changes(scene):
    task, world, rec, _ = scene
    first = frame(rec, world)
    assert first.shape == (H, W, 3)
    assert first.std() > 10.0  # not one colour
    for _ in range(10):
        world.apply(np.array([0.5, 0.0, 0.0]))
        world.advance()
    second = frame(rec, world)
    changed = np.abs(second - first).max(axis=2) > 30.0
    assert changed.sum() > 50  # the robot moved 0.2 m: its pixels changed


def test_robot_box_and_goal_appear_where_their_poses_say(scene):
    task, world, rec, goal = scene
    image = frame(rec, world)
    cam = rec.viewer.camera

    def colour(point):
        u, v = project(cam, point)
        assert 0 <= u < W and 0 <= v < H
        return image[v - 1:v + 2, u - 1:u + 2].reshape(-1, 3).mean(axis=0)

    box = world.pose_of("box")[:3]
    r, g, b = colour(box + (0.0, 0.0, 0.15))  # the top face's centre: orange (0.8, 0.5, 0.2)
    assert r > g + 20 and g > b + 20
    r, g, b = colour(goal)  # the goal marker: green (0.2, 0.8, 0.2)
    assert g > r + 60 and g > b + 60
    robot = world.pose_of("robot")[:3]
    r, g, b = colour(robot + (0.0, 0.0, 0.1))  # the base's top: blue
    assert b > r + 40
    ground = colour(goal + (0.0, -0.6, -0.005))  # beside the goal: the grey ground
    assert np.ptp(ground) < 25
    r, g, b = colour(np.array([1.4, -0.8, 0.5]))  # obstacle_2's top: light grey, brighter than the ground
    assert np.ptp([r, g, b]) < 25 and r > ground.mean() + 40
