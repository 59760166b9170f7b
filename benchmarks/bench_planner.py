"""Planner benchmark: the rollout alone against the whole planning iteration, per task, solver and K.

    python benchmarks/bench_planner.py [--device cuda] [--tasks push_box ...] [--solvers xpbd ...]
                                       [--samples 256 1024 4096 16384]
                                       [--variants default "iter2:solver_options.iterations=2,collide=step"]

For each case, in one process on one device: the rollout alone (reset, T steps with their substeps, costs)
replayed from its own captured graph, and the whole iteration (sampling, rollout, weights and beta, update,
shift) replayed from the planner's graph, each timed over back-to-back replays with one synchronisation;
their ratio; iterations per second; and the device memory the planner holds (Warp's memory pool on a GPU).
Prints a Markdown table. A variant is ``NAME:FIELD=VALUE,...`` of ``simulation`` fields (``collide``,
``substeps``, ``contacts_per_world``, ``solver_options.KEY``; where a task sets ``rollout_substeps`` or
``rollout_iterations`` those set the rollouts, and ``substeps`` and ``solver_options.iterations`` only the world,
which this script does not time), ``mppi.KEY`` options (``mppi.horizon=6``) and
the library's switches (``concurrent_mimics=true``: FusedXPBD's mimic solve on a parallel graph branch;
``concurrent_collision=true``: the collision beside the integration; ``summed_jacobi=false``: the Jacobi mode's
contact and joint deltas applied in turn; ``folded_jacobi=true``: each summed application folded into the
next iteration's launch; ``listed_mimics=false``: Newton's mimic launch, a thread a joint; ``lean_solves=false``:
the joint and listed mimic solves as Newton compiles them, not their lean builds), values in YAML, on top of each
task's file (``block_dim=64`` is a ``simulation`` field: threads per block of FusedXPBD's iteration launches,
``null`` for the solver's default);
``default`` is the task as it is. One what-if times a cost, not a setting: ``extra_application=true`` launches
the Jacobi mode's application twice per solver iteration (the second applies the zero deltas the first left,
which moves nothing beyond float rounding and the snapping of velocities below 1e-4), so the difference from
``default`` is what one application node adds to the critical path, and so what folding the application into
the next iteration's solves could save at most. ``no_mimics=true`` (wrong physics, timing only) leaves the mimic
solve out, which bounds what any change to the mimic launch could save. ``fast_math=true`` compiles the lean
joint and mimic solves with fast math (their arithmetic to float rounding); ``serial_mimics=true`` runs the
Jacobi mode's mimic solve after the joint solve on its branch.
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


# switches of the library's classes a variant may set (``concurrent_mimics=true``), held while its planner is
# built and its graphs captured (they are read at capture; the replays need them no more)
SWITCHES = {"concurrent_mimics": ("wmppi.fused_xpbd", "FusedXPBD"),
            "summed_jacobi": ("wmppi.fused_xpbd", "FusedXPBD"),
            "folded_jacobi": ("wmppi.fused_xpbd", "FusedXPBD"),
            "world_blocks": ("wmppi.fused_xpbd", "FusedXPBD"),
            "listed_mimics": ("wmppi.fused_xpbd", "FusedXPBD"),
            "lean_solves": ("wmppi.fused_xpbd", "FusedXPBD"),
            "concurrent_collision": ("wmppi.simulator", "Simulator")}


@contextlib.contextmanager
def extra_application():
    """The what-if ``extra_application=true``: each Jacobi application followed by a second one (of zeros)."""
    from wmppi.fused_xpbd import FusedXPBD

    once = FusedXPBD._apply_jacobi_and_clear

    def twice(self, state_out, dt, inv_weight):
        once(self, state_out, dt, inv_weight)
        return once(self, state_out, dt, inv_weight)

    FusedXPBD._apply_jacobi_and_clear = twice
    try:
        yield
    finally:
        FusedXPBD._apply_jacobi_and_clear = once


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


WHAT_IFS = {"extra_application": extra_application, "no_mimics": no_mimics, "fast_math": fast_math,
            "serial_mimics": serial_mimics}


def check_switches(fields, variant, task=None):
    """Exit naming ``variant`` where a switch or what-if has a bad value, or (given ``task``) where a what-if
    would not reach the task's solver."""
    where = f"bench_planner: --variants {variant}" if variant else "bench_planner: --variants"
    for key, value in fields.items():
        if (key in SWITCHES or key in WHAT_IFS) and not isinstance(value, bool):
            raise SystemExit(f"{where}: {key}={value!r}: write true or false")
        elif key in ("extra_application", "folded_jacobi", "world_blocks") and value and task is not None \
                and not task.simulation.jacobi_xpbd:
            raise SystemExit(f"{where}: {key} needs a task with "
                             f"simulation.jacobi_xpbd true ({task.name} steps in Newton's order)")
        elif key == "no_mimics" and value and (fields.get("folded_jacobi") or fields.get("world_blocks")):
            raise SystemExit(f"{where}: no_mimics leaves out the separate mimic launch, which folded_jacobi and "
                             f"world_blocks do not make (their kernels solve the mimics)")


@contextlib.contextmanager
def switches(fields):
    """Sets the ``SWITCHES`` a variant names on their classes and enters its ``WHAT_IFS``; restores both on
    exit."""
    import importlib

    check_switches(fields, None)
    saved = []
    try:
        with contextlib.ExitStack() as what_ifs:
            for key, value in fields.items():
                if key in WHAT_IFS:
                    if value:
                        what_ifs.enter_context(WHAT_IFS[key]())
                    continue
                if key not in SWITCHES:
                    continue
                module, name = SWITCHES[key]
                cls = getattr(importlib.import_module(module), name)
                saved.append((cls, key, getattr(cls, key)))
                setattr(cls, key, value)
            yield
    finally:
        for cls, key, value in reversed(saved):
            setattr(cls, key, value)


def with_simulation(task, fields, variant="default"):
    """The task with its ``simulation`` section's fields replaced (``solver_options.KEY`` sets one option)."""
    from wmppi.config import ConfigError
    from wmppi.task import SimulationConfig

    known = {f.name for f in dataclasses.fields(SimulationConfig)}
    mppi = {key.split(".", 1)[1]: value for key, value in fields.items() if key.startswith("mppi.")}
    fields = {key: value for key, value in fields.items()
              if not key.startswith("mppi.") and key not in SWITCHES and key not in WHAT_IFS}
    for key in fields:
        if not key.startswith("solver_options.") and key not in known:
            raise SystemExit(f"bench_planner: --variants {variant}: unknown field {key!r} (known: "
                             f"{', '.join(sorted(known))}, solver_options.KEY, mppi.KEY, {', '.join(SWITCHES)}, "
                             f"{', '.join(WHAT_IFS)})")
    sim = task.simulation
    options = dict(sim.solver_options)
    plain = {}
    for key, value in fields.items():
        if key.startswith("solver_options."):
            options[key.split(".", 1)[1]] = value
        else:
            plain[key] = value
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
                print(f"| {task_name} | {solver} | {variant} | {K} | {planner.config.horizon} | {rollout:.3f} | {iteration:.3f} | "
                      f"{iteration / rollout:.3f} | {1e3 / iteration:.0f} | {held:.0f} |", flush=True)
                planner = cap = None  # free the worlds before the next K
                gc.collect()


if __name__ == "__main__":
    main()
