"""Newton's forward and inverse kinematics of every articulation, without compiling Newton's articulation module.

``newton.eval_fk`` and ``newton.eval_ik`` launch two of the eleven kernels of ``newton._src.sim.articulation``,
which Warp compiles whole, with every kernel's adjoint: after the narrow phase, the largest module of a cold start.
Outside a gradient tape nothing differentiates them, so :func:`eval_fk` and :func:`eval_ik` launch forward-only
copies (:mod:`wmppi.forward_kernels`) of the same two kernels with Newton's arguments: the same function, the
same results. A model or state that requires gradients, and CUDA's level-parallel FK kernel (a small module of its
own), keep Newton's functions.
"""

from __future__ import annotations

import newton
import warp as wp
from newton._src.sim import articulation

from wmppi.forward_kernels import forward_only

__all__ = ["eval_fk", "eval_ik"]


def _on_tape(model, state, joint_q, joint_qd) -> bool:
    return bool(model.requires_grad or joint_q.requires_grad or joint_qd.requires_grad
                or state.body_q.requires_grad or state.body_qd.requires_grad)


def eval_fk(model, joint_q: wp.array, joint_qd: wp.array, state) -> None:
    """``newton.eval_fk(model, joint_q, joint_qd, state)`` of every articulation and body: ``state.body_q`` and
    ``state.body_qd`` from the joint coordinates [m, rad] and velocities [m/s, rad/s]."""
    if _on_tape(model, state, joint_q, joint_qd) or articulation._fk_prefers_tiled(model):
        newton.eval_fk(model, joint_q, joint_qd, state)
        return
    if model.articulation_count == 0:
        return
    wp.launch(forward_only(articulation.eval_articulation_fk), dim=model.articulation_count,
              inputs=[model.articulation_start, model.articulation_end, model._fk_joint_order, model.articulation_count,
                      None, None, model.joint_articulation, joint_q, joint_qd, model.joint_q_start,
                      model.joint_qd_start, model.joint_type, model.joint_parent, model.joint_child, model.joint_X_p,
                      model.joint_X_c, model.joint_axis, model.joint_dof_dim, model.body_com, model.body_flags,
                      int(newton.BodyFlags.ALL), None],
              outputs=[state.body_q, state.body_qd], device=model.device,
              block_dim=16 if model.max_joints_per_articulation <= 4 else 8)  # Newton's choice


def eval_ik(model, state, joint_q: wp.array, joint_qd: wp.array) -> None:
    """``newton.eval_ik(model, state, joint_q, joint_qd)`` of every articulation: the joint coordinates and
    velocities from ``state.body_q`` and ``state.body_qd``."""
    if _on_tape(model, state, joint_q, joint_qd):
        newton.eval_ik(model, state, joint_q, joint_qd)
        return
    if model.articulation_count == 0:
        return
    wp.launch(forward_only(articulation.eval_articulation_ik),
              dim=(model.articulation_count, model.max_joints_per_articulation),
              inputs=[model.articulation_start, model.articulation_end, model.articulation_count, None, None,
                      state.body_q, state.body_qd, model.body_com, model.joint_type, model.joint_parent,
                      model.joint_child, model.joint_X_p, model.joint_X_c, model.joint_axis, model.joint_dof_dim,
                      model.joint_q_start, model.joint_qd_start, model.body_flags, int(newton.BodyFlags.ALL)],
              outputs=[joint_q, joint_qd], device=model.device)
