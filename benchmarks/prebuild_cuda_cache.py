"""Build Warp's CUDA kernel cache for tasks on a machine without a GPU, to carry to one that has it.

    python benchmarks/prebuild_cuda_cache.py [--tasks pick push_box] [--arch 90] [--out warpcache.tgz]

A thin wrapper of ``wmppi prebuild TASK ... --arch ARCH --pack OUT`` (see :mod:`wmppi.prebuild`): the modules
one CPU planning step and world step of each task load, compiled with NVRTC for ``--arch`` in parallel threads,
their CUDA files packed into ``--out``; on the GPU machine ``wmppi prebuild --unpack OUT`` puts them in its kernel
cache.
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["pick", "push_box"])
    parser.add_argument("--arch", type=int, default=90, help="CUDA compute capability x 10 (90: H100, H200)")
    parser.add_argument("--samples", type=int, default=8, help="K of the CPU planning step that loads the modules")
    parser.add_argument("--threads", type=int, default=None, help="parallel NVRTC compiles (default: the cores)")
    parser.add_argument("--out", default="warpcache.tgz")
    args = parser.parse_args(argv)
    from wmppi.cli import main as wmppi

    extra = [] if args.threads is None else ["--threads", str(args.threads)]
    return wmppi(["prebuild", *args.tasks, "--arch", str(args.arch), "--samples", str(args.samples),
                  "--pack", args.out, *extra])


if __name__ == "__main__":
    sys.exit(main())
