"""Live parameters: every task field marked live reaches the kernels' device arrays of a running planner without
a new graph, and a planner changed live plans exactly as one built with the changed task."""

import numpy as np
import pytest

from wmppi.config import ConfigError
from wmppi.gui.controls import task_controls
from wmppi.gui.live_params import apply_live, is_live, read_live
from wmppi.gui.task_document import TaskDocument
from wmppi.planner import Planner
from wmppi.world import SimulatedWorld

K = 16


def _new_value(control):
    """A valid value unlike the current one."""
    if control.key == "discount":
        return 0.9
    if control.key == "mppi.eta_lower":
        return 3.0
    if control.key == "mppi.eta_upper":
        return 8.0
    if control.key == "mppi.beta_min":
        return 2.0e-4
    if control.key == "mppi.beta_max":
        return 5.0e3
    if control.key == "mppi.beta_step":
        return 0.2
    return round(control.value * 0.5 + 0.1, 3)


@pytest.fixture(scope="module")
def document():
    return TaskDocument("push_box", {"mppi.samples": K})


@pytest.fixture(scope="module")
def state(document):
    return SimulatedWorld(document.task, device="cpu").observe()


def test_every_live_field_reaches_the_device_without_a_new_graph_and_plans_as_a_rebuilt_planner(document, state,
                                                                                                 device):
    controls = [c for c in task_controls(document.task) if c.live]
    # the generated live controls: every weight, every control's sigma, the temperature and the discount
    assert {c.key for c in controls} >= {f"objective.{i}.weight" for i in range(len(document.task.objective))} | {
        "robots.0.controls.0.noise_sigma", "discount", "mppi.eta_lower", "mppi.eta_upper", "mppi.beta_min",
        "mppi.beta_max", "mppi.beta_step"}
    assert all(is_live(c.key) for c in controls)
    live = Planner(document.task, device=device, seed=3)
    graph = live.mppi._graph
    assert live.mppi.captured  # a captured graph (a CPU one too): its launch arguments are baked in
    changed = TaskDocument("push_box", {"mppi.samples": K})
    for c in controls:
        value = _new_value(c)
        assert read_live(live, c.key) == pytest.approx(c.value, rel=1e-6)
        assert apply_live(live, c.key, value) == pytest.approx(value, rel=1e-6), c.key
        changed.set(c.key, value)
    assert live.mppi._graph is graph  # no recapture
    rebuilt = Planner(changed.task, device=device, seed=3)
    for _ in range(3):
        u_live, u_rebuilt = live.compute_action(state), rebuilt.compute_action(state)
        np.testing.assert_allclose(u_live, u_rebuilt, rtol=1e-5, atol=1e-6)
        d_live, d_rebuilt = live.diagnostics(), rebuilt.diagnostics()
        assert d_live.min_cost == pytest.approx(d_rebuilt.min_cost, rel=1e-5)
        assert d_live.beta == pytest.approx(d_rebuilt.beta, rel=1e-5)
    assert live.mppi._graph is graph


@pytest.mark.parametrize("key", ["objective.1.weight", "objective.4.weight"])  # a pose term, the contact term
def test_zeroing_a_weight_live_changes_the_plan_as_a_planner_without_it(document, state, key):
    base = Planner(document.task, device="cpu", seed=5)
    live = Planner(document.task, device="cpu", seed=5)
    graph = live.mppi._graph
    apply_live(live, key, 0.0)
    assert live.mppi._graph is graph and read_live(live, key) == 0.0
    without = Planner(TaskDocument("push_box", {"mppi.samples": K, key: 0.0}).task, device="cpu", seed=5)
    u_base, u_live, u_without = (p.compute_action(state) for p in (base, live, without))
    np.testing.assert_allclose(u_live, u_without, rtol=1e-5, atol=1e-6)
    c_base, c_live = base.diagnostics().min_cost, live.diagnostics().min_cost
    assert c_live == pytest.approx(without.diagnostics().min_cost, rel=1e-5)
    # a zeroed non-negative term lowers the costs (the contact term: where a rollout touches an obstacle)
    assert c_live < c_base if key == "objective.1.weight" else c_live <= c_base


def test_bad_values_are_refused_and_never_reach_the_device(document):
    planner = Planner(document.task, device="cpu")
    apply_live(planner, "mppi.eta_upper", 40.0)  # a wide band, whose lower end K samples cannot reach below
    for key, value, match in [("objective.1.weight", float("nan"), "finite"),
                              ("robots.0.controls.0.noise_sigma", -0.1, "noise_sigma"),
                              ("mppi.eta_lower", float(K), "samples"),  # a band that K samples cannot reach
                              ("mppi.eta_upper", 2.0, "eta_lower"),
                              ("discount", 0.0, "gamma"),
                              ("mppi.samples", 64, "new planner")]:
        before = read_live(planner, key) if is_live(key) else None
        with pytest.raises(ConfigError, match=match):
            apply_live(planner, key, value)
        if before is not None:
            assert read_live(planner, key) == before
    for key, value in [("objective.1.weight", float("nan")), ("robots.0.controls.0.noise_sigma", -0.1),
                       ("mppi.eta_upper", 2.0), ("discount", 1.5)]:
        with pytest.raises(ConfigError):
            TaskDocument("push_box", {"mppi.samples": K}).set(key, value)


def test_a_saved_document_loads_as_the_task_with_its_changes(tmp_path):
    from wmppi.task import load_task

    doc = TaskDocument("push_box", {"mppi.samples": K})
    doc.set("objective.1.weight", 1.5)
    doc.set("simulation.solver", "semi_implicit")
    task = load_task(doc.save(tmp_path / "tuned.yaml"))
    assert task.objective[1].weight == 1.5 and task.mppi["samples"] == K
    assert task.simulation.solver == "semi_implicit" and task.simulation.solver_options == {}
    assert task.objective[0].weight == doc.task.objective[0].weight
