"""The contact cost: each world's contact forces and penetrations on a group of shapes, added to its cost.

The objective's contact terms and the simulated world's forbidden-contact check launch these on a
:class:`wmppi.simulator.Simulator` (whose ``launch_contact_*`` methods call them): the rows of the simulator's
contact buffer whose shapes carry a group's bit (``Simulator.contact_group``), with the solver's contact forces
of the last substep where it reports them (XPBD, MuJoCo) and the rows' signed gaps.
"""

from __future__ import annotations

import newton
import numpy as np
import warp as wp

from wmppi.kernels import costs as cost_kernels

__all__ = ["launch_contact_cost", "launch_contact_measure", "launch_contact_force"]


def launch_contact_cost(sim, group_bit: int, costs: wp.array2d[float], column: int, *,
                        weight: float | wp.array = 1.0, weight_index: int = 0, margin: float = 0.0,
                        stiffness: float = 0.0, forces: bool = False, fresh_distance: bool = True) -> None:
    """Add ``weight * (|f| + stiffness * max(0, margin - d))`` over each world's contact rows on a group to
    ``costs[w, column]`` (``kernels.costs.cost_contact``).

    ``weight`` is a number or a device array read at ``weight_index`` when the kernel runs (a captured graph
    then uses whatever the host last wrote there).

    ``|f|`` is the solver's contact force of the last substep [N] when ``forces`` (see
    ``Simulator.has_contact_forces``); ``d`` the rows' signed gaps [m], recomputed from the current state when
    ``fresh_distance``. With ``stiffness`` the penalty contact stiffness [N/m] the penetration part is a
    penalty solver's contact force; with ``stiffness = 1`` the penetration depth [m].
    """
    if forces and sim.observables is None:
        raise RuntimeError(f"Simulator: solver {sim.solver_name} reports no contact forces; "
                           "use launch_contact_measure")
    c = sim.contacts
    if fresh_distance:
        newton.eval_rigid_contact_kinematics(sim.model, sim.state, c, out_distance=sim.contact_distance)
    force = sim.observables.contact_f if forces else sim._no_contact_force
    if not isinstance(weight, wp.array):
        weight, weight_index = _constant_weight(sim, float(weight)), 0
    wp.launch(cost_kernels.cost_contact, dim=c.rigid_contact_max,
              inputs=[c.rigid_contact_count, c.rigid_contact_shape0, c.rigid_contact_shape1,
                      sim.contact_distance, force, sim.model.shape_world, sim.shape_groups, group_bit, margin,
                      stiffness, weight, weight_index, column, costs], device=sim.device)


def _constant_weight(sim, value: float) -> wp.array:
    """A one-element device array on ``sim``'s device holding a constant weight, made once per value (a launch
    captured in a graph keeps reading it)."""
    cache = sim._constant_weights
    if value not in cache:
        cache[value] = wp.array(np.array([value], dtype=np.float32), device=sim.device)
    return cache[value]


def launch_contact_measure(sim, group_bit: int, out: wp.array[float], *, margin: float = 0.0,
                           stiffness: float = 1.0, fresh_distance: bool = True) -> None:
    """Add each world's ``stiffness * penetration`` beyond ``margin`` on a group to ``out`` (``(K,)``)."""
    launch_contact_cost(sim, group_bit, out.reshape((sim.world_count, 1)), 0, margin=margin, stiffness=stiffness,
                        fresh_distance=fresh_distance)


def launch_contact_force(sim, group_bit: int, out: wp.array[float], *, scale: float = 1.0) -> None:
    """Add each world's contact-force magnitude on a group, from the solver's observables [N], to ``out``.

    The force of the last substep. Raises if the solver has no contact-force observable
    (``Simulator.has_contact_forces``).
    """
    launch_contact_cost(sim, group_bit, out.reshape((sim.world_count, 1)), 0, weight=scale, forces=True,
                        fresh_distance=False)
