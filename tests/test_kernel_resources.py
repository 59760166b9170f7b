"""benchmarks/kernel_resources.py: registers and stack frames read from cubins that NVRTC builds here."""

import sys
import tarfile
from pathlib import Path

import pytest
import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from kernel_resources import kernel_resources, main, warps_per_sm  # noqa: E402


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
    folder = tmp_path_factory.mktemp("cache")
    try:
        paths = wp.compile_aot_module(sys.modules[__name__], arch=90, module_dir=folder)
    except Exception as error:  # a Warp build without NVRTC cannot compile for a GPU
        pytest.skip(f"no sm_90 build here: {error}")
    return folder, Path(paths[0]).read_bytes()


def test_the_registers_and_frames_are_read_from_the_cubin(cubin):
    _, data = cubin
    found = {name.split("_cuda_kernel_forward")[0].rsplit("_", 1)[0]: r for name, r in kernel_resources(data).items()
             if name.endswith("_cuda_kernel_forward")}
    assert set(found) == {"_fill", "_spilling"}
    assert 0 < found["_fill"]["registers"] <= 32
    assert found["_fill"]["frame"] == 0
    assert found["_spilling"]["frame"] >= 64 * 4  # its 64 floats, indexed at run time


def test_the_table_reads_a_folder_and_a_pack(cubin, tmp_path, capsys):
    folder, _ = cubin
    pack = tmp_path / "warpcache.tgz"
    with tarfile.open(pack, "w:gz") as archive:
        archive.add(folder, arcname="1.19.0")
    main([str(folder), str(pack), "--match", "_spilling"])
    rows = [line for line in capsys.readouterr().out.splitlines() if "_spilling" in line]
    assert len(rows) == 2 and rows[0].split("|")[2:] == rows[1].split("|")[2:]
    with pytest.raises(SystemExit, match="no such cache folder"):
        main([str(tmp_path / "missing")])


def test_a_file_that_is_not_a_cubin_is_refused():
    with pytest.raises(ValueError, match="not a little-endian ELF64"):
        kernel_resources(b"PK\x03\x04 a zip file")


@pytest.mark.parametrize("registers,warps", [(32, 64), (40, 51), (72, 28), (119, 17), (255, 8)])
def test_the_warps_per_multiprocessor_follow_the_register_file(registers, warps):
    assert warps_per_sm(registers) == warps
