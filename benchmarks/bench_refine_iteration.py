"""One planning iteration with and without gradient refinement, on one device, with what refinement did.

    python benchmarks/bench_refine_iteration.py [--device cuda] [--samples 300] [--steps 2]

Runs 20 closed-loop steps of push_box with the refined planner (captured graph, refinement included) and
prints the refinement's costs and accepted steps, then the time per iteration of both planners.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--device", default=None)
    p.add_argument("--samples", type=int, default=300)
    p.add_argument("--steps", type=int, default=2)
    args = p.parse_args(argv)
    wp.config.log_level = wp.LOG_WARNING
    from wmppi.planner import Planner
    from wmppi.task import load_task
    from wmppi.world import SimulatedWorld

    task = load_task("push_box")
    device = wp.get_device(args.device)
    refined = Planner(task, samples=args.samples, device=device, refine={"steps": args.steps})
    world = SimulatedWorld(task, device=device)
    improved = accepted = 0
    for _ in range(20):
        u = refined.compute_action(world.observe())
        assert np.all(np.isfinite(u))
        d = refined.refine_diagnostics()
        improved += d.cost_after < d.cost_before
        accepted += d.accepted_steps
        world.apply(u)
        world.advance()
    print(f"device {device.alias} ({device.name}), push_box K={args.samples}, refine steps {args.steps}: "
          f"cost lowered in {improved}/20 iterations, {accepted} accepted steps; last {d}")
    plain = Planner(task, samples=args.samples, device=device)
    state = world.observe()
    for name, planner in (("plain", plain), ("refined", refined)):
        planner.compute_action(state)
        t0 = time.perf_counter()
        for _ in range(20):
            planner.compute_action(state)
        print(f"{name}: {1e3 * (time.perf_counter() - t0) / 20:.2f} ms per iteration")


if __name__ == "__main__":
    main()
