"""Planner benchmark: the rollout alone against the whole planning iteration, per task, solver and K.

    python benchmarks/bench_planner.py [--device cuda] [--tasks push_box ...] [--solvers xpbd ...]
                                       [--samples 256 1024 4096 16384]
                                       [--variants default "iter2:solver_options.iterations=2,collide=step"]

For each case, in one process on one device: the rollout alone (reset, T steps with their substeps, costs)
replayed from its own captured graph, and the whole iteration (sampling, rollout, weights and beta, update,
shift) replayed from the planner's graph, each timed over back-to-back replays with one synchronisation;
their ratio; iterations per second; and the device memory the planner holds (Warp's memory pool on a GPU).
Prints a Markdown table. A variant is ``NAME:FIELD=VALUE,...`` of ``simulation`` fields (``collide``,
``substeps``, ``contacts_per_world``, ``concurrent_collision``, ``solver_options.KEY``, and ``xpbd.KEY`` for the
XPBD options: ``xpbd.jacobi``, ``xpbd.block_dim``, ``xpbd.lean_solves``, ``xpbd.listed_mimics``, ...; where a task
sets ``rollout_substeps`` or ``xpbd.rollout_iterations`` those set the rollouts, and ``substeps`` and
``solver_options.iterations`` only the world, which this script does not time) and ``mppi.KEY`` options
(``mppi.horizon=6``), values in YAML, on top of each task's file; ``default`` is the task as it is.
What-ifs time a cost, not a setting: ``no_mimics=true`` (wrong physics, timing only) leaves the mimic solve out,
which bounds what any change to the mimic launch could save; ``fast_math=true`` compiles the lean joint and mimic
solves with fast math (their arithmetic to float rounding); ``serial_mimics=true`` runs the Jacobi mode's mimic
solve after the joint solve on its branch.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import gc
import os
import platform
import time

import warp as wp


def replay_ms(device, graph, replays):
    wp.capture_launch(graph)
    wp.synchronize_device(device)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(replays):
            wp.capture_launch(graph)
        wp.synchronize_device(device)
        best = min(best, (time.perf_counter() - t0) / replays)
    return 1e3 * best


def parse_fields(body, where, noun="FIELD"):
    """``FIELD=VALUE,...`` -> {field: value}, the values read as YAML (``0.8``, ``true``); a bad item exits,
    naming ``where``."""
    import yaml

    fields = {}
    for item in filter(None, body.split(",")):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise SystemExit(f"{where}: {item!r} is not {noun}=VALUE")
        fields[key.strip()] = yaml.safe_load(value)
    return fields


def parse_variant(text):
    """``NAME:FIELD=VALUE,...`` -> (name, {field: value}); ``default`` -> ("default", {})."""
    name, colon, body = text.partition(":")
    if not colon and name != "default":
        raise SystemExit(f"bench_planner: --variants {text!r}: write NAME:FIELD=VALUE,... (or default)")
    return name, parse_fields(body, f"bench_planner: --variants {text!r}")


@contextlib.contextmanager
def no_mimics():
    """The what-if ``no_mimics=true`` (timing only, wrong physics): the mimic solve is not launched, which bounds
    what any change to its launch could save."""
    from wmppi.fused_xpbd import FusedXPBD

    solve = FusedXPBD._solve_mimics
    FusedXPBD._solve_mimics = lambda self, body_q, deltas, dt, stream: None
    try:
        yield
    finally:
        FusedXPBD._solve_mimics = solve


@contextlib.contextmanager
def fast_math():
    """The what-if ``fast_math=true`` (timing; the arithmetic is Newton's to float rounding): the lean solves
    (``wmppi.kernels.xpbd_lean``) compiled with fast math (approximate division, square root and
    transcendentals), which shortens their machine code further (sm_90: the joint solve's 63 KiB to 50 KiB)."""
    import warp as wp

    from wmppi.kernels import xpbd_lean

    saved = wp.get_module_options(module=xpbd_lean).get("fast_math", False)
    wp.set_module_options({"fast_math": True}, module=xpbd_lean)
    try:
        yield
    finally:
        wp.set_module_options({"fast_math": saved}, module=xpbd_lean)


@contextlib.contextmanager
def serial_mimics():
    """The what-if ``serial_mimics=true``: in the Jacobi mode the mimic solve follows the joint solve on its stream
    (two graph branches an iteration instead of three; the same deltas, as each solve writes its own)."""
    from wmppi.fused_xpbd import FusedXPBD

    init = FusedXPBD.__init__

    def joined(self, *args, **kwargs):
        init(self, *args, **kwargs)
        joints, mimics = self._jacobi_streams
        if joints is not None and mimics is not None:
            self._jacobi_streams = (joints, joints)

    FusedXPBD.__init__ = joined
    try:
        yield
    finally:
        FusedXPBD.__init__ = init


WHAT_IFS = {"no_mimics": no_mimics, "fast_math": fast_math, "serial_mimics": serial_mimics}


def check_switches(fields, variant, task=None):
    """Exit naming ``variant`` where a what-if has a bad value, or (given ``task``) where ``serial_mimics`` would
    not reach the task's solver."""
    where = f"bench_planner: --variants {variant}" if variant else "bench_planner: --variants"
    xpbd = task.simulation.xpbd_config() if task is not None else None
    for key, value in fields.items():
        if key in WHAT_IFS and not isinstance(value, bool):
            raise SystemExit(f"{where}: {key}={value!r}: write true or false")
        if key == "serial_mimics" and value and task is not None and not (xpbd and xpbd.jacobi):
            raise SystemExit(f"{where}: serial_mimics needs a task with simulation.xpbd.jacobi true ({task.name} "
                             f"steps in Newton's order)")


@contextlib.contextmanager
def switches(fields):
    """Enters the ``WHAT_IFS`` a variant names; leaves them on exit."""
    check_switches(fields, None)
    with contextlib.ExitStack() as what_ifs:
        for key, value in fields.items():
            if key in WHAT_IFS and value:
                what_ifs.enter_context(WHAT_IFS[key]())
        yield


def with_simulation(task, fields, variant="default"):
    """The task with its ``simulation`` section's fields replaced (``solver_options.KEY`` sets one option,
    ``xpbd.KEY`` one XPBD option)."""
    from wmppi.config import ConfigError
    from wmppi.simulation_config import SimulationConfig, XPBDConfig

    known = {f.name for f in dataclasses.fields(SimulationConfig)} - {"xpbd"}
    xpbd_known = {f.name for f in dataclasses.fields(XPBDConfig)}
    mppi = {key.split(".", 1)[1]: value for key, value in fields.items() if key.startswith("mppi.")}
    fields = {key: value for key, value in fields.items() if not key.startswith("mppi.") and key not in WHAT_IFS}
    options, xpbd, plain = dict(task.simulation.solver_options), {}, {}
    for key, value in fields.items():
        group, dot, name = key.partition(".")
        if group == "solver_options" and dot:
            options[name] = value
        elif group == "xpbd" and name in xpbd_known:
            xpbd[name] = value
        elif key in known:
            plain[key] = value
        else:
            moved = {**SimulationConfig.MOVED_FIELDS, "lean_solves": "xpbd.lean_solves",
                     "listed_mimics": "xpbd.listed_mimics"}.get(key)
            raise SystemExit(f"bench_planner: --variants {variant}: " + (
                f"{key!r} moved to {moved!r}" if moved else
                f"unknown field {key!r} (known: {', '.join(sorted(known))}, solver_options.KEY, "
                f"{', '.join('xpbd.' + k for k in sorted(xpbd_known))}, mppi.KEY, {', '.join(WHAT_IFS)})"))
    sim = task.simulation
    if xpbd:
        plain["xpbd"] = dataclasses.replace(sim.xpbd or XPBDConfig(), **xpbd)
    sim = dataclasses.replace(sim, solver_options=options, **plain)
    try:
        sim.validate(f"--variants {variant}", "simulation")
    except ConfigError as e:
        raise SystemExit(f"bench_planner: {e}") from None
    task = dataclasses.replace(task, simulation=sim, mppi={**task.mppi, **mppi})
    try:
        task.mppi_config()
    except ConfigError as e:
        raise SystemExit(f"bench_planner: --variants {variant}: {e}") from None
    return task


def memory_mb(device):
    try:
        if device.is_cuda and wp.is_mempool_enabled(device):
            return wp.get_mempool_used_mem_current(device) / 2**20
    except AttributeError:  # an older Warp without the pool query
        pass
    return float("nan")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--tasks", nargs="+", default=["push_box"])
    p.add_argument("--solvers", nargs="+", default=None, help="default: each task's own solver")
    p.add_argument("--samples", type=int, nargs="+", default=[256, 1024, 4096, 16384])
    p.add_argument("--replays", type=int, default=20)
    p.add_argument("--variants", nargs="+", default=["default"], help="NAME:FIELD=VALUE,... (see above)")
    p.add_argument("--module-loads", action="store_true",
                   help="print Warp's line for each module load: its time, and whether it was cached or compiled")
    args = p.parse_args(argv)
    wp.config.log_level = wp.LOG_INFO if args.module_loads else wp.LOG_WARNING
    from wmppi.planner import Planner
    from wmppi.task import load_task

    device = wp.get_device(args.device)
    name = device.name if device.is_cuda else f"CPU {platform.machine()}, {os.cpu_count()} cores"
    print(f"device {device.alias} ({name}), warp {wp.__version__}\n")
    variants = [parse_variant(v) for v in args.variants]
    for name, fields in variants:  # every variant checked before the first is timed
        for task_name in args.tasks:
            task = with_simulation(load_task(task_name), fields, name)
            check_switches(fields, name, task)
    print("| task | solver | variant | K | T | rollout alone [ms] | iteration [ms] | ratio | iterations/s | "
          "memory [MiB] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for task_name in args.tasks:
        base = load_task(task_name)
        for solver in args.solvers or [base.simulation.solver]:
            task = base
            if solver != base.simulation.solver:
                options = {"xpbd": {"iterations": 4}, "semi_implicit": {"joint_attach_ke": 1.0e4,
                                                                        "joint_attach_kd": 1.0e3}}.get(solver, {})
                task = dataclasses.replace(base, simulation=base.simulation.with_solver(solver, options))
            for (variant, fields), K in ((v, K) for v in variants for K in args.samples):
                before = memory_mb(device)
                with switches(fields):
                    planner = Planner(with_simulation(task, fields, variant), samples=K, device=device)
                    held = memory_mb(device) - before
                    m = planner.mppi
                    with wp.ScopedCapture(device=device) as cap:
                        planner.rollout.rollout(m.controls, m.step_costs, m.terminal_costs)
                rollout = replay_ms(device, cap.graph, args.replays)
                iteration = replay_ms(device, m._graph, args.replays)
                print(f"| {task_name} | {solver} | {variant} | {K} | {planner.config.horizon} | {rollout:.3f} | "
                      f"{iteration:.3f} | "
                      f"{iteration / rollout:.3f} | {1e3 / iteration:.0f} | {held:.0f} |", flush=True)
                planner = cap = None  # free the worlds before the next K
                gc.collect()


if __name__ == "__main__":
    main()
