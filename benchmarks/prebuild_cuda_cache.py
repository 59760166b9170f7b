"""Build Warp's CUDA kernel cache for tasks on a machine without a GPU, to carry to one that has it.

    python benchmarks/prebuild_cuda_cache.py [--tasks pick push_box] [--arch 90] [--out .gpu/cache/warpcache.tgz]

A GPU machine that starts with an empty kernel cache compiles every module the planner touches before its first
figure (more than 300 s for pick on an H200). Warp can compile CUDA modules with NVRTC where no
driver is loaded. This script plans one step of each task on the CPU and steps its simulated world once (which
loads the modules they use), then compiles each loaded module ahead of time for ``--arch`` (90: H100 and H200)
into Warp's kernel cache, and packs those modules' CUDA artifacts (sources, metadata and cubins, not the CPU
objects) into ``--out``.
On the GPU machine, unpack the archive into a folder and point ``WARP_CACHE_PATH`` at it before the first run.

What it cannot know: modules that only a GPU run loads (CUDA-only code paths) are not in the pack, and a
machine whose driver is as new as Warp's CUDA toolkit compiles PTX instead of cubins and ignores these. Either
way the GPU compiles what it misses, as it would without the pack.
"""

from __future__ import annotations

import argparse
import tarfile
import time
from pathlib import Path


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["pick", "push_box"])
    parser.add_argument("--arch", type=int, default=90, help="CUDA compute capability x 10 (90: H100, H200)")
    parser.add_argument("--samples", type=int, default=8, help="K of the CPU planning step that loads the modules")
    parser.add_argument("--out", default=".gpu/cache/warpcache.tgz")
    args = parser.parse_args()

    import warp as wp
    import warp._src.context as warp_context

    from wmppi.planner import Planner
    from wmppi.task import load_task
    from wmppi.world import SimulatedWorld

    wp.config.log_level = wp.LOG_WARNING
    wp.init()
    for name in args.tasks:
        task = load_task(name)
        planner = Planner(task, samples=args.samples, device="cpu")
        world = SimulatedWorld(task, device="cpu")
        world.apply(planner.compute_action(world.observe()))
        world.advance()  # the world's step too (Newton's order where the rollouts run the Jacobi mode)
    modules = [m for m in warp_context.user_modules.values() if m.execs]
    t0 = time.perf_counter()
    failed, folders = [], set()
    for module in modules:
        try:
            folders.update(Path(p).parent for p in wp.compile_aot_module(module, arch=args.arch))
        except Exception as e:  # a module NVRTC cannot build here is left to the GPU
            failed.append(f"{module.name}: {type(e).__name__}: {str(e).splitlines()[0][:120]}")
    seconds = time.perf_counter() - t0
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    root = Path(wp.config.kernel_cache_dir)  # the cache's version folder (1.19.0), kept in the pack
    # each compiled module's folder: its .cu source, .meta and .sm<arch>.cubin
    files = [p for d in sorted(folders) for p in sorted(d.iterdir()) if p.suffix in (".cu", ".meta", ".cubin", ".ptx")]
    with tarfile.open(out, "w:gz") as tar:
        for path in files:
            tar.add(path, arcname=str(path.relative_to(root.parent)))
    print(f"{len(modules) - len(failed)} of {len(modules)} modules compiled for sm_{args.arch} in {seconds:.1f} s; "
          f"{len(files)} files, {out.stat().st_size / 2**20:.1f} MiB in {out}")
    for line in failed:
        print("not compiled:", line)


if __name__ == "__main__":
    main()
