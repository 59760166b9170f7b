"""Analytic rollouts (point mass, unicycle): MPPI without a simulator, for tests and examples."""

from __future__ import annotations

import numpy as np
import warp as wp

from wmppi.kernels import analytic

__all__ = ["PointMassRollout", "UnicycleRollout", "IntegratorRollout", "point_mass_step", "unicycle_step",
           "integrator_step"]


def point_mass_step(state, control, dt: float) -> np.ndarray:
    """One semi-implicit Euler step of the planar double integrator ``(px, py, vx, vy)`` [m, m/s] under the
    acceleration ``control`` [m/s^2] over ``dt`` [s] (float64; leading batch dimensions allowed)."""
    state = np.asarray(state, dtype=np.float64)
    velocity = state[..., 2:4] + np.asarray(control, dtype=np.float64) * dt
    return np.concatenate([state[..., 0:2] + velocity * dt, velocity], axis=-1)


def unicycle_step(state, control, dt: float) -> np.ndarray:
    """One explicit Euler step of the unicycle ``(x, y, theta)`` [m, m, rad] under ``(v, omega)`` [m/s, rad/s]
    over ``dt`` [s] (float64; leading batch dimensions allowed)."""
    state = np.asarray(state, dtype=np.float64)
    control = np.asarray(control, dtype=np.float64)
    speed, turn, theta = control[..., 0], control[..., 1], state[..., 2]
    return np.stack([state[..., 0] + speed * np.cos(theta) * dt, state[..., 1] + speed * np.sin(theta) * dt,
                     theta + turn * dt], axis=-1)


def integrator_step(state, control, dt: float) -> np.ndarray:
    """One step ``x + u dt`` of the single integrator [m] under the velocity ``control`` [m/s] over ``dt`` [s]."""
    return np.asarray(state, dtype=np.float64) + np.asarray(control, dtype=np.float64) * dt


class _AnalyticRollout:
    kernel = None
    state_size = 0
    goal_size = 0
    plant_step = None

    def __init__(self, *, start, goal, dt: float, weights, device=None):
        self.device = wp.get_device(device)
        self.dt = float(dt)
        if not self.dt > 0.0:
            raise ValueError(f"{type(self).__name__}: dt must be > 0 [s], got {dt}")
        weights = self._vector(weights, 4, "weights")
        with wp.ScopedDevice(self.device):
            self.start = wp.array(self._vector(start, self.state_size, "start"))
            self.goal = wp.array(self._vector(goal, self.goal_size, "goal"))
            self.cost_weights = wp.array(weights)

    def _vector(self, value, size, name) -> np.ndarray:
        value = np.asarray(value, dtype=np.float64).reshape(-1)
        if value.shape != (size,):
            raise ValueError(f"{type(self).__name__}: {name} must have {size} entries, got {value.shape[0]}")
        if not np.all(np.isfinite(value)):
            raise ValueError(f"{type(self).__name__}: {name} holds NaN or infinite values: {value}")
        return value.astype(np.float32)

    def set_state(self, state) -> None:
        """Set the start state of the next rollouts (copied into the same device array)."""
        self.start.assign(self._vector(state, self.state_size, "state"))

    def rollout(self, controls, step_costs, terminal_costs) -> None:
        wp.launch(self.kernel, dim=controls.shape[0],
                  inputs=[controls, self.start, self.goal, self.cost_weights, self.dt],
                  outputs=[step_costs, terminal_costs], device=self.device)

    def advance(self, state, command) -> np.ndarray:
        """The plant: the true next state after one control period under ``command`` (float64)."""
        return type(self).plant_step(np.asarray(state, dtype=np.float64), np.asarray(command, dtype=np.float64),
                                     self.dt)


class PointMassRollout(_AnalyticRollout):
    """Planar double integrator: state ``(px, py, vx, vy)`` [m, m/s], control ``(ax, ay)`` [m/s^2].

    Args:
        start: the start state.
        goal: the goal position ``(x, y)`` [m].
        dt: the control period [s].
        weights: ``(position, velocity, control, terminal)`` cost weights.
        device: the Warp device.
    """

    state_size = 4
    goal_size = 2
    plant_step = staticmethod(point_mass_step)
    states = None

    def rollout(self, controls, step_costs, terminal_costs) -> None:
        """Two kernels over ``(K, T)``: the states in closed form, then the costs (exact tape gradients).

        The ``(K, T)`` state buffer is allocated on the first call (MPPI's capture runs one eager iteration
        first) and reused while the sizes stay the same.
        """
        shape = (controls.shape[0], controls.shape[1])
        if self.states is None or self.states.shape != shape:
            self.states = wp.zeros(shape, dtype=wp.vec4, device=self.device, requires_grad=controls.requires_grad)
        wp.launch(analytic.point_mass_states, dim=shape, inputs=[controls, self.start, self.dt], outputs=[self.states],
                  device=self.device)
        wp.launch(analytic.point_mass_costs, dim=shape,
                  inputs=[controls, self.states, self.goal, self.cost_weights],
                  outputs=[step_costs, terminal_costs], device=self.device)


class UnicycleRollout(_AnalyticRollout):
    """Unicycle: state ``(x, y, theta)`` [m, m, rad], control ``(v, omega)`` [m/s, rad/s].

    Args:
        start: the start state.
        goal: the goal pose ``(x, y, theta)`` [m, m, rad].
        dt: the control period [s].
        weights: ``(position, yaw, control, terminal)`` cost weights.
        device: the Warp device.
    """

    kernel = analytic.rollout_unicycle
    state_size = 3
    goal_size = 3
    plant_step = staticmethod(unicycle_step)


class IntegratorRollout(_AnalyticRollout):
    """Single integrator in any number of dimensions: state ``x`` [m], control ``u = dx/dt`` [m/s].

    Args:
        start: the start state, one entry per control dimension.
        goal: the goal state, as ``start``.
        dt: the control period [s].
        weights: ``(position, unused, control, terminal)`` cost weights.
        device: the Warp device.
    """

    kernel = analytic.rollout_integrator
    plant_step = staticmethod(integrator_step)

    def __init__(self, *, start, goal, dt: float, weights, device=None):
        self.state_size = self.goal_size = len(np.asarray(start).reshape(-1))
        super().__init__(start=start, goal=goal, dt=dt, weights=weights, device=device)
