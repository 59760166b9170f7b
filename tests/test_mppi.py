"""Whole MPPI iterations: against the reference, deterministic, graph replay, closed loop, bad samples."""

import numpy as np
import pytest
import warp as wp

from wmppi import MPPI, MPPIConfig
from wmppi import reference as ref
from wmppi.analytic import IntegratorRollout, PointMassRollout, UnicycleRollout

PM = dict(start=[0.0, 0.0, 0.0, 0.0], goal=[1.0, -0.5], dt=0.05, weights=[1.0, 0.1, 0.01, 5.0])


def _point_mass(device, **changes):
    options = dict(samples=200, horizon=12, nu=2, noise_sigma=(2.0, 2.0), u_min=(-3.0, -3.0), u_max=(3.0, 3.0),
                   n_knots=4, spline_degree=2, gamma=0.98, eta_lower=5.0, eta_upper=12.0, seed=5)
    options.update(changes)
    config = MPPIConfig(**options)
    rollout = PointMassRollout(device=device, **PM)
    return config, rollout, MPPI(config, rollout, device=device)


def _reference(config):
    return ref.ReferenceMPPI(config, lambda u: ref.point_mass_rollout(u, PM["start"], PM["goal"], PM["weights"],
                                                                        PM["dt"]))


@pytest.mark.parametrize("changes", [
    dict(),
    dict(noise="halton_fixed", sample_zero=True, spline_degree=3),
    dict(beta_rule="multiplicative", spline_degree=1),
    dict(covariance_update=True, samples=333),
])
def test_iterations_match_reference(device, changes):
    config, _, mppi = _point_mass(device, **changes)
    reference = _reference(config)
    plan, beta, sigma = np.zeros((config.horizon, config.nu)), config.beta, np.array(config.noise_sigma)
    for _ in range(3):
        mppi.step()
        r = reference.iterate(plan, beta, sigma, shift_values=mppi.shift.numpy().astype(np.float64))
        d = mppi.diagnostics()
        np.testing.assert_allclose(mppi.controls.numpy(), r.controls, atol=2e-4)
        assert d.beta == pytest.approx(r.beta, rel=2e-4)
        assert d.eta == pytest.approx(r.eta, rel=2e-3)
        np.testing.assert_allclose(mppi.plan_star_numpy(), r.plan_star, atol=2e-4)
        np.testing.assert_allclose(mppi.plan_numpy(), r.next_plan, atol=2e-4)
        np.testing.assert_allclose(mppi.sigma.numpy(), r.next_sigma, rtol=1e-4)
        np.testing.assert_allclose(mppi.command_numpy(), r.plan_star[0], atol=2e-4)
        assert d.best_index == int(np.argmin(r.costs))
        # continue the reference from the device state, so float32 drift does not accumulate
        plan = mppi.plan_numpy().astype(np.float64)
        beta = float(mppi.beta_state.numpy()[0])
        sigma = mppi.sigma.numpy().astype(np.float64)
    if config.noise == "halton_fixed":
        assert np.all(mppi.shift.numpy() == 0.0)


def test_gaussian_iteration_matches_reference(device):
    config, _, mppi = _point_mass(device, noise="gaussian", u_min=(-1e3, -1e3), u_max=(1e3, 1e3))
    mppi.step()
    noise = (mppi.controls.numpy().astype(np.float64) - 0.0) / np.array(config.noise_sigma)
    r = _reference(config).iterate(np.zeros((config.horizon, 2)), config.beta, noise=noise)
    np.testing.assert_allclose(mppi.plan_star_numpy(), r.plan_star, atol=2e-4)
    assert mppi.diagnostics().beta == pytest.approx(r.beta, rel=2e-4)


def _run_plans(device, capture, steps=5, **changes):
    _, _, mppi = _point_mass(device, **changes)
    if capture:
        mppi.capture()
    plans = []
    for _ in range(steps):
        mppi.step()
        plans.append(mppi.plan_star_numpy())
    return np.array(plans), mppi


@pytest.mark.parametrize("noise", ["halton_shifted", "gaussian"])
def test_same_seed_is_bit_identical(device, noise):
    a, _ = _run_plans(device, False, noise=noise)
    b, _ = _run_plans(device, False, noise=noise)
    np.testing.assert_array_equal(a, b)
    c, _ = _run_plans(device, False, noise=noise, seed=6)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("noise", ["halton_shifted", "gaussian"])
def test_graph_replay_equals_eager(device, noise):
    eager, m1 = _run_plans(device, False, noise=noise)
    graph, m2 = _run_plans(device, True, noise=noise)
    assert m2.captured and not m1.captured
    np.testing.assert_array_equal(eager, graph)
    assert m1.diagnostics() == m2.diagnostics()


def test_closed_loop_point_mass_reaches_goal(device):
    config, rollout, mppi = _point_mass(device, samples=256, horizon=16)
    mppi.capture()
    state = np.array(PM["start"], dtype=np.float64)
    goal = np.array(PM["goal"])
    for step in range(120):  # 6 s at 20 Hz
        rollout.set_state(state)
        mppi.step()
        state = rollout.advance(state, mppi.command_numpy())
        if np.linalg.norm(state[:2] - goal) < 0.05 and np.linalg.norm(state[2:]) < 0.1:
            break
    assert np.linalg.norm(state[:2] - goal) < 0.05, state
    assert step < 100


def test_closed_loop_unicycle_reaches_pose(device):
    goal = np.array([1.0, 1.0, np.pi / 2])
    config = MPPIConfig(samples=256, horizon=20, nu=2, noise_sigma=(0.8, 1.5), u_min=(-1.0, -2.0), u_max=(1.0, 2.0),
                        n_knots=5, spline_degree=2, eta_lower=5.0, eta_upper=15.0)
    rollout = UnicycleRollout(start=[0.0, 0.0, 0.0], goal=goal, dt=0.1, weights=[2.0, 1.0, 0.05, 20.0],
                              device=device)
    mppi = MPPI(config, rollout, device=device)
    mppi.capture()
    state = np.zeros(3)
    reached = None  # the step at which the pose was reached (the loop variable alone cannot tell)
    for step in range(150):  # 15 s at 10 Hz
        rollout.set_state(state)
        mppi.step()
        state = rollout.advance(state, mppi.command_numpy())
        yaw_error = abs(np.arctan2(np.sin(state[2] - goal[2]), np.cos(state[2] - goal[2])))
        if np.linalg.norm(state[:2] - goal[:2]) < 0.1 and yaw_error < 0.2:
            reached = step
            break
    assert reached is not None, state
    assert reached < 60, reached  # reached at step 19 on the CPU


class _PoisonedRollout:
    """Wraps a rollout and writes NaN into the costs of the samples in ``bad``."""

    def __init__(self, inner, bad, device):
        self.inner = inner
        self.mask = wp.array(np.asarray(bad, dtype=np.int32), device=device)

    def rollout(self, controls, step_costs, terminal_costs):
        self.inner.rollout(controls, step_costs, terminal_costs)
        wp.launch(_poison, dim=self.mask.shape[0], inputs=[self.mask, step_costs], device=self.mask.device)


@wp.kernel
def _poison(mask: wp.array[int], step_costs: wp.array2d[float]):
    k = wp.tid()
    if mask[k] != 0:
        step_costs[k, 0] = wp.nan


def test_nan_samples_are_ignored_and_counted(device):
    config = MPPIConfig(samples=64, horizon=8, nu=2, noise_sigma=(1.0, 1.0), u_min=(-2.0, -2.0), u_max=(2.0, 2.0))
    inner = PointMassRollout(device=device, **PM)
    bad = np.zeros(64, dtype=np.int32)
    bad[[3, 10, 63]] = 1
    mppi = MPPI(config, _PoisonedRollout(inner, bad, device), device=device)
    mppi.step()
    d = mppi.diagnostics()
    assert d.bad_samples == 3 and not d.all_bad
    assert np.all(mppi.weights.numpy()[bad == 1] == 0.0)
    assert np.all(np.isfinite(mppi.command_numpy()))


def test_all_bad_keeps_previous_plan_shifted(device):
    config = MPPIConfig(samples=16, horizon=6, nu=2, noise_sigma=(1.0, 1.0), u_min=(-2.0, -2.0), u_max=(2.0, 2.0))
    inner = PointMassRollout(device=device, **PM)
    plan = np.linspace(-1, 1, 12).reshape(6, 2)
    mppi = MPPI(config, _PoisonedRollout(inner, np.ones(16), device), device=device, initial_plan=plan)
    mppi.step()
    d = mppi.diagnostics()
    assert d.all_bad and d.bad_samples == 16
    np.testing.assert_allclose(mppi.plan_numpy(), ref.shift(plan), rtol=1e-6)
    np.testing.assert_allclose(mppi.command_numpy(), plan[0], rtol=1e-6)


def test_bad_plan_and_rollout_are_rejected(device):
    config = MPPIConfig(samples=8, horizon=4, nu=2)
    rollout = PointMassRollout(device=device, **PM)
    with pytest.raises(ValueError, match="initial_plan.*NaN"):
        MPPI(config, rollout, device=device, initial_plan=np.full((4, 2), np.nan))
    with pytest.raises(ValueError, match="initial_plan must have shape"):
        MPPI(config, rollout, device=device, initial_plan=np.zeros((3, 2)))
    with pytest.raises(TypeError, match="rollout"):
        MPPI(config, object(), device=device)
    with pytest.raises(ValueError, match="start holds NaN"):
        PointMassRollout(start=[0, np.nan, 0, 0], goal=[0, 0], dt=0.1, weights=[1, 1, 1, 1], device=device)


def test_reset_restores_the_start(device):
    a, mppi = _run_plans(device, True, steps=3)
    mppi.reset()
    plans = []
    for _ in range(3):
        mppi.step()
        plans.append(mppi.plan_star_numpy())
    np.testing.assert_array_equal(a, np.array(plans))


@pytest.mark.parametrize("model, size", [("point_mass", 4), ("unicycle", 3), ("integrator", 5)])
def test_analytic_plants_match_reference(rng, model, size):
    # the library's float64 plants (what a closed-loop test advances) against the reference's own
    rollouts = {"point_mass": (PointMassRollout, ref.point_mass_step, 2),
                "unicycle": (UnicycleRollout, ref.unicycle_step, 3),
                "integrator": (IntegratorRollout, ref.integrator_step, size)}
    cls, step, goal_size = rollouts[model]
    state = rng.normal(size=size)
    rollout = cls(start=state, goal=np.zeros(goal_size), dt=0.07, weights=[1.0, 1.0, 1.0, 1.0], device="cpu")
    for _ in range(5):
        command = rng.normal(size=2 if model != "integrator" else size)
        expected = step(state, command, 0.07)
        state = rollout.advance(state, command)
        np.testing.assert_allclose(state, expected, rtol=1e-14, atol=1e-14)
    batch, commands = rng.normal(size=(3, size)), rng.normal(size=(3, 2 if model != "integrator" else size))
    np.testing.assert_allclose(type(rollout).plant_step(batch, commands, 0.07), step(batch, commands, 0.07), rtol=1e-14)


@pytest.mark.parametrize("model, nu", [("point_mass", 2), ("unicycle", 2), ("integrator", 1), ("integrator", 12)])
def test_analytic_rollout_kernels_match_reference(device, rng, model, nu):
    K, T = 37, 9
    controls = rng.normal(size=(K, T, nu))
    if model == "point_mass":
        args = dict(start=[0.1, -0.2, 0.3, 0.0], goal=[1.0, 2.0], dt=0.05, weights=[1.0, 0.5, 0.1, 3.0])
        rollout, expected = PointMassRollout(device=device, **args), ref.point_mass_rollout(controls, **args)
    elif model == "unicycle":
        args = dict(start=[0.1, -0.2, 0.3], goal=[1.0, 2.0, -1.0], dt=0.1, weights=[1.0, 0.5, 0.1, 3.0])
        rollout, expected = UnicycleRollout(device=device, **args), ref.unicycle_rollout(controls, **args)
    else:
        args = dict(start=rng.normal(size=nu), goal=rng.normal(size=nu), dt=0.1, weights=[1.0, 0.0, 0.1, 3.0])
        rollout, expected = IntegratorRollout(device=device, **args), ref.integrator_rollout(controls, **args)
    step_costs = wp.zeros((K, T), dtype=float, device=device)
    terminal = wp.zeros(K, dtype=float, device=device)
    rollout.rollout(wp.array(controls.astype(np.float32), device=device), step_costs, terminal)
    np.testing.assert_allclose(step_costs.numpy(), expected[0], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(terminal.numpy(), expected[1], rtol=1e-4, atol=1e-5)
