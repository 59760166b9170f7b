"""Newton's XPBD step with fewer graph nodes: the same arithmetic, the accumulators cleared where they are read.

A rollout on the GPU is bound by the number of graph nodes, not by arithmetic (``benchmarks/profile_iteration.py``
measures the cost of a node, whatever it does: ``benchmarks/RESULTS.md``). Newton 1.8's ``SolverXPBD.step`` spends seven
nodes on every solver iteration of a rigid-body scene: a memset of the body deltas, a memset of the contact
counts, the contact solve, the delta application, a second memset of the deltas, the joint solve and a second
application. It also allocates and zeroes the deltas, the contact counts and a copy of the body forces on every
step. :class:`FusedXPBD` keeps those buffers for the solver's life and clears the deltas and the counts inside
the kernel that applies them (:func:`wmppi.kernels.xpbd.apply_body_deltas_and_clear`), so an iteration is four
nodes: contact solve, apply, joint solve, apply (five where joints mimic others: Newton's mimic solve writes the
same deltas before they are applied). Where contact forces are observed, the per-iteration impulses are
cleared by the kernel that accumulates them (no memset per iteration). A step also skips what cannot change the
result: the joint-force launch and its copy of ``body_f`` where the caller promises zero joint forces
(``joint_forces=False``), and the kinematic-state copy where the model has no kinematic body. Every other launch
keeps Newton's kernel and inputs, in Newton's order, so the states it produces are those of ``SolverXPBD``
(``tests/test_fused_xpbd.py`` checks this).

``jacobi=True`` (``simulation.xpbd.jacobi``, for the rollouts only) is another solver: the contact, joint and mimic
solves of an iteration read the same poses and write their own deltas, which one launch applies as one summed
delta, so a captured graph runs the three solves as parallel branches (``tests/test_jacobi_xpbd.py``).

The joint and mimic solves are Newton's kernels, launched as Newton launches them, or (``listed_mimics``,
``lean_solves``) copies of them written by ``tools/vendor_newton_xpbd.py`` that run a thread a mimic follower and
leave out at compile time the code of joint types the model lacks: the same arithmetic in less machine code.

It covers what wmppi's scenes use: rigid bodies, joints, rigid contacts and the contact-force observable. A model
or a call outside that (particles, springs, tendons, restitution, gradients, ``body_parent_f``)
takes Newton's own step.
"""

from __future__ import annotations

import newton
import numpy as np
import warp as wp
from newton._src.solvers.xpbd.kernels import (  # Newton's kernels, launched with Newton's inputs
    apply_joint_forces,
    convert_contact_impulse_to_force,
    solve_body_contact_positions,
    solve_body_joints,
    solve_joint_mimics,
)
from newton.solvers import SolverXPBD

from wmppi.config import is_block_dim
from wmppi.forward_kernels import forward_only
from wmppi.kernels.xpbd import (
    accumulate_weighted_contact_impulse_and_clear,
    apply_body_deltas_and_clear,
    apply_contact_and_joint_deltas_and_clear,
)
from wmppi.kernels.xpbd_lean import solve_lean_body_joints, solve_lean_listed_mimics
from wmppi.kernels.xpbd_listed_mimics import solve_listed_joint_mimics
from wmppi.simulation_config import XPBDConfig

__all__ = ["FusedXPBD", "check_block_dim"]

_DEFAULTS = XPBDConfig()  # the one place of the options' defaults (a task's simulation.xpbd)


def check_block_dim(value, where: str):
    """Raise ``ValueError`` naming ``where`` unless ``value`` is None or a multiple of 32 from 32 to 1024 (a CUDA
    block size, in threads)."""
    if value is not None and not is_block_dim(value):
        raise ValueError(f"{where}: must be None or a multiple of 32 from 32 to 1024, got {value!r}")


class FusedXPBD(SolverXPBD):
    """``newton.solvers.SolverXPBD`` with three fewer graph nodes per solver iteration (or, with ``jacobi``, a
    Jacobi variant whose solves run side by side).

    Every option is a keyword argument, kept by this solver alone (two solvers in one process may differ); the
    defaults are :class:`wmppi.simulation_config.XPBDConfig`'s, and the simulator passes a task's
    ``simulation.xpbd`` values explicitly.

    Args:
        model: The Newton model, as for ``SolverXPBD``.
        joint_forces: False promises that ``control.joint_f`` stays zero (no effort-controlled joint): the step
            then skips the copy of ``body_f`` and the joint-force launch, two nodes per step, as Newton's
            arithmetic with zero joint forces adds nothing.
        jacobi: each solver iteration solves the contacts and the joints (with their mimics) from the same poses
            and applies their summed deltas in one launch: a Jacobi step between the two blocks where Newton's is
            Gauss-Seidel (contacts, apply, joints, apply). Different arithmetic, and a different solver: on a
            CUDA device the three solves run as parallel branches of a captured graph (separate delta buffers,
            so the result does not depend on their order): two dependent nodes per iteration instead of four or
            five (three where contact forces are observed: their accumulation follows the contact solve). The
            application is in place, so no iteration count needs a copy at the end. For a planner's model; a
            scene without contacts or joints steps as without it, and so does a step that falls back to Newton's
            (gradients).
        block_dim: threads per block of the solver iteration's launches on a CUDA device (None: Warp's, 256;
            else a multiple of 32 from 32 to 1024; each value compiles Newton's XPBD kernels once more). A CPU
            ignores it. What is fastest depends on the launches' thread counts (K and the model) and the GPU.
        lean_solves: launch the joint and the listed mimic solves of :mod:`wmppi.kernels.xpbd_lean`, Newton's
            kernels compiled without the paths of joint types the model lacks, where it lacks them: no DISTANCE
            joint and no D6 joint of two or three angular axes (the joint solve); followers and references all
            PRISMATIC or REVOLUTE (the mimic solve, with ``listed_mimics``). The same arithmetic as Newton's, in
            less machine code (``benchmarks/kernel_resources.py``).
        listed_mimics: launch the mimic solve one thread a follower joint (:mod:`wmppi.kernels.xpbd_listed_mimics`,
            or its lean build, Newton's arithmetic), where Newton's kernel runs a thread for every joint and all
            but the followers return. The followers are listed from ``model.joint_mimic_joint`` here.
        **options: ``SolverXPBD``'s options (``iterations``, compliances, ...).

    The listed and lean solves are not for a differentiable model or Warp's deterministic mode, which step
    Newton's own kernels. What the model allows (its joint types, followers and kinematic flags) is read once,
    here: a step may be captured. ``lean_solves``, ``listed_mimics`` and ``block_dim`` stay attributes of this
    solver, read at each step (a captured graph keeps the values it was captured with).
    """

    def __init__(self, model, *, joint_forces: bool = True, jacobi: bool = _DEFAULTS.jacobi,
                 block_dim: int | None = _DEFAULTS.block_dim, lean_solves: bool = _DEFAULTS.lean_solves,
                 listed_mimics: bool = _DEFAULTS.listed_mimics, **options):
        super().__init__(model, **options)
        m = model
        check_block_dim(block_dim, "FusedXPBD(block_dim)")
        self.joint_forces = bool(joint_forces)
        self.jacobi = bool(jacobi)
        self.block_dim = block_dim
        self.lean_solves = bool(lean_solves)
        self.listed_mimics = bool(listed_mimics)
        self._kinematic = m.body_count > 0 and bool(
            (m.body_flags.numpy() & int(newton.BodyFlags.KINEMATIC)).any())
        self.fused = (m.body_count > 0 and m.particle_count == 0 and m.spring_count == 0 and m.edge_count == 0
                      and m.tet_count == 0 and m.tendon_segment_count == 0
                      and not self.enable_restitution)
        self._deltas = self._inv_weight = self._body_f = None
        if self.fused:
            with wp.ScopedDevice(model.device):  # kept zero between launches: the apply kernel clears what it reads
                self._deltas = wp.zeros(m.body_count, dtype=wp.spatial_vector)
                self._inv_weight = wp.zeros(m.body_count, dtype=float) if self.rigid_contact_con_weighting else None
                self._body_f = (wp.zeros(m.body_count, dtype=wp.spatial_vector)
                                if m.joint_count and self.joint_forces else None)
        self._impulses = None  # (total, per iteration), sized by the contacts, only while contact forces are asked
        self._block = None  # block_dim as the step in progress reads it
        # Newton's module options of this solver (its deterministic mode), which it sets on its XPBD and mimic
        # kernels alike
        self._deterministic = bool(self._restitution_module_options.get("deterministic"))
        # the follower joints, for the listed mimic solve, and whether the model's joints allow the lean joint and
        # mimic solves (read back here: a step may be captured)
        self._mimic_joints = None
        self._lean_joints = self._lean_mimics = False
        if self.fused and m.joint_count and not model.requires_grad and not self._deterministic:
            types, dims = m.joint_type.numpy(), m.joint_dof_dim.numpy()
            self._lean_joints = not ((types == int(newton.JointType.DISTANCE)).any()
                                     or ((types == int(newton.JointType.D6)) & (dims[:, 1] >= 2)).any())
            if self._has_joint_mimics:
                references = m.joint_mimic_joint.numpy()
                followers = np.flatnonzero(references >= 0).astype(np.int32)
                self._mimic_joints = wp.array(followers, dtype=int, device=model.device)
                one = (int(newton.JointType.PRISMATIC), int(newton.JointType.REVOLUTE))
                self._lean_mimics = bool(np.isin(types[np.concatenate([followers, references[followers]])], one).all())
        # Jacobi mode: the joints' and the mimics' deltas apart from the contacts', each solve on a CUDA stream of
        # its own (every buffer has one writer: deterministic mode does not matter)
        self._joint_deltas = self._mimic_deltas = None
        self._jacobi_streams = (None, None)  # (joints, mimics)
        if self.fused and self.jacobi and m.joint_count:
            with wp.ScopedDevice(model.device):
                self._joint_deltas = wp.zeros(m.body_count, dtype=wp.spatial_vector)
                self._mimic_deltas = wp.zeros(m.body_count, dtype=wp.spatial_vector) if self._has_joint_mimics else None
            if model.device.is_cuda and not model.requires_grad:
                self._jacobi_streams = (wp.Stream(model.device),
                                        wp.Stream(model.device) if self._has_joint_mimics else None)

    def _forward(self, kernel):
        """Newton's XPBD kernel without its adjoint, compiled alone with this solver's module options (the fused
        step never differentiates it, and launches only a few of the module's kernels)."""
        return forward_only(kernel, self._restitution_module_options)

    def _launch_block_dim(self):
        """The threads per block of the iteration's launches: ``block_dim`` on a CUDA device, Warp's default on
        a CPU (where it plays no part, and another value would compile Newton's kernels once more).

        Raises:
            ValueError: ``block_dim`` is neither None nor a multiple of 32 from 32 to 1024.
        """
        check_block_dim(self.block_dim, "FusedXPBD.block_dim")
        return self.block_dim if self.model.device.is_cuda else None

    def _contact_impulses(self, contacts):
        n = contacts.rigid_contact_max
        if self._impulses is None or self._impulses[0].shape[0] != n:
            # the per-iteration impulses are kept zero by the kernel that reads them
            self._impulses = (wp.zeros(n, dtype=wp.spatial_vector, device=self.model.device),
                              wp.zeros(n, dtype=wp.spatial_vector, device=self.model.device))
        return self._impulses

    def _apply_and_clear(self, state_in, state_out, dt, inv_weight):
        """Newton's ``_apply_body_deltas`` (the same ping-pong between the two states) with the fused kernel."""
        if self._body_delta_counter == 0:
            q, qd, new_q, new_qd = state_out.body_q, state_out.body_qd, state_in.body_q, state_in.body_qd
        else:
            q, qd, new_q, new_qd = state_in.body_q, state_in.body_qd, state_out.body_q, state_out.body_qd
        self._body_delta_counter = 1 - self._body_delta_counter
        wp.launch(apply_body_deltas_and_clear, dim=self.model.body_count, block_dim=self._block,
                  inputs=[*self._application_inputs(q, qd, inv_weight), dt], outputs=[new_q, new_qd],
                  device=self.model.device)
        return new_q, new_qd

    def _application_inputs(self, q, qd, inv_weight):
        """The inputs that both application kernels share: poses, masses, the contact deltas and their counts."""
        model = self.model
        return [q, qd, model.body_com, model.body_inertia, self.body_inv_mass_effective,
                self.body_inv_inertia_effective, self._deltas, inv_weight]

    def _apply_jacobi_and_clear(self, state_out, dt, inv_weight):
        """The Jacobi mode's application of the contact and the joint deltas, summed, in place in ``state_out``
        (each body's thread reads its own pose before it writes it; every solve has finished): no ping-pong, so
        an odd number of iterations ends in ``state_out`` too."""
        q, qd = state_out.body_q, state_out.body_qd
        wp.launch(apply_contact_and_joint_deltas_and_clear, dim=self.model.body_count, block_dim=self._block,
                  inputs=[*self._application_inputs(q, qd, inv_weight), self._joint_deltas, self._mimic_deltas,
                          dt],
                  outputs=[q, qd], device=self.model.device)
        return q, qd

    def _solve_contacts(self, body_q, body_qd, contacts, inv_weight, impulse_iter, impulse, dt):
        """Newton's contact solve into ``self._deltas`` (and the contact counts), then, where contact forces are
        observed, the iteration's impulses added to ``impulse``."""
        model, d = self.model, self.model.device
        wp.launch(self._forward(solve_body_contact_positions), dim=contacts.rigid_contact_max, block_dim=self._block,
                  inputs=[body_q, body_qd, model.body_flags, model.body_com, self.body_inv_mass_effective,
                          self.body_inv_inertia_effective, model.shape_body, contacts.rigid_contact_count,
                          contacts.rigid_contact_point0, contacts.rigid_contact_point1,
                          contacts.rigid_contact_surface_velocity, contacts.rigid_contact_offset0,
                          contacts.rigid_contact_offset1, contacts.rigid_contact_normal,
                          contacts.rigid_contact_margin0, contacts.rigid_contact_margin1,
                          contacts.rigid_contact_shape0, contacts.rigid_contact_shape1,
                          model.shape_material_mu, model.shape_material_mu_torsional,
                          model.shape_material_mu_rolling, self.rigid_contact_relaxation, dt],
                  outputs=[self._deltas, inv_weight, impulse_iter], device=d)
        if impulse_iter is not None:
            wp.launch(accumulate_weighted_contact_impulse_and_clear, dim=contacts.rigid_contact_max,
                      block_dim=self._block,
                      inputs=[contacts.rigid_contact_count, impulse_iter, contacts.rigid_contact_shape0,
                              contacts.rigid_contact_shape1, model.shape_body, inv_weight],
                      outputs=[impulse], device=d)

    def _solve_joints(self, body_q, body_qd, control, deltas, dt, stream):
        """Newton's joint solve, adding to ``deltas``, on ``stream`` (None: the current one): its lean build with
        ``lean_solves`` where the model allows it."""
        model = self.model
        kernel = solve_lean_body_joints if self.lean_solves and self._lean_joints else self._forward(solve_body_joints)
        wp.launch(kernel, dim=model.joint_count, stream=stream, block_dim=self._block,
                  inputs=[body_q, body_qd, model.body_com, self.body_inv_mass_effective,
                          self.body_inv_inertia_effective, model.joint_type, model.joint_enabled,
                          model.joint_parent, model.joint_child, model.joint_X_p, model.joint_X_c,
                          model.joint_limit_lower, model.joint_limit_upper, model.joint_qd_start,
                          model.joint_target_q_start, model.joint_dof_dim, model.joint_axis,
                          control.joint_target_q, control.joint_target_qd, model.joint_target_ke,
                          model.joint_target_kd, self.joint_linear_compliance, self.joint_angular_compliance,
                          self.joint_angular_relaxation, self.joint_linear_relaxation, dt],
                  outputs=[deltas, None], device=model.device)

    def _solve_mimics(self, body_q, deltas, dt, stream):
        """Newton's mimic solve, adding to ``deltas``, on ``stream`` (None: the current one): a thread a follower
        joint with ``listed_mimics`` (where the model allows it; its lean build with ``lean_solves`` where the model
        allows that too), else Newton's kernel, a thread a joint."""
        model = self.model
        listed = self.listed_mimics and self._mimic_joints is not None
        lean = listed and self.lean_solves and self._lean_mimics
        kernel, dim, leading = ((solve_lean_listed_mimics if lean else solve_listed_joint_mimics,
                                 self._mimic_joints.shape[0], [self._mimic_joints])
                                if listed else (self._forward(solve_joint_mimics), model.joint_count, []))
        wp.launch(kernel, dim=dim, stream=stream, block_dim=self._block,
                  inputs=[*leading, body_q, model.body_com, self.body_inv_mass_effective,
                          self.body_inv_inertia_effective, model.joint_type, model.joint_enabled,
                          model.joint_parent, model.joint_child, model.joint_X_p, model.joint_X_c,
                          model.joint_qd_start, model.joint_dof_dim, model.joint_axis,
                          model.joint_mimic_joint, model.joint_mimic_coeffs, self.joint_angular_relaxation,
                          self.joint_linear_relaxation, dt],
                  outputs=[deltas, None], device=model.device)

    def step(self, state_in, state_out, control, contacts, dt, *, observables=None, join=None):
        """Advance by ``dt`` [s]; see ``SolverXPBD.step``.

        ``join``: a CUDA stream still writing ``contacts`` and reading ``state_in``'s poses (the collision of this
        substep, see ``simulation.concurrent_collision``); the step waits for it after the bodies are integrated,
        before the first contact solve and the first delta application (which writes ``state_in.body_q``), and
        Newton's own step waits for it before it starts.
        """
        parent_f = observables is not None and observables.is_requested(self.ObservableKind.BODY_PARENT_F)
        if (not self.fused or state_in.requires_grad or parent_f or state_out.body_parent_f is not None
                or self._compute_body_velocity_from_position_delta):
            if join is not None:
                wp.get_stream(self.model.device).wait_stream(join)
            return super().step(state_in, state_out, control, contacts, dt, observables=observables)
        self._ensure_restitution_module_options()
        self._apply_module_options()
        self.validate_observables(observables, contacts)
        self._require_unreduced_contacts(contacts)
        self._particle_delta_counter = 0
        self._body_delta_counter = 0
        self._block = self._launch_block_dim()  # once per step
        model = self.model
        d = model.device
        contact_f = (observables.contact_f if observables is not None
                     and observables.is_requested(self.ObservableKind.CONTACT_F) else None)
        inv_weight = contact_impulse = contact_impulse_iter = None
        if contacts:
            if self.rigid_contact_con_weighting:
                inv_weight = self._inv_weight
            if contacts.force is not None or contact_f is not None:
                contact_impulse, contact_impulse_iter = self._contact_impulses(contacts)
                contact_impulse.zero_()
        if control is None:
            control = model.control(clone_variables=False)

        body_f = state_in.body_f
        if model.joint_count and self.joint_forces:  # joint_f into a copy of body_f, as Newton (state's body_f kept)
            body_f = self._body_f
            wp.copy(body_f, state_in.body_f)
            wp.launch(self._forward(apply_joint_forces), dim=model.joint_count,
                      inputs=[state_in.body_q, model.body_com, model.joint_type, model.joint_enabled,
                              model.joint_parent, model.joint_child, model.joint_X_p, model.joint_X_c,
                              model.joint_qd_start, model.joint_dof_dim, model.joint_axis, control.joint_f, dt],
                      outputs=[body_f, None], device=d)
        saved, state_in.body_f = state_in.body_f, body_f
        self.integrate_bodies(model, state_in, state_out, dt, self.angular_damping)
        state_in.body_f = saved

        if join is not None:  # the contacts are complete from here on
            wp.get_stream(d).wait_stream(join)
        body_q, body_qd = state_out.body_q, state_out.body_qd
        jacobi = self._joint_deltas is not None and contacts is not None
        sides = [side for side in self._jacobi_streams if side is not None] if jacobi else []
        main = wp.get_stream(d) if sides else None
        for _ in range(self.iterations):
            if jacobi:  # contacts, joints and mimics from the same poses, on three streams where there are streams
                for side in sides:  # fork
                    side.wait_stream(main)
                self._solve_joints(body_q, body_qd, control, self._joint_deltas, dt, self._jacobi_streams[0])
                if self._has_joint_mimics:
                    self._solve_mimics(body_q, self._mimic_deltas, dt, self._jacobi_streams[1])
                self._solve_contacts(body_q, body_qd, contacts, inv_weight, contact_impulse_iter, contact_impulse, dt)
                for side in sides:  # join
                    main.wait_stream(side)
                body_q, body_qd = self._apply_jacobi_and_clear(state_out, dt, inv_weight)
                continue
            if contacts is not None:
                self._solve_contacts(body_q, body_qd, contacts, inv_weight, contact_impulse_iter, contact_impulse, dt)
                body_q, body_qd = self._apply_and_clear(state_in, state_out, dt, inv_weight)
            if model.joint_count:
                self._solve_joints(body_q, body_qd, control, self._deltas, dt, None)
                if self._has_joint_mimics:  # into the same deltas, before they are applied (as Newton)
                    self._solve_mimics(body_q, self._deltas, dt, None)
                body_q, body_qd = self._apply_and_clear(state_in, state_out, dt, None)

        self._contact_impulse = contact_impulse
        self._contact_impulse_capacity = contacts.rigid_contact_max if contacts is not None else 0
        self._last_dt = dt
        if contact_f is not None:
            contact_f.zero_()
            if contact_impulse is not None and contacts is not None:
                wp.launch(self._forward(convert_contact_impulse_to_force), dim=contacts.rigid_contact_max,
                          inputs=[contacts.rigid_contact_count, contact_impulse, dt], outputs=[contact_f], device=d)
            if contacts is not None and contacts.force is not None and contacts.force.ptr != contact_f.ptr:
                wp.copy(contacts.force, contact_f, count=contacts.force.shape[0])
        if body_q.ptr != state_out.body_q.ptr:
            state_out.body_q.assign(body_q)
            state_out.body_qd.assign(body_qd)
        if self._kinematic:
            self.copy_kinematic_body_state(model, state_in, state_out)
