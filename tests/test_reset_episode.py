"""A planner and a world reset for a new seed run the episode that a planner and a world built with that seed run
(``wmppi tune`` runs a trial's episodes of a pose this way)."""

import numpy as np
import pytest
import yaml
from tune_tiny_task import write_tiny_task

from wmppi.episode import run_episode
from wmppi.planner import Planner
from wmppi.task import load_task
from wmppi.world import SimulatedWorld


def _same(a, b):
    assert (a.success, a.time_to_goal, a.steps, a.touched_forbidden) == (b.success, b.time_to_goal, b.steps,
                                                                         b.touched_forbidden)
    for name in ("path", "costs", "etas"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("scramble", [False, True])
def test_a_reset_planner_and_world_run_the_episode_of_fresh_ones(tmp_path, scramble):
    path = write_tiny_task(tmp_path, max_time=0.8)
    data = yaml.safe_load(path.read_text())
    data["mppi"]["halton_scramble"] = scramble  # scrambled: the Halton digit permutations come from the seed
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    task = load_task(path)
    assert task.mppi_config().halton_scramble == scramble
    assert task.world_randomization and any(a.randomize.mass > 0 for a in task.objects)  # re-randomized below
    fresh = run_episode(task, seed=7, device="cpu")
    planner, world = Planner(task, seed=3, device="cpu"), SimulatedWorld(task, seed=3, device="cpu")
    first = run_episode(task, seed=3, device="cpu", planner=planner, world=world)
    assert first.steps > 1 and not np.array_equal(first.path, fresh.path)  # another seed: another episode
    planner.reset(seed=7)
    world.reset(seed=7)
    assert world.time == 0.0 and not world.touched_forbidden
    _same(run_episode(task, seed=7, device="cpu", planner=planner, world=world), fresh)


@pytest.mark.parametrize("bad", [1.5, "7", None, True])
def test_reset_takes_an_integer_seed(tmp_path, bad):
    task = load_task(write_tiny_task(tmp_path, max_time=0.8))
    planner, world = Planner(task, seed=3, device="cpu"), SimulatedWorld(task, seed=3, device="cpu")
    with pytest.raises(ValueError, match="seed must be an integer"):
        planner.reset(seed=bad)
    with pytest.raises(ValueError, match="seed must be an integer"):
        world.reset(seed=bad)
