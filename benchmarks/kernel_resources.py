"""Registers, stack frame and machine code of each CUDA kernel in a Warp kernel cache, read from its cubins on
any machine.

    python benchmarks/kernel_resources.py [--cache CACHE ...] [--match solve_lean solve_body ...]

``CACHE`` is a Warp kernel cache folder or a packed one (``warpcache.tgz``, the default). For each
``.sm<arch>.cubin`` it reads the attributes ptxas wrote into the ELF ``.nv.info`` section (``EIATTR_REGCOUNT``
and ``EIATTR_FRAME_SIZE``, per kernel) and prints a Markdown table: registers per thread, the stack frame in
bytes (local memory, which a thread reads and writes through the L1 cache), the size of its machine code (its
``.text.<kernel>`` section, in KiB) and how many warps of such threads
one streaming multiprocessor's registers hold (sm_80, sm_90: 65536 registers in 4 partitions, allocated 256 a
warp, at most 64 warps; a multiprocessor also holds at most 32 blocks, so at most 32 warps of one-warp blocks).
No GPU is needed: the cubins are those ``prebuild_cuda_cache.py`` wrote, or a GPU machine's own kernel cache.
"""

from __future__ import annotations

import argparse
import re
import struct
import tarfile
from collections.abc import Iterable, Iterator
from pathlib import Path

EIATTR_FRAME_SIZE = 0x11
EIATTR_REGCOUNT = 0x2F
EIFMT_NVAL, EIFMT_BVAL, EIFMT_HVAL, EIFMT_SVAL = 0x01, 0x02, 0x03, 0x04
SM_REGISTERS, SM_PARTITIONS, SM_WARPS, WARP_ALLOCATION = 65536, 4, 64, 256


def _sections(elf: bytes) -> list[tuple[str, int, int, int, int]]:
    """(name, type, offset, size, link) of each section of a little-endian ELF64 file.

    Raises:
        ValueError: ``elf`` is not a little-endian ELF64 file.
    """
    if elf[:4] != b"\x7fELF" or elf[4] != 2 or elf[5] != 1:
        raise ValueError("not a little-endian ELF64 file (a cubin)")
    shoff, = struct.unpack_from("<Q", elf, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", elf, 0x3A)
    raw = [struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize) for i in range(shnum)]
    names = raw[shstrndx][4]
    return [(_string(elf, names + r[0]), r[1], r[4], r[5], r[6]) for r in raw]


def _string(elf: bytes, at: int) -> str:
    return elf[at:elf.index(b"\0", at)].decode()


def nv_info_values(info: bytes) -> Iterator[tuple[int, int, int]]:
    """(attribute, symbol index, value) of each per-function record of a ``.nv.info`` section's bytes.

    Each record is a format byte, an attribute byte and a 2-byte field: the value itself (``EIFMT_BVAL``,
    ``EIFMT_HVAL``), nothing (``EIFMT_NVAL``) or the length of the value that follows (``EIFMT_SVAL``). A
    per-function value is an ``EIFMT_SVAL`` of 8 bytes: the function's symbol index and the value.

    Raises:
        ValueError: a record of another format, or one running past the section's end.
    """
    at = 0
    while at < len(info):
        if at + 4 > len(info):
            raise ValueError(f".nv.info: a record is cut off at byte {at}")
        fmt, attribute, field = struct.unpack_from("<BBH", info, at)
        if fmt in (EIFMT_NVAL, EIFMT_BVAL, EIFMT_HVAL):
            at += 4
            continue
        if fmt != EIFMT_SVAL:
            raise ValueError(f".nv.info: record format {fmt:#x} at byte {at} is none of NVAL, BVAL, HVAL, SVAL")
        if at + 4 + field > len(info):
            raise ValueError(f".nv.info: the value at byte {at} runs past the section's end")
        if field == 8:
            symbol, value = struct.unpack_from("<II", info, at + 4)
            yield attribute, symbol, value
        at += 4 + field


def kernel_resources(cubin: bytes) -> dict[str, dict[str, int]]:
    """Kernel name -> ``{"registers": ..., "frame": ..., "code": ...}`` (per thread; the frame and the machine
    code, its ``.text.<kernel>`` section, in bytes) of one cubin: the functions ptxas gave a register count, so
    not the internal routines they call.

    Raises:
        ValueError: ``cubin`` is not an ELF64 file, has no symbol table or has a malformed ``.nv.info``.
    """
    sections = _sections(cubin)
    symtab = next((s for s in sections if s[1] == 2), None)  # SHT_SYMTAB
    if symtab is None:
        raise ValueError("the cubin has no symbol table")
    strings = sections[symtab[4]][2]
    symbols = [_string(cubin, strings + struct.unpack_from("<I", cubin, symtab[2] + 24 * i)[0])
               for i in range(symtab[3] // 24)]
    registers, frames, code = {}, {}, {}
    for name, _, offset, size, _ in sections:
        if name.startswith(".text."):
            code[name[len(".text."):]] = size
        if name == ".nv.info":
            for attribute, symbol, value in nv_info_values(cubin[offset:offset + size]):
                if attribute == EIATTR_REGCOUNT:
                    registers[symbols[symbol]] = value
                elif attribute == EIATTR_FRAME_SIZE:
                    frames[symbols[symbol]] = value
    return {k: {"registers": r, "frame": frames.get(k, 0), "code": code.get(k, 0)} for k, r in registers.items()}


def warps_per_sm(registers: int) -> int:
    """The warps one streaming multiprocessor's registers hold at ``registers`` a thread (sm_80, sm_90): each
    of its 4 partitions holds whole warps of ``registers`` x 32 rounded up to 256."""
    per_warp = -(-max(registers, 1) * 32 // WARP_ALLOCATION) * WARP_ALLOCATION
    return min(SM_WARPS, SM_REGISTERS // SM_PARTITIONS // per_warp * SM_PARTITIONS)


def kernel_name(symbol: str) -> str:
    """A forward kernel's symbol -> its Warp key (``solve_body_joints_e9e26532_cuda_kernel_forward`` ->
    ``solve_body_joints``); other symbols unchanged."""
    return re.sub(r"_[0-9a-f]{8}_cuda_kernel_forward$", "", symbol)


def cubins(cache: Path) -> Iterator[tuple[str, bytes]]:
    """(module folder, cubin bytes) of each ``.cubin`` in a cache folder or a ``.tgz`` of one."""
    if cache.is_dir():
        for path in sorted(cache.rglob("*.cubin")):
            yield path.parent.name, path.read_bytes()
        return
    with tarfile.open(cache) as archive:
        for member in sorted(archive.getmembers(), key=lambda m: m.name):
            if member.isfile() and member.name.endswith(".cubin"):
                yield Path(member.name).parent.name, archive.extractfile(member).read()


def table(caches: Iterable[str | Path], *, match: Iterable[str] = ()) -> str:
    """The Markdown table of every forward kernel of ``caches`` whose name contains one of ``match`` (all where
    empty)."""
    match = tuple(match)
    lines = ["| module | kernel | registers | stack frame [B] | machine code [KB] | warps/SM (registers) |",
             "|---|---|---|---|---|---|"]
    for cache in caches:
        for module, data in cubins(Path(cache)):
            for symbol, r in sorted(kernel_resources(data).items()):
                if not symbol.endswith("_cuda_kernel_forward") or (match and not any(m in symbol for m in match)):
                    continue
                lines.append(f"| {module.removeprefix('wp_')} | {kernel_name(symbol)} | {r['registers']} | "
                             f"{r['frame']} | {r['code'] / 1024:.1f} | {warps_per_sm(r['registers'])} |")
    return "\n".join(lines)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cache", nargs="+", default=["warpcache.tgz"],
                   help="Warp kernel cache folders or .tgz packs of one")
    p.add_argument("--match", nargs="+", default=[], help="only kernels whose name contains one of these")
    args = p.parse_args(argv)
    for cache in args.cache:
        if not Path(cache).exists():
            raise SystemExit(f"kernel_resources.py: --cache {cache}: no such cache folder or .tgz")
    print(table(args.cache, match=args.match))


if __name__ == "__main__":
    main()
