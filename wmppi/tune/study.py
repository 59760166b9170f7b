"""A study of ``wmppi tune``: its storage, its workers, the progress bar, the best trial's task file.

Storage: an Optuna RDB URL; by default a SQLite file, so that a stopped study resumes where it stopped (the same
command again). ``--trials N`` is the study's total: finished trials (complete or pruned) count, from any
worker. Workers: ``workers`` processes on this machine share the storage; on many machines each runs
``wmppi tune`` with the same ``--storage`` URL (PostgreSQL, docs/tuning.md) and ``--study`` name.
"""

from __future__ import annotations

import math
import multiprocessing
import shutil
import sys
import time
from pathlib import Path
from typing import TextIO

import yaml

from wmppi.config import ConfigError
from wmppi.tune.space import apply_values, start_values
from wmppi.tune.trial import Prepared, TrialSettings, run_trial

__all__ = ["open_storage", "open_study", "run_workers", "write_best", "TrialBar", "finished", "best_values",
           "SETTINGS_ATTR", "FIRST_RUNG_ROUNDS", "first_rung"]

SETTINGS_ATTR = "wmppi_settings"
"""The study's user attribute holding the settings its trials ran with (checked when a study resumes)."""
_NAMES = {"task": "TASK", "poses": "--poses", "episodes": "--episodes", "samples": "--samples",
          "max_time": "--max-time", "seed": "--seed", "prune_after": "--prune-after"}


def open_storage(url: str):
    """An Optuna RDB storage for ``url``; a trial whose worker died is marked failed after two minutes.

    SQLite waits up to 120 s for a lock, so several processes can share the file, and each of its transactions takes
    the write lock when it begins (:func:`_lock_sqlite_transactions`).
    """
    import warnings

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)  # the heartbeat's
    kwargs = {"heartbeat_interval": 30, "grace_period": 120}
    if url.startswith("sqlite"):
        kwargs["engine_kwargs"] = {"connect_args": {"timeout": 120}}
    for attempt in range(_OPEN_TRIES):
        try:
            storage = optuna.storages.RDBStorage(url, **kwargs)
            if url.startswith("sqlite"):
                _lock_sqlite_transactions(storage.engine)
            return storage
        except ModuleNotFoundError as e:
            raise ConfigError(f"--storage: {url.split('://')[0]} needs the Python module {e.name!r} "
                              f"(PostgreSQL: pip install 'wmppi[tune]')") from None
        except Exception as e:  # SQLAlchemy's URL and connection errors
            # workers that meet a fresh database create its tables at once: the slower one's CREATE fails, and
            # finds the tables a moment later
            if attempt + 1 == _OPEN_TRIES or not _is_schema_race(e):
                raise ConfigError(f"--storage: cannot open {url.split('@')[-1]}: {type(e).__name__}: {e}") from None
            time.sleep(1.0 + attempt)
    raise AssertionError("unreachable")


_OPEN_TRIES = 5


def _lock_sqlite_transactions(engine) -> None:
    """Begin every SQLite transaction of ``engine`` with ``BEGIN IMMEDIATE`` (the write lock at once).

    Optuna starts an enqueued trial by reading that it is waiting and then marking it running in one transaction;
    SQLite ignores the read's FOR UPDATE and takes its write lock only at the write, so two workers starting at
    once could both read "waiting" and run the same trial (the second then fails to report it).
    """
    from sqlalchemy import event

    @event.listens_for(engine, "connect")
    def _no_implicit_begin(dbapi_connection, _record):
        dbapi_connection.isolation_level = None  # the sqlite3 module begins no transaction of its own

    @event.listens_for(engine, "begin")
    def _begin_immediate(connection):
        connection.exec_driver_sql("BEGIN IMMEDIATE")

    engine.dispose()  # the connections opened before the listeners (creating the tables) go


def _is_schema_race(error: Exception) -> bool:
    text = str(error).lower()
    return type(error).__name__ in ("IntegrityError", "ProgrammingError", "OperationalError") and (
        "already exists" in text or "duplicate" in text or "locked" in text)


def _sampler(seed: int | None, shared: bool):
    import optuna

    return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=shared)


def _pruner(min_resource: int):
    """Successive halving: at episode ``m``, ``3 m``, ``9 m``... a trial goes on only if its score is in the best
    third of the scores the study's trials had there (``m`` = ``prune_after``; 0: no pruning). The episodes go to
    the promising trials, so a complete trial's score stands on all its episodes."""
    import optuna

    if min_resource <= 0:
        return optuna.pruners.NopPruner()
    return optuna.pruners.SuccessiveHalvingPruner(min_resource=min_resource, reduction_factor=PRUNE_FACTOR)


PRUNE_FACTOR = 3
"""Successive halving's reduction factor: a third of the trials at a rung go on to the next."""
FIRST_RUNG_ROUNDS = 2
"""The pruner's default first rung, in rounds over the poses: a weight set that succeeds at a pose 19 times in 20
may fail its first episode there, and one episode a pose would then prune it (benchmarks/RESULTS.md)."""


def first_rung(prune_after: int | None, poses: int) -> int:
    """The pruner's first rung in episodes: ``prune_after``, or :data:`FIRST_RUNG_ROUNDS` rounds over ``poses``."""
    return FIRST_RUNG_ROUNDS * poses if prune_after is None else prune_after


def finished(study) -> int:
    """Trials of ``study`` that count towards ``--trials``: complete or pruned."""
    from optuna.trial import TrialState

    return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED)))


def open_study(url: str, name: str, settings: TrialSettings, prepared: Prepared, *, seed: int | None,
               shared: bool):
    """Create the study or load it; a new study's first trial is the task's own values.

    Raises:
        ConfigError: the stored study ran with other settings (the message names the argument).
    """
    import optuna

    storage = open_storage(url)
    options = {"study_name": name, "storage": storage, "sampler": _sampler(seed, shared),
               "pruner": _pruner(settings.prune_after)}
    try:  # only the worker that creates the study queues the task's own values (machines start together)
        study = optuna.create_study(direction="maximize", **options)
        created = True
    except optuna.exceptions.DuplicatedStudyError:
        study = optuna.load_study(**options)
        created = False
    if study.direction != optuna.study.StudyDirection.MAXIMIZE:
        raise ConfigError(f"--study: study {name!r} minimises; it is not a wmppi tune study")
    mine = _settings_attr(settings)
    stored = study.user_attrs.get(SETTINGS_ATTR)
    if stored is None:
        study.set_user_attr(SETTINGS_ATTR, mine)
        if created:
            study.enqueue_trial(start_values(prepared.task, prepared.space), user_attrs={"start": True})
    else:
        for key, value in mine.items():
            if stored.get(key) != value:
                raise ConfigError(f"{_NAMES[key]}: study {name!r} ran with {key} = {stored.get(key)!r}, got "
                                  f"{value!r} (a new --study name starts another)")
    return study


def _settings_attr(settings: TrialSettings) -> dict:
    return {"task": Path(settings.task).stem, "poses": list(settings.poses) if settings.poses else None,
            "episodes": settings.episodes, "samples": settings.samples, "max_time": settings.max_time,
            "seed": settings.seed, "prune_after": settings.prune_after}


def _optimize(settings: TrialSettings, url: str, name: str, total: int, timeout: float | None, n_trials: int,
              seed: int | None, shared: bool, callback=None) -> None:
    """One worker: run trials until the study holds ``total`` finished ones, this worker ran ``n_trials``, or
    ``timeout`` seconds have passed (None: no limit; a trial running then finishes)."""
    import optuna
    import warp as wp
    from optuna.study import MaxTrialsCallback
    from optuna.trial import TrialState

    from wmppi.tune.trial import prepare

    wp.config.log_level = wp.LOG_WARNING
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    prepared = prepare(settings)
    study = optuna.load_study(study_name=name, storage=open_storage(url), sampler=_sampler(seed, shared),
                              pruner=_pruner(settings.prune_after))
    callbacks = [MaxTrialsCallback(total, states=(TrialState.COMPLETE, TrialState.PRUNED))]
    if callback is not None:
        callbacks.append(callback)
    if finished(study) < total:
        study.optimize(lambda t: run_trial(t, prepared, settings), n_trials=n_trials, timeout=timeout,
                       callbacks=callbacks, catch=(ConfigError,))


def _worker_main(*args) -> None:  # a spawned process: its own Warp, its own storage connection
    _optimize(*args)


class TrialBar:
    """A progress line: trials finished / total, the best score so far and the time left.

    On a TTY the line is redrawn in place; otherwise a line is written per finished trial.

    Args:
        total: the study's trials in all.
        done: trials finished before this run.
        stream: where to write (default: ``sys.stderr``).
        width: characters of the bar.
        timeout: the study stops starting trials after this long [s] (None: no limit); the time left is then at
            most what remains of it.
    """

    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None, *, width: int = 20,
                 timeout: float | None = None):
        self.total, self.start_done, self.done = total, done, done
        self.timeout = timeout
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.t0 = time.monotonic()
        try:
            self.tty = bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self.tty = False
        self.last = ""

    @staticmethod
    def _clock(seconds: float) -> str:
        if not math.isfinite(seconds):
            return "?"
        s = int(round(seconds))
        return f"{s // 3600}h{s // 60 % 60:02d}m{s % 60:02d}s" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"

    def line(self, done: int, best: float | None, best_number: int | None, now: float | None = None) -> str:
        """The progress line for ``done`` finished trials and the best score so far."""
        elapsed = (time.monotonic() if now is None else now) - self.t0
        ran = done - self.start_done
        left = elapsed / ran * max(self.total - done, 0) if ran > 0 else math.inf
        if self.timeout is not None:
            left = min(left, max(self.timeout - elapsed, 0.0))
        filled = int(round(self.width * min(done, self.total) / max(self.total, 1)))
        best_text = "-" if best is None else f"{best:.4f} (trial {best_number})"
        return (f"[{'#' * filled}{'.' * (self.width - filled)}] {done}/{self.total} trials  best score "
                f"{best_text}  elapsed {self._clock(elapsed)}  left ~{self._clock(left)}")

    def update(self, study) -> None:
        """Redraw from the study's trials (any worker's)."""
        from optuna.trial import TrialState

        done = finished(study)
        complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
        best = max(complete, key=lambda t: t.value) if complete else None
        text = self.line(done, None if best is None else best.value, None if best is None else best.number)
        if self.tty:
            columns = shutil.get_terminal_size((120, 24)).columns
            text = text[:max(columns - 1, 20)]
            self.stream.write("\r" + text + " " * max(len(self.last) - len(text), 0))
        elif done != self.done or not self.last:
            self.stream.write(text + "\n")
        else:
            return
        self.stream.flush()
        self.done, self.last = done, text

    def close(self) -> None:
        """End the line on a TTY."""
        if self.tty and self.last:
            self.stream.write("\n")
            self.stream.flush()


def run_workers(settings: TrialSettings, prepared: Prepared, *, url: str, name: str, trials: int, workers: int = 1,
                shared: bool = False, progress: bool | TextIO = True,
                timeout: float | None = None):
    """Run the study until it holds ``trials`` finished trials, in ``workers`` processes (1: this one), or until
    ``timeout`` seconds have passed [s] (None: no limit): no trial starts after it, and the trials running then
    finish.

    The TPE sampler is seeded with ``settings.seed`` only for one worker on a study of its own (``shared``
    false): workers that share a study draw their own seeds, so they do not propose the same values.

    Returns:
        The study, loaded afresh from the storage.
    """
    import optuna

    shared = shared or workers > 1
    study = open_study(url, name, settings, prepared, seed=None if shared else settings.seed, shared=shared)
    remaining = trials - finished(study)
    bar = None
    if progress and remaining > 0:
        bar = TrialBar(trials, trials - remaining, stream=None if progress is True else progress, timeout=timeout)
        bar.update(study)
    args = (settings, url, name, trials, timeout)
    try:
        if remaining <= 0:
            pass
        elif workers == 1:
            _optimize(*args, remaining, None if shared else settings.seed, shared,
                      (lambda s, t: bar.update(s)) if bar is not None else None)
        else:
            ctx = multiprocessing.get_context("spawn")
            # exact shares: a worker's stop at the total cannot stop a trial another worker is running
            shares = [remaining // workers + (i < remaining % workers) for i in range(workers)]
            procs = [ctx.Process(target=_worker_main, args=(*args, share, None, True), daemon=False)
                     for share in shares if share > 0]
            for p in procs:
                p.start()
            try:
                while any(p.is_alive() for p in procs):
                    for p in procs:
                        p.join(timeout=1.0 / len(procs))
                    if bar is not None:
                        bar.update(study)
            finally:
                for p in procs:
                    if p.is_alive():
                        p.terminate()
                        p.join()
            failed = [p.exitcode for p in procs if p.exitcode]
            if failed:
                raise RuntimeError(f"--workers: {len(failed)} of {workers} worker processes failed "
                                   f"(exit codes {failed})")
    finally:
        if bar is not None:
            bar.update(study)
            bar.close()
    return optuna.load_study(study_name=name, storage=open_storage(url))


def write_best(study, prepared: Prepared, out: str | Path, *, settings: TrialSettings) -> Path:
    """Write the best trial as a complete task file at ``out`` and load it back (the check that it loads).

    A robot file found next to the original task only is written with its absolute path.
    """
    from wmppi.task import ROBOTS_DIR, load_task

    out = Path(out)
    best = study.best_trial
    data = apply_values(prepared.data, best.params, source=prepared.task.source)
    for robot in data.get("robots", []):
        urdf = robot.get("urdf")
        if isinstance(urdf, str) and not (out.parent / urdf).is_file() and not (ROBOTS_DIR / urdf).is_file():
            robot["urdf"] = str(prepared.task.resolve_urdf(urdf))
    attrs = best.user_attrs
    header = (f"# {prepared.task.name}, tuned by wmppi tune from {prepared.task.source}: study {study.study_name!r}, "
              f"trial {best.number} of {len(study.trials)}, score {best.value:.4f} "
              f"({attrs.get('successes')}/{attrs.get('episodes')} successes on poses {', '.join(prepared.poses)}, "
              f"seeds {settings.seed}..{settings.seed + settings.episodes - 1}).\n")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110))
    tmp.replace(out)
    load_task(out)
    return out


def best_values(study) -> dict[str, float]:
    """The best trial's parameters."""
    return dict(study.best_trial.params)

