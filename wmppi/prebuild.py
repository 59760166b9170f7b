"""``wmppi prebuild [TASK ...] [--arch ...]``: compile what tasks need ahead of time, into Warp's kernel cache.

Without ``--arch``, each task plans one step and steps its simulated world once on the device (Warp's default
unless ``--device``), which compiles every module they launch there; a later ``wmppi run`` on that machine
starts in seconds. With ``--arch`` (a CUDA compute capability x 10: 90 for H100 and H200, 89 for Ada, 80 for
A100), the modules are found on the CPU and then compiled with NVRTC for that architecture, in parallel
threads, from a machine without a GPU; ``--pack FILE`` writes their CUDA files (sources, metadata, cubins) as
a ``.tar.gz`` to unpack into the GPU machine's kernel cache (``wmppi prebuild --unpack FILE`` there).

A GPU whose driver is as new as Warp's CUDA toolkit may load PTX instead of cubins; modules that only a CUDA
run loads (CUDA-only code paths) are not found on the CPU. Either way the GPU compiles what it misses.
"""

from __future__ import annotations

import os
import sys
import tarfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

__all__ = ["add_parser", "compile_for_arch", "pack", "run", "task_modules", "unpack"]


def add_parser(sub) -> None:
    """The ``prebuild`` subcommand's arguments."""
    p = sub.add_parser("prebuild", help="compile the kernels tasks need ahead of time (this device, or --arch)")
    p.add_argument("tasks", nargs="*", metavar="TASK",
                   help="shipped tasks or task YAML files (default: every shipped task)")
    p.add_argument("--device", default=None, help="where the modules are found and, without --arch, compiled")
    p.add_argument("--arch", type=int, nargs="+", action="extend", default=None, metavar="SM",
                   help="CUDA compute capabilities x 10 to compile for with NVRTC (90: H100, H200)")
    p.add_argument("--samples", type=int, default=8, help="K of the planning step that finds the modules (default 8)")
    p.add_argument("--threads", type=int, default=None,
                   help="parallel NVRTC compiles with --arch (default: the CPU's cores)")
    p.add_argument("--pack", default=None, metavar="FILE", help="with --arch: write the CUDA files to FILE (.tar.gz)")
    p.add_argument("--unpack", default=None, metavar="FILE", help="unpack a --pack file into the kernel cache and stop")


def task_modules(task, *, device=None, samples: int = 8) -> list:
    """The Warp modules that one planning step and one world step of ``task`` load on ``device``
    (compiling them there where the kernel cache lacks them)."""
    import warp._src.context as warp_context

    from wmppi.planner import Planner
    from wmppi.world import SimulatedWorld

    planner = Planner(task, samples=samples, device=device)
    world = SimulatedWorld(task, device=device)
    world.apply(planner.compute_action(world.observe()))
    world.advance()
    return [m for m in warp_context.user_modules.values() if m.execs]


def compile_for_arch(modules, arch: int, *, threads: int | None = None) -> tuple[list[Path], list[str]]:
    """Compile ``modules`` with NVRTC for ``sm_<arch>`` into the kernel cache, ``threads`` at a time.

    Returns the compiled modules' cache folders and a line for each module that could not be compiled.
    """
    import warp as wp

    def one(module):
        try:
            return [Path(p).parent for p in wp.compile_aot_module(module, arch=arch)], None
        except Exception as e:  # noqa: BLE001 - a module NVRTC cannot build here is left to the GPU
            return [], f"{module.name}: {type(e).__name__}: {str(e).splitlines()[0][:120] if str(e) else ''}"

    threads = threads or os.cpu_count() or 1
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        results = list(pool.map(one, modules))
    folders = sorted({f for paths, _ in results for f in paths})
    return folders, [line for _, line in results if line]


def pack(folders, out: str | os.PathLike) -> tuple[int, int]:
    """Write the CUDA files of the cache ``folders`` (``.cu``, ``.meta``, ``.cubin``, ``.ptx``) to ``out``
    (``.tar.gz``, paths relative to the cache's parent folder). Returns (files, bytes)."""
    import warp as wp

    root = Path(wp.config.kernel_cache_dir)
    files = [p for d in folders for p in sorted(Path(d).iterdir()) if p.suffix in (".cu", ".meta", ".cubin", ".ptx")]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tarfile.open(out, "w:gz") as tar:
        for path in files:
            tar.add(path, arcname=str(path.relative_to(root.parent)))
    return len(files), out.stat().st_size


def unpack(archive: str | os.PathLike) -> int:
    """Unpack a :func:`pack` file into Warp's kernel cache; returns the number of files."""
    import warp as wp

    wp.init()  # Warp sets its kernel cache's folder when it initializes
    root = Path(wp.config.kernel_cache_dir).parent
    with tarfile.open(archive, "r:gz") as tar:
        members = tar.getmembers()
        for m in members:
            if not m.isfile() or m.name.startswith("/") or ".." in Path(m.name).parts:
                raise ValueError(f"{archive}: {m.name} is not a kernel cache file")
        tar.extractall(root, members=members, filter="data")
    return len(members)


def _fail(message: str) -> int:
    print(f"wmppi prebuild: {message}", file=sys.stderr)
    return 2


def run(args) -> int:
    """The body of ``wmppi prebuild``."""
    import warp as wp

    wp.config.log_level = wp.LOG_WARNING
    from wmppi.config import ConfigError
    from wmppi.task import TASKS_DIR, load_task

    if args.unpack is not None:
        try:
            count = unpack(args.unpack)
        except (OSError, ValueError, tarfile.TarError) as e:
            return _fail(f"--unpack: {e}")
        print(f"unpacked {count} files into {wp.config.kernel_cache_dir}", flush=True)
        return 0
    if args.samples < 2:
        return _fail(f"--samples: must be >= 2, got {args.samples}")
    if args.threads is not None and args.threads < 1:
        return _fail(f"--threads: must be >= 1, got {args.threads}")
    if args.pack is not None and not args.arch:
        return _fail("--pack needs --arch (the CUDA files it packs)")
    for arch in args.arch or []:
        if not 50 <= arch <= 200:
            return _fail(f"--arch: a CUDA compute capability x 10 such as 90, got {arch}")
    try:
        tasks = [load_task(name) for name in (args.tasks or sorted(p.stem for p in TASKS_DIR.glob("*.yaml")))]
        device = wp.get_device("cpu" if args.arch and args.device is None else args.device)
    except (ConfigError, ValueError, RuntimeError) as e:
        return _fail(str(e))
    from wmppi.compile_notice import CompileNotice

    modules = {}
    for task in tasks:
        t0 = time.perf_counter()
        with CompileNotice(f"{task.name} on {device.alias}") as notice:
            try:
                found = task_modules(task, device=device, samples=args.samples)
            except ConfigError as e:
                return _fail(str(e))
        modules.update((m.name, m) for m in found)
        state = f"compiled {notice.modules} new" if notice.started_at is not None else "all cached"
        print(f"{task.name}: {len(found)} modules on {device.alias} ({state}), {time.perf_counter() - t0:.1f} s",
              flush=True)
    folders = []
    for arch in args.arch or []:
        t0 = time.perf_counter()
        compiled, failed = compile_for_arch(list(modules.values()), arch, threads=args.threads)
        folders += compiled
        print(f"sm_{arch}: {len(modules) - len(failed)} of {len(modules)} modules compiled with NVRTC in "
              f"{time.perf_counter() - t0:.1f} s", flush=True)
        for line in failed:
            print(f"  not compiled (the GPU compiles it when first used): {line}", flush=True)
    if args.pack is not None:
        try:
            files, size = pack(folders, args.pack)
        except OSError as e:
            return _fail(f"--pack: cannot write {args.pack}: {e}")
        print(f"wrote {files} files, {size / 2**20:.1f} MiB, to {args.pack}", flush=True)
    print(f"kernel cache: {wp.config.kernel_cache_dir}", flush=True)
    return 0
