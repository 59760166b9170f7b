"""The summed Jacobi mode's solver iterations with each delta application folded into the next iteration's launch.

``FusedXPBD``'s Jacobi mode runs a solver iteration as the contact, joint and mimic solves (parallel graph
branches), then one launch that applies their summed deltas: two dependent nodes per iteration on a rollout's
critical path. :class:`FoldedIterations` runs the same arithmetic as one launch per iteration
(:func:`wmppi.kernels.xpbd_folded.folded_jacobi_iteration`) plus one per substep that applies the last deltas:
each solve applies the pending delta of a body where it reads the body, so the poses every solve sees, and the
poses the substep ends with, are the summed application's (``tests/test_folded_jacobi.py``). The price is
arithmetic: every read of a body repeats its application (two per joint and contact, four per mimic), which a
GPU hides and a CPU pays for.
"""

from __future__ import annotations

import warp as wp

from wmppi.kernels import xpbd_folded
from wmppi.kernels.xpbd import FoldedBodies, FoldedSlot
from wmppi.kernels.xpbd_folded import folded_jacobi_iteration

__all__ = ["FoldedIterations", "bodies_read", "solve_inputs", "zero_slot"]


def zero_slot(solver) -> FoldedSlot:
    """A slot of zero deltas (and contact counts, where ``solver`` weights its contacts) for ``solver``'s bodies."""
    n, d = solver.model.body_count, solver.model.device
    s = FoldedSlot()
    s.contact_deltas = wp.zeros(n, dtype=wp.spatial_vector, device=d)
    s.counts = wp.zeros(n, dtype=float, device=d) if solver.rigid_contact_con_weighting else None
    s.joint_deltas = wp.zeros(n, dtype=wp.spatial_vector, device=d)
    s.mimic_deltas = wp.zeros(n, dtype=wp.spatial_vector, device=d) if solver._has_joint_mimics else None
    return s


def bodies_read(solver, q, qd, deltas: FoldedSlot, pending: bool) -> FoldedBodies:
    """What the vendored solves read of ``solver``'s bodies: poses ``q``, ``qd``, their masses and ``deltas``, to
    be applied where they are read if ``pending``."""
    model = solver.model
    b = FoldedBodies()
    b.q, b.qd = q, qd
    b.com, b.inertia = model.body_com, model.body_inertia
    b.inv_m, b.inv_I = solver.body_inv_mass_effective, solver.body_inv_inertia_effective
    b.deltas, b.pending = deltas, int(pending)
    return b


def solve_inputs(solver, control, contacts, dt):
    """The inputs of the vendored joint, mimic and contact solves that stay fixed through a substep, in the order
    of the launches of :mod:`wmppi.kernels.xpbd_folded` and :mod:`wmppi.kernels.xpbd_world_blocks` (Newton's
    solves' inputs but the poses; no joint impulses). ``dt`` is the substep [s]."""
    model = solver.model
    return [model.body_flags, model.joint_type, model.joint_enabled, model.joint_parent, model.joint_child,
            model.joint_X_p, model.joint_X_c, model.joint_limit_lower, model.joint_limit_upper,
            model.joint_qd_start, model.joint_target_q_start, model.joint_dof_dim, model.joint_axis,
            control.joint_target_q, control.joint_target_qd, model.joint_target_ke, model.joint_target_kd,
            model.joint_mimic_joint, model.joint_mimic_coeffs, solver.joint_linear_compliance,
            solver.joint_angular_compliance, solver.joint_angular_relaxation, solver.joint_linear_relaxation,
            model.shape_body, contacts.rigid_contact_count, contacts.rigid_contact_point0,
            contacts.rigid_contact_point1, contacts.rigid_contact_surface_velocity,
            contacts.rigid_contact_offset0, contacts.rigid_contact_offset1, contacts.rigid_contact_normal,
            contacts.rigid_contact_margin0, contacts.rigid_contact_margin1, contacts.rigid_contact_shape0,
            contacts.rigid_contact_shape1, model.shape_material_mu, model.shape_material_mu_torsional,
            model.shape_material_mu_rolling, solver.rigid_contact_relaxation, dt, None]


class FoldedIterations:
    """The buffers and launches of the folded iterations of one ``FusedXPBD`` (in its Jacobi mode, with joints).

    Holds three slots of deltas and contact counts (an iteration adds to one, reads the previous and clears the
    next; all are zero between substeps), a second pose buffer, and two of per-iteration contact impulses.
    """

    def __init__(self, solver):
        self.solver = solver
        # Newton's module options for its XPBD kernels (its deterministic mode) hold for their folded copies too
        solver._set_module_options(solver._restitution_module_options, module=xpbd_folded)
        model = solver.model
        n, d = model.body_count, model.device
        self.slots = [zero_slot(solver) for _ in range(3)]
        self.q = wp.zeros(n, dtype=wp.transform, device=d)  # the second pose buffer
        self.qd = wp.zeros(n, dtype=wp.spatial_vector, device=d)
        self._impulses = None  # two per-iteration impulse buffers, sized by the contacts, where forces are asked

    def _impulse_buffers(self, rows):
        if self._impulses is None or self._impulses[0].shape[0] != rows:  # kept zero by the launch that reads them
            d = self.solver.model.device
            self._impulses = (wp.zeros(rows, dtype=wp.spatial_vector, device=d),
                              wp.zeros(rows, dtype=wp.spatial_vector, device=d))
        return self._impulses

    @staticmethod
    def _impulse_pair(impulses, i):
        """Launch ``i``'s per-iteration impulses and the previous launch's (None, None where forces are not asked)."""
        return (impulses[i % 2], impulses[(i - 1) % 2]) if impulses is not None else (None, None)

    def _bodies(self, q, qd, pending):
        """What a launch's solves read: poses ``q``, ``qd`` and the deltas of slot ``pending`` (None: none)."""
        return bodies_read(self.solver, q, qd, self.slots[0 if pending is None else pending], pending is not None)

    def run(self, state_out, control, contacts, contact_impulse, dt):
        """The solver iterations of one substep on ``state_out``'s bodies (integrated, not yet projected), ending
        with the projected poses in ``state_out``; ``contact_impulse`` (or None) accumulates the weighted contact
        impulses as the unfolded iterations do. ``dt`` is the substep [s]."""
        solver, model = self.solver, self.solver.model
        block = solver._block
        impulses = self._impulse_buffers(contacts.rigid_contact_max) if contact_impulse is not None else None
        joint_rows = model.joint_count
        mimic_rows = model.joint_count if solver._has_joint_mimics else 0
        contact_rows = contacts.rigid_contact_max
        dim = joint_rows + mimic_rows + contact_rows + model.body_count
        fixed = solve_inputs(solver, control, contacts, dt)
        poses = ((state_out.body_q, state_out.body_qd), (self.q, self.qd))  # iteration i >= 1 reads poses[(i-1)%2]
        iterations = solver.iterations
        for i in range(iterations + 1):
            solve = i < iterations
            read = poses[(i - 1) % 2] if i else poses[0]
            write = poses[i % 2] if solve else poses[0]  # the last launch ends in state_out
            wp.launch(folded_jacobi_iteration, dim=dim, block_dim=block, device=model.device,
                      inputs=[self._bodies(*read, (i - 1) % 3 if i else None), int(solve), joint_rows, mimic_rows,
                              contact_rows, *fixed],
                      outputs=[self.slots[i % 3], self.slots[(i + 1) % 3], *self._impulse_pair(impulses, i),
                               contact_impulse, *write])
        last = self.slots[(iterations - 1) % 3]
        if contact_impulse is not None and last.counts is not None:  # the last launch read them for the impulses
            last.counts.zero_()
