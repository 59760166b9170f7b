"""Rollout traces for viewers: N chosen rollouts' paths, the lowest-cost one and the weighted plan, read back
asynchronously (device work and a copy to pinned host memory enqueued after the iteration, read after the
command's synchronisation)."""

from __future__ import annotations

import dataclasses

import numpy as np
import warp as wp

from wmppi.kernels import traces as trace_kernels
from wmppi.kernels import weighting

__all__ = ["RolloutTraces", "TraceFrame", "default_trace_bodies"]


def default_trace_bodies(task) -> tuple[str, ...]:
    """The task's main object (``success.actor``) and the robot's body that reaches for it: the ``actor`` of the
    first objective term that measures from a robot body to the object (``robot/panda_grasp`` for a gripper),
    else the robot's base."""
    robot = task.robot.name
    tool = robot
    for term in task.objective:
        actor = term.actor or ""
        if term.target == task.success.actor and (actor == robot or actor.startswith(robot + "/")):
            tool = actor
            break
    return (task.success.actor, tool)


@dataclasses.dataclass(frozen=True)
class TraceFrame:
    """What the K rollouts of one planning iteration tried, as host copies.

    Attributes:
        bodies: the B traced bodies.
        samples: ``(N,)`` indices of the chosen rollouts among the K.
        paths: ``(B, N, T, 3)`` positions of each body after each step of each chosen rollout [m].
        costs: ``(N,)`` their discounted costs (inf for a bad sample).
        best: ``(B, T, 3)`` the lowest-cost rollout's paths [m] (zeros if every sample was bad).
        best_index: that rollout's index among the K (-1 if none).
        plan: ``(B, T, 3)`` the weighted mean path ``sum_k w_k p_k(t)`` of all K rollouts [m]: what the applied
            plan's weights average to.
        min_cost: the lowest cost; eta, beta: the weights' normaliser and temperature.
    """

    bodies: tuple[str, ...]
    samples: np.ndarray
    paths: np.ndarray
    costs: np.ndarray
    best: np.ndarray
    best_index: int
    plan: np.ndarray
    min_cost: float
    eta: float
    beta: float


class RolloutTraces:
    """Keeps N of the K rollouts' traces for a viewer, without synchronising the planning iteration.

    :meth:`enqueue` launches a gather and copies the results to pinned host memory on the planner's stream (no
    allocation); :meth:`read` returns them once the stream has been synchronised (the planner's command copy
    does that). On the CPU the gathered arrays are read directly.

    Args:
        mppi: the :class:`~wmppi.mppi.MPPI` whose ``costs``, ``weights``, ``stats`` and ``counts`` are read.
        traces: ``(B, K, T)`` device positions written by the rollout (``SimulatorRollout.traces``).
        bodies: the B bodies' names.
        count: N, how many rollouts to keep (at most K): evenly spaced sample indices.
    """

    def __init__(self, mppi, traces: wp.array3d, bodies, *, count: int):
        B, K, T = traces.shape
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise ValueError(f"RolloutTraces: count must be an integer >= 1, got {count!r}")
        n = min(count, K)
        self.bodies = tuple(bodies)
        self.mppi = mppi
        self.traces = traces
        self.samples = np.unique(np.linspace(0, K - 1, n).round().astype(np.int32))
        d = traces.device
        self._samples = wp.array(self.samples, dtype=int, device=d)
        n = len(self.samples)
        self._paths = wp.zeros((B, n, T), dtype=wp.vec3, device=d)
        self._costs = wp.zeros(n, dtype=float, device=d)
        self._best = wp.zeros((B, T), dtype=wp.vec3, device=d)
        self._plan = wp.zeros((B, T), dtype=wp.vec3, device=d)
        device_side = (self._paths, self._costs, self._best, self._plan, mppi.stats, mppi.counts)
        if d.is_cuda:
            self._host = tuple(wp.empty(a.shape, dtype=a.dtype, device="cpu", pinned=True) for a in device_side)
        else:
            self._host = device_side
        self._device_side = device_side
        self._pending = False

    def enqueue(self) -> None:
        """Gather the chosen rollouts of the last iteration and start their copy to the host (no sync)."""
        B, n, T = self._paths.shape
        d = self.traces.device
        wp.launch(trace_kernels.gather_traces, dim=(B, n, T),
                  inputs=[self.traces, self._samples, self.mppi.costs, self._paths, self._costs], device=d)
        wp.launch(trace_kernels.best_and_weighted_paths, dim=(B, T),
                  inputs=[self.traces, self.mppi.weights, self.mppi.counts, weighting.COUNT_BEST, self._best,
                          self._plan], device=d)
        if d.is_cuda:
            for dst, src in zip(self._host, self._device_side):
                wp.copy(dst, src)
        self._pending = True

    def clear(self) -> None:
        """Forget the last enqueued traces (a new episode starts): :meth:`read` gives None until the next enqueue."""
        self._pending = False

    def read(self) -> TraceFrame | None:
        """The last enqueued traces (None before the first). Call after the stream's synchronisation."""
        if not self._pending:
            return None
        paths, costs, best, plan, stats, counts = (a.numpy().copy() for a in self._host)
        return TraceFrame(bodies=self.bodies, samples=self.samples.copy(), paths=paths, costs=costs, best=best,
                          best_index=int(counts[weighting.COUNT_BEST]), plan=plan,
                          min_cost=float(stats[weighting.STAT_MIN_COST]), eta=float(stats[weighting.STAT_ETA]),
                          beta=float(stats[weighting.STAT_BETA]))
