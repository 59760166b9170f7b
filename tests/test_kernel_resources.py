"""benchmarks/kernel_resources.py: registers and stack frames read from cubins that NVRTC builds here."""

import struct
import sys
import tarfile
from pathlib import Path

import pytest
import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from kernel_resources import (  # noqa: E402
    EIATTR_FRAME_SIZE,
    EIATTR_REGCOUNT,
    kernel_name,
    kernel_resources,
    main,
    nv_info_values,
    warps_per_sm,
)


@wp.kernel
def _fill(a: wp.array[float]):
    a[wp.tid()] = 1.0


@wp.kernel
def _spilling(a: wp.array[float], n: int):
    # a local array indexed at run time lives in the stack frame
    v = wp.vector(dtype=float, length=64)
    for i in range(64):
        v[i] = a[i] * float(i)
    s = float(0.0)
    for k in range(n):
        s += v[(k * 7) % 64]
    a[wp.tid()] = s


@pytest.fixture(scope="module")
def cubin(tmp_path_factory):
    wp.init()
    from warp._src.context import runtime

    if 90 not in (getattr(runtime, "nvrtc_supported_archs", None) or ()):
        pytest.skip("this Warp build has no NVRTC for sm_90")
    folder = tmp_path_factory.mktemp("cache")
    paths = wp.compile_aot_module(sys.modules[__name__], arch=90, module_dir=folder)
    return folder, Path(paths[0]).read_bytes()


def test_the_registers_and_frames_are_read_from_the_cubin(cubin):
    _, data = cubin
    found = kernel_resources(data)
    # the kernels and their adjoints, no internal routine (ptxas gives those a frame but no register count)
    assert {symbol.rsplit("_cuda_kernel_", 1)[1] for symbol in found} == {"forward", "backward"}
    found = {kernel_name(symbol): r for symbol, r in found.items() if symbol.endswith("_forward")}
    assert set(found) == {"_fill", "_spilling"}
    assert 0 < found["_fill"]["registers"] <= 32
    assert found["_fill"]["frame"] == 0
    assert found["_spilling"]["frame"] >= 64 * 4  # its 64 floats, indexed at run time


def test_the_table_reads_a_folder_and_a_pack(cubin, tmp_path, capsys):
    folder, _ = cubin
    pack = tmp_path / "warpcache.tgz"
    with tarfile.open(pack, "w:gz") as archive:
        archive.add(folder, arcname="1.19.0")
    main(["--cache", str(folder), str(pack), "--match", "_spilling"])
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ")][1:]
    assert len(rows) == 2 and rows[0].split("|")[2:] == rows[1].split("|")[2:]
    assert rows[0].split("|")[2].strip() == "_spilling"
    with pytest.raises(SystemExit, match="--cache .*missing: no such cache folder"):
        main(["--cache", str(tmp_path / "missing")])


def _record(fmt, attribute, field, value=b""):
    return struct.pack("<BBH", fmt, attribute, field) + value


def test_the_records_of_every_format_are_walked():
    info = (_record(0x01, 0x30, 0) + _record(0x03, 0x1B, 0x55) + _record(0x02, 0x0A, 7)
            + _record(0x04, EIATTR_REGCOUNT, 8, struct.pack("<II", 5, 40))
            + _record(0x04, 0x37, 4, b"\0\0\0\0")  # a 4-byte value: no function's
            + _record(0x04, EIATTR_FRAME_SIZE, 8, struct.pack("<II", 5, 96)))
    assert list(nv_info_values(info)) == [(EIATTR_REGCOUNT, 5, 40), (EIATTR_FRAME_SIZE, 5, 96)]


@pytest.mark.parametrize("info,match", [(_record(0x07, 0x2F, 0), "format 0x7"),
                                        (_record(0x04, 0x2F, 8, b"\0\0\0\0"), "runs past"),
                                        (b"\x04\x2f", "cut off")])
def test_a_malformed_record_is_refused(info, match):
    with pytest.raises(ValueError, match=match):
        list(nv_info_values(info))


def test_a_file_that_is_not_a_cubin_is_refused():
    with pytest.raises(ValueError, match="not a little-endian ELF64"):
        kernel_resources(b"PK\x03\x04 a zip file")


@pytest.mark.parametrize("registers,warps", [(32, 64), (40, 48), (72, 28), (85, 20), (119, 16), (128, 16),
                                             (255, 8)])
def test_the_warps_per_multiprocessor_follow_the_register_partitions(registers, warps):
    assert warps_per_sm(registers) == warps
