"""A study on a real PostgreSQL server (Debian's postgresql, started here on a loopback port in a temporary
folder): two ``wmppi tune`` processes, as two machines would, share one study through its URL."""

import glob
import os
import pwd
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna", reason="the tune extra (pip install 'wmppi[tune]') is not installed")
psycopg2 = pytest.importorskip("psycopg2", reason="the tune extra's psycopg2-binary is not installed")

from optuna.trial import TrialState  # noqa: E402
from tune_tiny_task import write_tiny_task  # noqa: E402


def _bin(name):
    found = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}")) or ([shutil.which(name)] if shutil.which(name)
                                                                          else [])
    return found[-1] if found else None


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def postgres():
    """A PostgreSQL server on 127.0.0.1 in a temporary folder; its URL. The server refuses to run as root, so
    as root it runs as the user 'nobody', in a folder of its own under the system's temporary folder (pytest's
    are private to root)."""
    initdb, pg_ctl = _bin("initdb"), _bin("pg_ctl")
    if initdb is None or pg_ctl is None:
        pytest.skip("PostgreSQL's initdb and pg_ctl are not installed (Debian: apt-get install postgresql)")
    prefix = []
    folder = Path(tempfile.mkdtemp(prefix="wmppi-postgres-"))
    if os.geteuid() == 0:
        runuser = shutil.which("runuser")
        if runuser is None:
            shutil.rmtree(folder)
            pytest.skip("running as root without runuser: PostgreSQL cannot be started as another user")
        prefix = [runuser, "-u", "nobody", "--"]
        nobody = pwd.getpwnam("nobody")
        os.chown(folder, nobody.pw_uid, nobody.pw_gid)
    data = folder / "data"
    port = _free_port()
    env = dict(os.environ, LC_ALL="C", LANG="C")
    subprocess.run([*prefix, initdb, "-D", str(data), "-U", "postgres", "--auth=trust", "-E", "UTF8"], check=True,
                   capture_output=True, env=env, cwd=folder, timeout=120)
    subprocess.run([*prefix, pg_ctl, "-D", str(data), "-l", str(folder / "log"), "-w", "-t", "60", "-o",
                    f"-p {port} -k {folder} -c listen_addresses=127.0.0.1", "start"], check=True,
                   capture_output=True, env=env, cwd=folder, timeout=120)
    try:
        conn = psycopg2.connect(host="127.0.0.1", port=port, user="postgres", dbname="postgres")
        conn.autocommit = True
        conn.cursor().execute("CREATE DATABASE optuna")
        conn.close()
        yield f"postgresql+psycopg2://postgres@127.0.0.1:{port}/optuna"
    finally:
        subprocess.run([*prefix, pg_ctl, "-D", str(data), "-m", "fast", "-w", "stop"], capture_output=True,
                       env=env, cwd=folder, timeout=120)
        shutil.rmtree(folder, ignore_errors=True)


def test_two_machines_share_a_study_on_a_postgresql_server(tmp_path, postgres):
    task = write_tiny_task(tmp_path, max_time=0.6, tune={"fix": ["objective[3].weight", "mppi.eta_ratio"]})
    url, trials = postgres, 4
    args = [sys.executable, "-m", "wmppi.cli", "tune", str(task), "--trials", str(trials), "--episodes", "1",
            "--storage", url, "--study", "shared", "--confirm-runs", "0", "--device", "cpu"]
    procs = [subprocess.Popen([*args, "--out", str(tmp_path / f"best{i}.yaml")], cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for i in range(2)]
    try:
        outputs = [p.communicate(timeout=600)[0] for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    assert [p.returncode for p in procs] == [0, 0], outputs
    study = optuna.load_study(study_name="shared", storage=url)
    done = study.get_trials(states=(TrialState.COMPLETE,))
    # each process stops once the study holds the trials asked for; one may finish a trial already under way
    assert trials <= len(done) <= trials + 1
    assert len({t.number for t in done}) == len(done)
    assert len({t.user_attrs["worker"] for t in done}) == 2, outputs
    assert sum(bool(t.user_attrs.get("start")) for t in study.trials) == 1  # one creator queued the start
    assert all((tmp_path / f"best{i}.yaml").is_file() for i in range(2))
