"""MPPI on every core of a CPU: the K samples sharded over worker processes, each a Warp CPU context.

Warp runs a CPU kernel on one thread, so one process plans on one core. :class:`WorkerPlanner` splits the
samples over ``workers`` processes as :class:`~wmppi.sharded.ShardedMPPI` splits them over devices: worker ``g``
holds samples ``[first_g, first_g + K_g)`` and its own ``K_g`` randomized worlds, draws the noise the global
sample indices give, rolls its samples out and reduces their costs. The parent forms the exact global weights
(the minimum, eta, beta and weighted sum of :mod:`wmppi.sharded`, added in float64) and sends the next plan.
The plan is bit-identical for a given seed and number of workers; it equals ``ShardedMPPI``'s over as many
CPU shards up to the float32 rounding of that class's on-device sums.

Per iteration the parent sends each worker the observed state and the plan, and each worker answers with its
partial reduction, its costs and its sampled controls (``K_g x T x nu`` floats). The parent then solves beta
and forms the weighted sum in float64 from those, with no further round trip: a sleeping worker's wake-up is
what costs most on a loaded CPU. The rollouts, the bulk of the work, run in parallel.
"""

from __future__ import annotations

import multiprocessing
import time
import traceback

import numpy as np

from wmppi.config import MPPIConfig
from wmppi.mppi import MPPIDiagnostics
from wmppi.sharded import ShardedMPPI, shard_sizes
from wmppi.task import TaskConfig

__all__ = ["ProcessShardedMPPI", "WorkerPlanner", "worker_seed"]


def worker_seed(seed: int, worker: int) -> int:
    """The randomization seed of worker ``worker``'s worlds (worker 0 draws what one process would)."""
    return seed + 7919 * worker


def _serve(conn, task, config, first, size, pose, randomize_seed, cache_dir):
    """A worker's loop: build its shard, then answer the parent's requests until ``close``."""
    try:
        import warp as wp

        wp.config.log_level = wp.LOG_WARNING
        if cache_dir:
            wp.config.kernel_cache_dir = cache_dir
        from wmppi.sharded import _Shard, launch_shard
        from wmppi.sim_rollout import task_rollout
        from wmppi.simulator import WorldState

        rollout = task_rollout(task, size, horizon=config.horizon, pose=pose, device="cpu",
                               randomize_seed=randomize_seed)
        shard = _Shard(config, "cpu", first, size, rollout)
        launch_shard(config, shard)  # loads (or compiles) every module once, then records the graph
        with wp.ScopedCapture(device="cpu") as capture:
            launch_shard(config, shard)
        graph = capture.graph
        conn.send(("ready", None))
    except BaseException:  # noqa: BLE001 - reported to the parent, which raises
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        message = conn.recv()
        kind = message[0]
        try:
            if kind == "run":
                _, state, plan, iteration = message
                c0 = time.process_time()
                if state is not None:
                    rollout.sim.set_world_state(WorldState(*state))
                shard.plan.assign(plan)
                shard.iteration.assign(np.array([iteration], dtype=np.int32))
                wp.capture_launch(graph)
                reply = (shard.partial.numpy().copy(), shard.costs.numpy().copy(), shard.controls.numpy().copy(),
                         time.process_time() - c0)
            elif kind == "goal":
                rollout.objective.set_goal(message[1], message[2])
                reply = None
            elif kind == "close":
                conn.send(("ok", None))
                return
            else:
                raise ValueError(f"unknown request {kind!r}")
            conn.send(("ok", reply))
        except BaseException:  # noqa: BLE001 - reported to the parent, which raises
            conn.send(("error", traceback.format_exc()))


class _WorkerShard:
    """The parent's handle on one worker process."""

    def __init__(self, context, task, config, first, size, pose, randomize_seed, cache_dir):
        self.size = size
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_serve, daemon=True, name=f"wmppi-worker-{first}",
                                       args=(child, task, config, first, size, pose, randomize_seed, cache_dir))
        self.process.start()
        child.close()

    def send(self, *message) -> None:
        self.conn.send(message)

    def receive(self, check: bool = True):
        """The worker's reply; with ``check``, raises if it failed (else returns the failure's text)."""
        try:
            status, value = self.conn.recv()
        except EOFError:
            raise RuntimeError(f"WorkerPlanner: worker process {self.process.name} ended "
                               f"(exit code {self.process.exitcode})") from None
        if status == "error":
            failure = RuntimeError(f"WorkerPlanner: worker process {self.process.name} failed:\n{value}")
            if check:
                raise failure
            return failure
        return value


class ProcessShardedMPPI(ShardedMPPI):
    """:class:`~wmppi.sharded.ShardedMPPI` whose shards are worker processes on the CPU.

    Args:
        task: the task whose worlds and weighted-sum objective every worker builds.
        config: the options; ``samples`` is the global K.
        workers: number of worker processes (1 <= workers <= K).
        pose: the problem configuration (default: the task's).
        seed: randomization seed; worker ``g`` randomizes its worlds with :func:`worker_seed` ``(seed, g)``.
        randomize: randomize the rollout worlds as the actors' ``randomize`` sections say.
        initial_plan: ``(T, nu)`` start of the mean plan.
    """

    def __init__(self, task: TaskConfig, config: MPPIConfig, *, workers: int, pose: str | None = None,
                 seed: int = 0, randomize: bool = True, initial_plan: np.ndarray | None = None):
        if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= config.samples:
            raise ValueError(f"WorkerPlanner: workers must be an integer in [1, samples={config.samples}], "
                             f"got {workers!r}")
        if config.covariance_update:
            raise ValueError("WorkerPlanner: field 'covariance_update' is not supported with workers")
        import warp as wp

        self.config = config
        sizes = shard_sizes(config.samples, workers)
        firsts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        context = multiprocessing.get_context("spawn")  # a forked Warp runtime is not safe to use
        cache = wp.config.kernel_cache_dir
        self.shards = [_WorkerShard(context, task, config, int(f), n, pose,
                                    worker_seed(seed, g) if randomize else None, cache)
                       for g, (f, n) in enumerate(zip(firsts, sizes, strict=True))]
        self._state = None
        self.worker_seconds: list[float] = []  # each worker's CPU time [s] for the last rollout
        try:
            for s in self.shards:
                s.receive()  # ready
        except BaseException:
            self.close()
            raise
        self._start(initial_plan)

    @property
    def shard_sizes(self) -> list[int]:
        return [s.size for s in self.shards]

    def set_world_state(self, state) -> None:
        """The observed state every worker's worlds start the next rollout from."""
        self._state = (np.asarray(state.joint_q), np.asarray(state.joint_qd))

    def set_goal(self, position, yaw: float = 0.0) -> None:
        self._gather("goal", tuple(float(x) for x in position), float(yaw))

    def _broadcast_plan(self) -> None:
        self._plan32 = self.plan.astype(np.float32)

    def capture(self) -> None:
        """Nothing to do: each worker records its own graph when it starts."""

    def _gather(self, *message) -> list:
        for s in self.shards:
            s.send(*message)
        replies = [s.receive(check=False) for s in self.shards]  # every reply read: the pipes stay in step
        for reply in replies:
            if isinstance(reply, RuntimeError):
                raise reply
        return replies

    def _run_shards(self) -> np.ndarray:
        replies = self._gather("run", self._state, self._plan32, self.iteration)
        self._state = None  # the worlds keep it until a new one is observed
        self._costs = [costs.astype(np.float64) for _, costs, _, _ in replies]
        self._controls = [controls for _, _, controls, _ in replies]
        self.worker_seconds = [seconds for *_, seconds in replies]
        return np.array([partial for partial, *_ in replies], dtype=np.float64)

    # eta and the weighted sum from the costs and controls the workers sent with their partials, in float64 on
    # the host: no further round trip per bisection step (a worker's wake-up is what a loaded CPU makes slow)
    def _eta(self, min_cost: float, beta: float) -> float:
        return float(sum(np.exp(-(costs - min_cost) / beta).sum() for costs in self._costs))

    def _weighted_sums(self, min_cost: float, beta: float, inv_eta: float) -> list[np.ndarray]:
        self._weights = [np.exp(-(costs - min_cost) / beta) * inv_eta for costs in self._costs]
        return [np.einsum("k,kti->ti", w, controls, dtype=np.float64)
                for w, controls in zip(self._weights, self._controls, strict=True)]

    def weights(self) -> np.ndarray:
        return np.concatenate(self._weights)

    def close(self) -> None:
        """End the worker processes (also at garbage collection)."""
        for s in getattr(self, "shards", []):
            if s.process.is_alive():
                try:
                    s.send("close")
                    s.conn.recv()
                except (OSError, EOFError):
                    pass
            s.process.join(timeout=5)
            if s.process.is_alive():
                s.process.terminate()
        self.shards = []

    def __del__(self):
        self.close()


class WorkerPlanner:
    """A planner on ``workers`` CPU processes: :class:`~wmppi.planner.Planner`'s interface for the closed loop.

    Args:
        task: the task configuration.
        workers: number of worker processes (one per core to use).
        pose: the problem configuration (default: the task's).
        samples: K (default: the task's ``mppi.samples``).
        seed: seed of the noise and of the rollout worlds' randomization.
        randomize: randomize the rollout worlds as the actors' ``randomize`` sections say.
        mppi_overrides: further :class:`~wmppi.config.MPPIConfig` fields.
    """

    def __init__(self, task: TaskConfig, *, workers: int, pose: str | None = None, samples: int | None = None,
                 seed: int = 0, randomize: bool = True, **mppi_overrides):
        overrides = dict(mppi_overrides, seed=seed)
        if samples is not None:
            overrides["samples"] = samples
        if task.refine_config().steps > 0:
            raise ValueError(f"WorkerPlanner: {task.source}: gradient refinement (section 'refine') is not "
                             f"supported with workers")
        self.task = task
        self.config = task.mppi_config(**overrides)
        self.workers = workers
        self.mppi = ProcessShardedMPPI(task, self.config, workers=workers, pose=pose, seed=seed,
                                       randomize=randomize)

    def set_goal(self, position, yaw: float = 0.0) -> None:
        """Move the goal: position ``(x, y, z)`` [m], yaw [rad]."""
        self.mppi.set_goal(position, yaw)

    def compute_action(self, world_state) -> np.ndarray:
        """One planning iteration from the observed state; returns ``u0*`` (``(nu,)``, within the limits).

        Raises:
            ValueError: the observed state holds NaN or infinite values.
        """
        if not (np.all(np.isfinite(world_state.joint_q)) and np.all(np.isfinite(world_state.joint_qd))):
            raise ValueError("WorkerPlanner: the observed state holds NaN or infinite values")
        self.mppi.set_world_state(world_state)
        command = self.mppi.step()
        if not np.all(np.isfinite(command)):  # cannot happen by construction; never let a NaN out
            raise FloatingPointError(f"WorkerPlanner: the command is not finite: {command}")
        return command.astype(np.float32)

    def diagnostics(self) -> MPPIDiagnostics:
        """eta, beta, costs and flags of the last iteration."""
        return self.mppi.diagnostics()

    def close(self) -> None:
        """End the worker processes."""
        self.mppi.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
