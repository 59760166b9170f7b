"""wmppi tune end to end on the CPU (a tiny task, K = 16): a study runs, resumes from its SQLite file, prunes,
writes a task file that loads and confirms it; two worker processes share one study."""

import pytest

optuna = pytest.importorskip("optuna", reason="the tune extra (pip install 'wmppi[tune]') is not installed")

from optuna.trial import TrialState  # noqa: E402
from tune_tiny_task import write_tiny_task  # noqa: E402

from wmppi.cli import main  # noqa: E402
from wmppi.task import load_task  # noqa: E402
from wmppi.tune.study import SETTINGS_ATTR, run_workers  # noqa: E402
from wmppi.tune.trial import TrialSettings, prepare  # noqa: E402

FIXED = ["objective[3].weight", "robots[0].controls[2].noise_sigma", "mppi.eta_ratio"]


def _study(url, name):
    return optuna.load_study(study_name=name, storage=url)


def test_a_study_runs_resumes_and_writes_a_task_that_loads(tmp_path, monkeypatch, capsys):
    task = write_tiny_task(tmp_path, max_time=1.0,
                           tune={"fix": FIXED, "bound": {"objective[1].weight": [0.05, 1.0]}})
    monkeypatch.chdir(tmp_path)  # the default storage: out/tune/TASK.db
    out = tmp_path / "best.yaml"
    common = [str(task), "--episodes", "2", "--out", str(out)]
    assert main(["tune", *common, "--trials", "2", "--confirm-runs", "0"]) == 0
    url = f"sqlite:///{tmp_path / 'out' / 'tune' / 'tiny_push.db'}"
    first = _study(url, "tiny_push").trials
    assert len(first) == 2 and all(t.state == TrialState.COMPLETE for t in first)
    # trial 0 is the task's own values; the fixed parameters are not searched, the bound one stays inside
    assert first[0].params["objective[1].weight"] == pytest.approx(0.1)
    assert all(name not in t.params for t in first for name in FIXED)
    assert all(0.05 <= t.params["objective[1].weight"] <= 1.0 for t in first)
    capsys.readouterr()
    # the same command with more trials resumes: the two stored trials are kept, one more runs
    assert main(["tune", *common, "--trials", "3", "--confirm-runs", "1"]) == 0
    text = capsys.readouterr()
    trials = _study(url, "tiny_push").trials
    assert len(trials) == 3
    assert [t.params for t in trials[:2]] == [t.params for t in first]
    assert "3/3 trials" in text.err and "best score" in text.err and "left ~" in text.err
    # the best trial's values are in a task file that loads; the confirmation ran on seeds 2.. (unseen)
    study = _study(url, "tiny_push")
    tuned = load_task(out)
    assert tuned.objective[1].weight == pytest.approx(study.best_trial.params["objective[1].weight"])
    assert tuned.robot.controls[0].noise_sigma == pytest.approx(
        study.best_trial.params["robots[0].controls[0].noise_sigma"])
    assert tuned.objective[3].weight == load_task(task).objective[3].weight  # fixed
    assert f"wmppi eval {out} --pose 1 --runs 1 --seed 2" in text.out
    assert "| tiny_push | 1 | 1 |" in text.out
    # a resumed study must run with its own settings
    assert main(["tune", *common, "--trials", "3", "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert "--episodes" in err and "ran with episodes = 2" in err
    assert study.user_attrs[SETTINGS_ATTR]["episodes"] == 2
    assert study.user_attrs[SETTINGS_ATTR]["prune_after"] == 2  # the first rung: two rounds over the one pose


def test_a_trial_outside_the_best_third_at_a_rung_is_pruned_there(tmp_path):
    task = write_tiny_task(tmp_path, max_time=1.0, tune={"fix": FIXED})
    settings = TrialSettings(task=str(task), episodes=3, seed=0, device="cpu", prune_after=1)
    url = f"sqlite:///{tmp_path / 'prune.db'}"
    study = run_workers(settings, prepare(settings), url=url, name="prune", trials=9, progress=False)
    pruned = study.get_trials(states=(TrialState.PRUNED,))
    complete = study.get_trials(states=(TrialState.COMPLETE,))
    assert len(study.trials) == 9 and pruned and complete
    for t in study.trials:  # one worker: every earlier trial had reached the first rung (episode 1) before t
        rung = sorted((c.intermediate_values[1] for c in study.trials if c.number <= t.number), reverse=True)
        third = rung[max(len(rung) // 3, 1) - 1]  # the worst score of the best third (the best, below 3 trials)
        if t.state == TrialState.PRUNED:  # stopped at the rung, outside the best third there
            assert max(t.intermediate_values) == 1 and t.user_attrs["episodes"] == 1
            assert t.intermediate_values[1] < third
        else:
            assert len(t.intermediate_values) == 3 and t.intermediate_values[1] >= third


def test_two_worker_processes_run_distinct_trials_of_one_study(tmp_path):
    task = write_tiny_task(tmp_path, max_time=0.6, tune={"fix": FIXED})
    settings = TrialSettings(task=str(task), episodes=1, seed=0, device="cpu", prune_after=0)
    url = f"sqlite:///{tmp_path / 'workers.db'}"
    study = run_workers(settings, prepare(settings), url=url, name="two", trials=3, workers=2, progress=False)
    assert len(study.trials) == 3  # no more than asked for, although two workers run at once
    trials = study.get_trials(states=(TrialState.COMPLETE,))
    assert len(trials) == 3 and sorted(t.number for t in trials) == [0, 1, 2]
    assert len({t.user_attrs["worker"] for t in trials}) == 2
    assert len({tuple(sorted(t.params.items())) for t in trials}) == 3


def test_a_timeout_stops_the_study_after_the_trial_running_then(tmp_path, capsys):
    task = write_tiny_task(tmp_path, max_time=0.6, tune={"fix": FIXED})
    url = f"sqlite:///{tmp_path / 'timeout.db'}"
    common = [str(task), "--episodes", "1", "--storage", url, "--study", "t", "--confirm-runs", "0",
              "--out", str(tmp_path / "best.yaml")]
    # every trial takes longer than the timeout: the first one finishes and no other starts
    assert main(["tune", *common, "--trials", "20", "--timeout", "0.01"]) == 0
    assert len(_study(url, "t").trials) == 1 and (tmp_path / "best.yaml").is_file()
    for bad in ("0", "-1", "nan", "inf"):
        assert main(["tune", *common, "--trials", "20", "--timeout", bad]) == 2
        assert "--timeout: must be a finite number of seconds > 0" in capsys.readouterr().err


def test_the_progress_line_counts_the_time_left_to_the_timeout():
    import io

    from wmppi.tune.study import TrialBar

    for timeout, left in ((None, "left ~18m00s"), (600.0, "left ~8m00s"), (60.0, "left ~0m00s")):
        bar = TrialBar(100, stream=io.StringIO(), timeout=timeout)
        line = bar.line(10, 0.5, 3, now=bar.t0 + 120.0)  # 10 trials in 120 s: 90 more would take 1080 s
        assert line.endswith(left) and "10/100 trials" in line and "elapsed 2m00s" in line


def test_a_sqlite_study_takes_the_write_lock_when_a_transaction_begins(tmp_path):
    import sqlite3

    from wmppi.tune.study import open_storage

    path = tmp_path / "lock.db"
    storage = open_storage(f"sqlite:///{path}")
    other = sqlite3.connect(path, timeout=0.05, isolation_level=None)
    with storage.engine.begin() as connection:  # a transaction that has only read so far
        connection.exec_driver_sql("SELECT count(*) FROM studies").scalar()
        with pytest.raises(sqlite3.OperationalError, match="locked"):
            other.execute("BEGIN IMMEDIATE")  # another worker cannot begin one until it ends
    other.execute("BEGIN IMMEDIATE")
    other.execute("ROLLBACK")
    other.close()


def test_a_trial_scores_the_episodes_of_fresh_planners_and_worlds(tmp_path):
    from wmppi.episode import run_episode
    from wmppi.tune.trial import episode_penalty, score, task_with_values

    path = write_tiny_task(tmp_path, max_time=0.6, tune={"fix": FIXED})
    settings = TrialSettings(task=str(path), episodes=3, seed=5, device="cpu", prune_after=0)
    prepared = prepare(settings)
    study = run_workers(settings, prepared, url=f"sqlite:///{tmp_path / 'fresh.db'}", name="fresh", trials=1,
                        progress=False)
    trial = study.trials[0]
    task = task_with_values(prepared, trial.params)
    successes, penalties = 0, []
    for i in range(3):  # each episode with a planner and a world of its own
        r = run_episode(task, seed=5 + i, device="cpu", max_time=0.6)
        successes += bool(r.success)
        penalties.append(episode_penalty(task, "1", r, 0.6))
        assert trial.intermediate_values[i + 1] == score(successes, penalties, 3)
    assert len(set(penalties)) == 3  # three seeds, three episodes
