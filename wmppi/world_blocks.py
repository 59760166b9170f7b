"""The summed Jacobi mode's solver iterations of a substep in one launch, a block of threads a world.

``FusedXPBD``'s Jacobi mode runs each solver iteration as the contact, joint and mimic solves, then one launch
that applies their summed deltas: 24 to 36 dependent launches per substep for pick's 12 iterations, on a GPU
each costing its launch latency more than its arithmetic. Worlds share no body, so only one world's iterations
depend on each other. :class:`WorldBlockIterations` runs them all in one launch per substep
(:func:`wmppi.kernels.xpbd_world_blocks.world_block_iterations`): a block of ``lanes`` threads a world, the
phases of an iteration separated by the block's barrier, after one launch that lists each world's contact rows
(:func:`~wmppi.kernels.xpbd_world_blocks.group_contacts_by_world`). The arithmetic is the summed application's:
on a CPU (one thread a world) the same poses bit for bit, on a GPU to the order of atomic additions
(``tests/test_world_blocks.py``).

It needs every body and joint in a world (none global), each world's contiguous: Newton's layout for a model
replicated into worlds, as a planner's rollouts are.
"""

from __future__ import annotations

import math

import numpy as np
import warp as wp

from wmppi.folded_jacobi import bodies_read, solve_inputs, zero_slot
from wmppi.kernels import xpbd_world_blocks
from wmppi.kernels.xpbd_world_blocks import LANES, group_contacts_by_world, world_block_iterations

__all__ = ["WorldBlockIterations", "world_layout_problem"]


def world_layout_problem(model) -> str | None:
    """Why ``model`` cannot run a block a world, or None: a global body or joint, a world's bodies or joints not
    contiguous, a joint between worlds, or a shape on a body of a world that is not in that world."""
    if model.world_count < 1:
        return "the model has no worlds"
    body_world = model.body_world.numpy() if model.body_count else np.zeros(0, dtype=np.int32)
    for name, count in (("body", model.body_count), ("joint", model.joint_count)):
        if count == 0:
            continue
        worlds = getattr(model, f"{name}_world").numpy()
        if (worlds < 0).any():
            return f"{int((worlds < 0).sum())} {name}(s) are global (world -1)"
        if (np.diff(worlds) < 0).any():
            return f"the {name} worlds are not contiguous (world indices decrease)"
    if model.joint_count:
        joint_world = model.joint_world.numpy()
        for end in ("parent", "child"):
            bodies = getattr(model, f"joint_{end}").numpy()
            moving = bodies >= 0
            if (body_world[bodies[moving]] != joint_world[moving]).any():
                return f"a joint's {end} body is in another world"
    if model.shape_count:
        shape_body = model.shape_body.numpy()
        on_body = shape_body >= 0
        if (model.shape_world.numpy()[on_body] != body_world[shape_body[on_body]]).any():
            return "a shape is not in its body's world"
    return None


def list_capacity(rows: int, worlds: int) -> int:
    """Slots of each world's contact list: the rows spread evenly over the worlds (the collision pipeline's
    ``contacts_per_world`` where the task sets it)."""
    return max(1, math.ceil(rows / worlds))


class WorldBlockIterations:
    """The buffers and launches of the world-block iterations of one ``FusedXPBD`` (in its summed Jacobi mode).

    Raises:
        ValueError: the model's layout does not allow it (:func:`world_layout_problem`).
    """

    def __init__(self, solver):
        model = solver.model
        problem = solver._world_layout  # read when the solver was built: a step may be captured
        if problem is not None:
            raise ValueError(f"FusedXPBD.world_blocks: {problem}; a block a world needs every body and joint in a "
                             "world, each world's contiguous")
        self.solver = solver
        solver._set_module_options(solver._restitution_module_options, module=xpbd_world_blocks)
        d = model.device
        self.lanes = LANES if d.is_cuda else 1
        self.deltas = zero_slot(solver)  # kept zero between substeps by the launch that adds to it
        self.world_counts = wp.zeros(model.world_count, dtype=int, device=d)  # cleared by the launch that reads it
        self.world_rows = None  # (worlds, capacity), sized by the contacts
        self._impulses = None  # per-iteration impulses, sized by the contacts, where forces are asked

    def _sized(self, contacts, forces: bool):
        """The contact lists and (``forces``) per-iteration impulses for ``contacts``' row count."""
        model, rows = self.solver.model, contacts.rigid_contact_max
        capacity = list_capacity(rows, model.world_count)
        if self.world_rows is None or self.world_rows.shape[1] != capacity:
            self.world_rows = wp.zeros((model.world_count, capacity), dtype=int, device=model.device)
        if forces and (self._impulses is None or self._impulses.shape[0] != rows):  # kept zero by its reader
            self._impulses = wp.zeros(rows, dtype=wp.spatial_vector, device=model.device)
        return self._impulses if forces else None

    def run(self, state_out, control, contacts, contact_impulse, dt):
        """The solver iterations of one substep on ``state_out``'s bodies (integrated, not yet projected), in
        place; ``contact_impulse`` (or None) accumulates the weighted contact impulses as the separate iterations
        do. ``dt`` is the substep [s]."""
        solver, model = self.solver, self.solver.model
        impulses = self._sized(contacts, contact_impulse is not None)
        capacity = self.world_rows.shape[1]
        # both launches in blocks of ``lanes`` threads on CUDA: Warp builds a module once per block size, and
        # without block_dim it launches 256 threads a block; a thread a world on a CPU (Warp's default there)
        block = self.lanes if model.device.is_cuda else None
        wp.launch(group_contacts_by_world, dim=contacts.rigid_contact_max, block_dim=block,
                  device=model.device,
                  inputs=[contacts.rigid_contact_count, contacts.rigid_contact_shape0, contacts.rigid_contact_shape1,
                          model.shape_world, capacity],
                  outputs=[self.world_counts, self.world_rows])
        bodies = bodies_read(solver, state_out.body_q, state_out.body_qd, self.deltas, False)
        wp.launch(world_block_iterations, dim=model.world_count * self.lanes, block_dim=block,
                  device=model.device,
                  inputs=[bodies, solver.iterations, self.lanes, model.body_world_start, model.joint_world_start,
                          int(solver._has_joint_mimics), contacts.rigid_contact_max, capacity, self.world_counts,
                          self.world_rows, model.shape_world, *solve_inputs(solver, control, contacts, dt)],
                  outputs=[self.deltas, impulses, contact_impulse])
