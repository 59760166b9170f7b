"""Imports stay light (loading a task and importing the MPPI core load no Newton, each checked in a fresh
interpreter), and the float64 reference is independent of the library it checks."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

LIBRARY = Path(__file__).resolve().parent.parent / "wmppi"


def _loaded_modules(code: str) -> set[str]:
    """The names in ``sys.modules`` after ``code`` runs in a fresh interpreter."""
    script = f"{code}\nimport sys\nprint('\\n'.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return set(out.stdout.split())


@pytest.mark.parametrize("code", ['from wmppi.task import load_task; load_task("push_box")', "import wmppi.mppi",
                                  "import wmppi"])
def test_no_newton_is_imported(code):
    modules = _loaded_modules(code)
    assert "wmppi" in modules  # the code ran and the listing is real
    newton = sorted(m for m in modules if m == "newton" or m.startswith("newton."))
    assert not newton, f"{code!r} imported {newton[:5]}"


def test_loading_a_task_imports_no_algorithm_module():
    # the package's own import brings the Newton-free MPPI core (wmppi.MPPI), and the task's validation the
    # objective's term specs (wmppi.objective, which loads Newton only where a term is bound); nothing that builds
    # worlds
    modules = _loaded_modules('from wmppi.task import load_task; load_task("push_box")')
    assert "wmppi.task" in modules and "wmppi.refine_config" in modules
    algorithms = {"wmppi.refine", "wmppi.simulator", "wmppi.planner", "wmppi.sim_rollout",
                  "wmppi.fused_xpbd", "wmppi.world"}
    assert not algorithms & modules, sorted(algorithms & modules)


def _imported(path: Path) -> set[str]:
    """The modules a source file imports, at any depth of its code (lazy imports included)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_the_oracle_and_the_library_are_independent():
    # the float64 reference checks the library: it uses none of it, and the library does not use it
    ours = {m for m in _imported(LIBRARY / "reference.py") if m == "wmppi" or m.startswith("wmppi.")}
    assert not ours, f"the reference imports {sorted(ours)}"
    users = [p.name for p in sorted(LIBRARY.glob("*.py")) if p.name != "reference.py"
             and any(m == "wmppi.reference" or m.startswith("wmppi.reference.") for m in _imported(p))]
    assert not users, f"library modules importing the reference: {users}"
