"""Registers and stack frame of each CUDA kernel in a Warp kernel cache, read from its cubins on any machine.

    python benchmarks/kernel_resources.py [--match world_block solve_body] [CACHE ...]

``CACHE`` is a Warp kernel cache folder or a packed one (``.gpu/cache/warpcache.tgz``, the default). For each
``.sm<arch>.cubin`` it reads the attributes ptxas wrote into the ELF ``.nv.info`` section (``EIATTR_REGCOUNT``
and ``EIATTR_FRAME_SIZE``, per kernel) and prints a Markdown table: registers per thread, the stack frame in
bytes (local memory, which a thread reads and writes through the L1 cache) and how many warps of such threads
one streaming multiprocessor can hold (65536 registers, allocated 256 a warp, at most 64 warps: sm_80, sm_90).
No GPU is needed: the cubins are those ``prebuild_cuda_cache.py`` or a GPU visit's ``savecache`` wrote.
"""

from __future__ import annotations

import argparse
import struct
import tarfile
from pathlib import Path

EIATTR_FRAME_SIZE = 0x11
EIATTR_REGCOUNT = 0x2F
EIFMT_SVAL = 0x04
SM_REGISTERS, SM_WARPS, WARP_ALLOCATION = 65536, 64, 256


def _sections(elf: bytes):
    """(name, type, offset, size, link) of each section of a little-endian ELF64 file."""
    if elf[:4] != b"\x7fELF" or elf[4] != 2 or elf[5] != 1:
        raise ValueError("not a little-endian ELF64 file (a cubin)")
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", elf, 0x3A)
    raw = [struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize) for i in range(shnum)]
    names = raw[shstrndx][4]
    return [(_string(elf, names + r[0]), r[1], r[4], r[5], r[6]) for r in raw]


def _string(elf: bytes, at: int) -> str:
    return elf[at:elf.index(b"\0", at)].decode()


def kernel_resources(cubin: bytes) -> dict[str, dict[str, int]]:
    """Kernel name -> ``{"registers": ..., "frame": ...}`` (per thread; the frame in bytes) of one cubin.

    Raises:
        ValueError: ``cubin`` is not an ELF64 file.
    """
    sections = _sections(cubin)
    symtab = next(s for s in sections if s[1] == 2)  # SHT_SYMTAB
    strings = sections[symtab[4]][2]
    symbols = [_string(cubin, strings + struct.unpack_from("<I", cubin, symtab[2] + 24 * i)[0])
               for i in range(symtab[3] // 24)]
    found: dict[str, dict[str, int]] = {}
    for name, _, offset, size, _ in sections:
        if name != ".nv.info":
            continue
        at, end = offset, offset + size
        while at + 4 <= end:
            fmt, attribute = cubin[at], cubin[at + 1]
            if fmt != EIFMT_SVAL:  # a 2-byte value or none: 4 bytes in all
                at += 4
                continue
            length, = struct.unpack_from("<H", cubin, at + 2)
            if length == 8 and attribute in (EIATTR_REGCOUNT, EIATTR_FRAME_SIZE):
                symbol, value = struct.unpack_from("<II", cubin, at + 4)
                key = "registers" if attribute == EIATTR_REGCOUNT else "frame"
                found.setdefault(symbols[symbol], {"registers": 0, "frame": 0})[key] = value
            at += 4 + length
    return found


def warps_per_sm(registers: int) -> int:
    """The warps one streaming multiprocessor holds at ``registers`` a thread (sm_80, sm_90)."""
    per_warp = -(-max(registers, 1) * 32 // WARP_ALLOCATION) * WARP_ALLOCATION
    return min(SM_WARPS, SM_REGISTERS // per_warp)


def cubins(cache: Path):
    """(module folder, cubin bytes) of each ``.cubin`` in a cache folder or a ``.tgz`` of one."""
    if cache.is_dir():
        for path in sorted(cache.rglob("*.cubin")):
            yield path.parent.name, path.read_bytes()
        return
    with tarfile.open(cache) as archive:
        for member in sorted(archive.getmembers(), key=lambda m: m.name):
            if member.isfile() and member.name.endswith(".cubin"):
                yield Path(member.name).parent.name, archive.extractfile(member).read()


def table(caches, match=()) -> str:
    """The Markdown table of every forward kernel whose name contains one of ``match`` (all where empty)."""
    lines = ["| module | kernel | registers | stack frame [B] | warps/SM |", "|---|---|---|---|---|"]
    for cache in caches:
        for module, data in cubins(Path(cache)):
            for kernel, r in sorted(kernel_resources(data).items()):
                if "backward" in kernel or (match and not any(m in kernel for m in match)):
                    continue
                lines.append(f"| {module.removeprefix('wp_')} | {kernel.removesuffix('_cuda_kernel_forward')} | "
                             f"{r['registers']} | {r['frame']} | {warps_per_sm(r['registers'])} |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("caches", nargs="*", default=[".gpu/cache/warpcache.tgz"])
    p.add_argument("--match", nargs="+", default=[], help="only kernels whose name contains one of these")
    args = p.parse_args(argv)
    for cache in args.caches:
        if not Path(cache).exists():
            raise SystemExit(f"kernel_resources.py: {cache}: no such cache folder or .tgz")
    print(table(args.caches, args.match))


if __name__ == "__main__":
    main()
