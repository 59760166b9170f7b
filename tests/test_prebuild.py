"""`wmppi prebuild`: its arguments, its pack and unpack, and the compile notice of `wmppi run`."""

import io
import os
import subprocess
import sys
import tarfile
import threading
import time

import pytest
import warp as wp

from wmppi.cli import main
from wmppi.compile_notice import CompileNotice
from wmppi.prebuild import pack, unpack


def test_compile_notice_says_when_a_module_compiles_and_how_long(tmp_path):
    out = io.StringIO()
    with CompileNotice("push_box on cpu", stream=out, poll=0.01, cache_dir=str(tmp_path)) as notice:
        time.sleep(0.05)
        (tmp_path / "wp_wmppi.kernels.costs_1234567_p10_t20").mkdir()  # a build in progress: not a module yet
        time.sleep(0.1)
        assert "compiling Warp kernels for push_box on cpu" in out.getvalue()  # said while it compiles
        (tmp_path / "wp_wmppi.kernels.costs_1234567").mkdir()
    assert notice.modules == 1 and notice.seconds > 0.0
    assert out.getvalue().splitlines()[-1].startswith("compiled 1 kernel module(s) in ")


def test_compile_notice_is_silent_when_everything_is_cached(tmp_path):
    (tmp_path / "wp_old_1234567").mkdir()
    out = io.StringIO()
    with CompileNotice("push_box on cpu", stream=out, poll=0.01, cache_dir=str(tmp_path)) as notice:
        time.sleep(0.05)
    assert out.getvalue() == "" and notice.started_at is None


def test_compile_notice_leaves_no_thread_behind(tmp_path):
    before = threading.active_count()
    with CompileNotice("x", stream=io.StringIO(), cache_dir=str(tmp_path)):
        pass
    assert threading.active_count() == before


@pytest.mark.parametrize("argv, message", [
    (["prebuild", "--pack", "x.tar.gz"], "--pack needs --arch"),
    (["prebuild", "--arch", "9"], "--arch"),
    (["prebuild", "--samples", "1"], "--samples"),
    (["prebuild", "--threads", "0", "--arch", "90"], "--threads"),
    (["prebuild", "no_such_task"], "no_such_task"),
    (["prebuild", "--unpack", "missing.tar.gz"], "--unpack"),
])
def test_prebuild_names_a_bad_argument(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_pack_and_unpack_carry_the_cuda_files(tmp_path, monkeypatch):
    cache = tmp_path / "cache" / "1.19.0"
    module = cache / "wp_mod_abcdef0"
    module.mkdir(parents=True)
    for name in ("wp_mod_abcdef0.cu", "wp_mod_abcdef0.sm90.meta", "wp_mod_abcdef0.sm90.cubin", "wp_mod_abcdef0.o"):
        (module / name).write_text(name)
    monkeypatch.setattr(wp.config, "kernel_cache_dir", str(cache))
    files, size = pack([module], tmp_path / "pack.tar.gz")
    assert files == 3 and size > 0  # the CPU object stays behind
    other = tmp_path / "other" / "1.19.0"
    other.mkdir(parents=True)
    monkeypatch.setattr(wp.config, "kernel_cache_dir", str(other))
    assert unpack(tmp_path / "pack.tar.gz") == 3
    assert sorted(os.listdir(other / "wp_mod_abcdef0")) == ["wp_mod_abcdef0.cu", "wp_mod_abcdef0.sm90.cubin",
                                                           "wp_mod_abcdef0.sm90.meta"]


def test_unpack_in_a_fresh_process_fills_the_cache_that_warp_path_names(tmp_path):
    module = tmp_path / "wp_mod_abcdef0"
    module.mkdir()
    (module / "wp_mod_abcdef0.sm90.cubin").write_text("cubin")
    with tarfile.open(tmp_path / "pack.tar.gz", "w:gz") as tar:
        tar.add(module / "wp_mod_abcdef0.sm90.cubin",
                arcname=f"{wp.config.version}/wp_mod_abcdef0/wp_mod_abcdef0.sm90.cubin")
    fresh = tmp_path / "fresh"  # as on a new machine: Warp not yet initialized when the command starts
    env = dict(os.environ, WARP_CACHE_PATH=str(fresh))
    out = subprocess.run([sys.executable, "-m", "wmppi.cli", "prebuild", "--unpack", str(tmp_path / "pack.tar.gz")],
                         env=env, capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    unpacked = fresh / wp.config.version / "wp_mod_abcdef0" / "wp_mod_abcdef0.sm90.cubin"
    assert unpacked.read_text() == "cubin", out.stdout


def test_unpack_refuses_a_path_out_of_the_cache(tmp_path, monkeypatch):
    bad = tmp_path / "bad.tar.gz"
    payload = tmp_path / "payload"
    payload.write_text("x")
    with tarfile.open(bad, "w:gz") as tar:
        tar.add(payload, arcname="../escape")
    monkeypatch.setattr(wp.config, "kernel_cache_dir", str(tmp_path / "cache" / "1.19.0"))
    with pytest.raises(ValueError, match="not a kernel cache file"):
        unpack(bad)


def test_prebuild_finds_and_loads_a_tasks_modules(capsys):
    assert main(["prebuild", "push_box", "--device", "cpu", "--samples", "8"]) == 0
    out = capsys.readouterr().out
    assert "push_box:" in out and "modules on cpu" in out
