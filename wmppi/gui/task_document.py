"""A task file's document edited value by value: each change is validated by loading the whole task with the task
file's own rules (:func:`wmppi.schema.from_mapping`), and the document saves as a task YAML that ``wmppi run``
reproduces."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml

from wmppi.config import ConfigError
from wmppi.schema import from_mapping, load_yaml
from wmppi.task import TASKS_DIR, TaskConfig, task_path

__all__ = ["TaskDocument"]

_XPBD_ONLY = ("jacobi_xpbd", "rollout_iterations", "block_dim", "fused_xpbd")


class TaskDocument:
    """The document of a task file (a shipped task's name or a YAML path), with the changes made so far.

    Args:
        name_or_path: the task.
        overrides: document paths and values applied (and validated) at the start, e.g. ``{"mppi.samples": 32}``.
    """

    def __init__(self, name_or_path: str | Path, overrides: dict[str, Any] | None = None):
        self.path = task_path(name_or_path)
        self.data = load_yaml(self.path)
        self.task = self._load(self.data)
        for key, value in (overrides or {}).items():
            self.set(key, value)

    def _load(self, data: dict) -> TaskConfig:
        data = dict(data, source=str(self.path), folder=str(self.path.resolve().parent))
        task = from_mapping(TaskConfig, data, str(self.path))
        for robot in task.robots:
            task.resolve_urdf(robot.urdf)
        return task

    def get(self, key: str) -> Any:
        """The document's value at ``key`` (dotted path; list items by index)."""
        node = self.data
        for part in key.split("."):
            node = node[int(part)] if isinstance(node, list) else node.get(part) if isinstance(node, dict) else None
            if node is None:
                return None
        return node

    def set(self, key: str, value: Any) -> TaskConfig:
        """Put ``value`` at ``key`` and return the task it makes; nothing changes if it is refused.

        Raises:
            ConfigError: the task refuses the value (the message names the file and the field).
        """
        data = copy.deepcopy(self.data)
        parts = key.split(".")
        node = data
        for part in parts[:-1]:
            if isinstance(node, list):
                node = node[int(part)]
            else:
                node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"{self.path}: field '{key}': not a field of the task")
        if key == "simulation.solver" and value != node.get("solver"):
            # another solver: its own defaults, not the previous solver's options
            node.pop("solver_options", None)
            for name in _XPBD_ONLY:
                node.pop(name, None)
        node[parts[-1]] = value
        task = self._load(data)
        self.data, self.task = data, task
        return task

    def yaml_text(self) -> str:
        """The document as a task YAML (robot files found through the original folder keep working elsewhere)."""
        data = copy.deepcopy(self.data)
        folder = self.path.resolve().parent
        if folder != TASKS_DIR.resolve():
            for robot in data.get("robots", []):
                if isinstance(robot, dict) and "urdf" in robot and (folder / robot["urdf"]).is_file():
                    robot["urdf"] = str((folder / robot["urdf"]).resolve())
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)

    def save(self, path: str | Path) -> Path:
        """Write the task YAML to ``path`` (folders made); returns it."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"# {self.task.name}, tuned in wmppi gui from {self.path.name}\n" + self.yaml_text())
        return path
