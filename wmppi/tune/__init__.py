"""``wmppi tune``: search a task's cost weights, noise and eta band with Optuna (the ``tune`` extra).

- :mod:`wmppi.tune.space`: the search space from the task and its ``tune`` section (no Optuna needed);
- :mod:`wmppi.tune.trial`: a trial's episodes, score and pruning;
- :mod:`wmppi.tune.study`: storage, workers, the progress bar, the best trial's YAML and its confirmation;
- :mod:`wmppi.tune.cli`: the command's parser and body.
"""

__all__ = ["space", "trial", "study", "cli"]
