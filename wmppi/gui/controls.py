"""The page's controls, generated from the task's configuration classes: each control is a field of a dataclass
(:class:`~wmppi.config.MPPIConfig`, :class:`~wmppi.task.TermConfig`, :class:`~wmppi.actors.ControlConfig`,
:class:`~wmppi.task.TaskConfig`, :class:`~wmppi.task.SimulationConfig`), its name, default, unit and bounds read from
the field and its class docstring, and whether it is live from the field's metadata (:data:`wmppi.config.LIVE`).

A control is addressed by its path in the task document (``objective.1.weight``, ``robots.0.controls.2.noise_sigma``,
``mppi.eta_lower``, ``discount``, ``simulation.solver``); :mod:`wmppi.gui.task_document` applies a value there and
validates the whole task with the task file's own rules.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import typing
from typing import Any

from wmppi.actors import ControlConfig
from wmppi.config import BETA_RULES, NOISE_KINDS, MPPIConfig
from wmppi.simulation_config import SOLVERS, SimulationConfig
from wmppi.task import TaskConfig, TermConfig

__all__ = ["Control", "field_docs", "task_controls", "REBUILD_MPPI_FIELDS"]

REBUILD_MPPI_FIELDS = ("samples", "horizon", "n_knots", "spline_degree", "noise", "beta_rule", "bisection_steps")
"""The MPPI options offered with an "apply" (a new planner): K, T and the noise's shape and the beta rule."""

_CHOICES = {(MPPIConfig, "noise"): NOISE_KINDS, (MPPIConfig, "beta_rule"): BETA_RULES,
            (SimulationConfig, "solver"): SOLVERS}
_NUMBER = r"(-?\d+(?:\.\d*)?(?:e-?\d+)?)"


@dataclasses.dataclass(frozen=True)
class Control:
    """One control of the page.

    Attributes:
        key: the field's path in the task document (dotted; list items by index).
        label: what the page shows.
        folder: the page's folder it goes in.
        kind: ``float``, ``int`` or ``choice``.
        value: the task's current value.
        doc: the field's docstring line.
        unit: the unit from the docstring (the first ``[...]``), or None.
        lower, upper: bounds from the docstring (``in (0, 1]``, ``>= 1``, ``> 0``), or None.
        lower_open, upper_open: whether the bound itself is excluded.
        choices: the values of a ``choice``.
        live: the planner takes it between iterations (else it needs "apply", a new planner).
    """

    key: str
    label: str
    folder: str
    kind: str
    value: Any
    doc: str
    unit: str | None = None
    lower: float | None = None
    upper: float | None = None
    lower_open: bool = False
    upper_open: bool = False
    choices: tuple = ()
    live: bool = False


def field_docs(cls) -> dict[str, str]:
    """Each field's description from the ``Attributes:`` section of ``cls``'s docstring (continuation lines joined)."""
    doc = inspect.getdoc(cls) or ""
    out, name, in_attributes = {}, None, False
    for line in doc.splitlines():
        if line.strip() == "Attributes:":
            in_attributes = True
            continue
        if not in_attributes:
            continue
        m = re.match(r"^    (\w+): (.*)$", line)
        if m:
            name = m.group(1)
            out[name] = m.group(2).strip()
        elif line.startswith("        ") and name is not None:
            out[name] += " " + line.strip()
        elif line.strip():
            break
    return out


def _bounds(doc: str) -> dict:
    """Numeric bounds stated in a field's description."""
    m = re.search(rf"in ([(\[]){_NUMBER}, {_NUMBER}([)\]])", doc)
    if m:
        return {"lower": float(m.group(2)), "upper": float(m.group(3)), "lower_open": m.group(1) == "(",
                "upper_open": m.group(4) == ")"}
    m = re.search(rf"(>=|>) {_NUMBER}(?![\w.])", doc)
    if m:
        return {"lower": float(m.group(2)), "lower_open": m.group(1) == ">"}
    return {}


def _unit(doc: str) -> str | None:
    m = re.search(r"\[([^\]]+)\]", doc)
    return m.group(1) if m else None


def _control(cls, name: str, key: str, label: str, folder: str, value) -> Control:
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    doc = field_docs(cls).get(name, "")
    hint = typing.get_type_hints(cls)[name]
    choices = _CHOICES.get((cls, name), ())
    if choices:
        kind = "choice"
    elif hint is int:
        kind = "int"
    else:
        kind = "float"
    return Control(key=key, label=label, folder=folder, kind=kind, value=value, doc=doc, unit=_unit(doc),
                   choices=tuple(choices), live=bool(f.metadata.get("live")), **_bounds(doc))


def _term_label(term: TermConfig) -> str:
    about = term.actor or ", ".join(term.actors)
    return f"{term.type} ({about}{' -> ' + term.target if term.target else ''})" if about else term.type


def task_controls(task: TaskConfig) -> list[Control]:
    """Every control of ``task``: objective and terminal weights and term options, each control's noise sigma, the
    temperature (eta band, beta limits and step) and the discount (live); K, T, the noise's shape, the beta rule and
    the solver (with "apply")."""
    from wmppi.objective import TERMS

    out = []
    mppi = task.mppi_config()
    for section, terms in (("objective", task.objective), ("terminal", task.terminal)):
        for i, term in enumerate(terms):
            spec = TERMS[term.type]
            folder = f"{section.capitalize()}: {i} {_term_label(term)}"
            out.append(_control(TermConfig, "weight", f"{section}.{i}.weight", "weight", folder, term.weight))
            if spec.radius is not None:
                out.append(_control(TermConfig, "radius", f"{section}.{i}.radius", "radius", folder, term.radius))
            if spec.option == "yaw_symmetry":
                out.append(_control(TermConfig, "yaw_symmetry", f"{section}.{i}.yaw_symmetry", "yaw_symmetry", folder,
                                    term.yaw_symmetry))
    for j, c in enumerate(task.robot.controls):
        out.append(_control(ControlConfig, "noise_sigma", f"robots.0.controls.{j}.noise_sigma",
                            f"noise_sigma {c.joint}", "Noise", c.noise_sigma))
    for name in (f.name for f in dataclasses.fields(MPPIConfig) if f.metadata.get("live")):
        if name in ("noise_sigma", "gamma"):  # per control above; gamma is the task's discount below
            continue
        out.append(_control(MPPIConfig, name, f"mppi.{name}", name, "Temperature", getattr(mppi, name)))
    out.append(_control(TaskConfig, "discount", "discount", "discount (gamma)", "Temperature", task.discount))
    for name in REBUILD_MPPI_FIELDS:
        out.append(_control(MPPIConfig, name, f"mppi.{name}", name, "Rebuild (apply)", getattr(mppi, name)))
    out.append(_control(SimulationConfig, "solver", "simulation.solver", "solver", "Rebuild (apply)",
                        task.simulation.solver))
    return out
