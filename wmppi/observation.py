"""Checks of an observed world state before it enters the planner: type, numbers, sizes and quaternions."""

from __future__ import annotations

import warnings

import numpy as np

from wmppi.config import finite32

__all__ = ["QUATERNION_REFUSE", "QUATERNION_WARN", "checked_state", "quaternion_slots"]

QUATERNION_WARN = 1.0e-4
"""An observed quaternion whose length differs from 1 by more than this is normalised with a warning (below
it, by float32 rounding, it is normalised silently)."""

QUATERNION_REFUSE = 0.1
"""An observed quaternion whose length differs from 1 by more than this is refused: it is not a rotation."""


def quaternion_slots(joint_types, q_starts, labels, *, free: int, ball: int) -> list[tuple[int, str]]:
    """``(first coordinate, joint label)`` of every quaternion in one world's ``joint_q``.

    ``joint_types``, ``q_starts`` and ``labels`` are one world's joints (Newton's ``joint_type``, ``joint_q_start``,
    ``joint_label``); a free joint holds ``(px, py, pz, qx, qy, qz, qw)``, a ball joint ``(qx, qy, qz, qw)``.
    """
    slots = []
    for kind, start, label in zip(joint_types, q_starts, labels, strict=False):
        if int(kind) == free:
            slots.append((int(start) + 3, str(label)))
        elif int(kind) == ball:
            slots.append((int(start), str(label)))
    return slots


def _numbers(value, argument: str, field: str, size: int, caller: str) -> np.ndarray:
    name = f"{argument}.{field}"
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{caller}: {name} must be an array of {size} numbers, got a string {value!r}")
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as e:  # ragged nesting
        raise ValueError(f"{caller}: {name} must be an array of {size} numbers, got {type(value).__name__}: {e}") \
            from None
    if array.dtype.kind not in "iuf":
        raise ValueError(f"{caller}: {name} must hold numbers, got {array.dtype} values "
                         f"{array.reshape(-1)[:4].tolist()}")
    if array.ndim != 1 or array.shape[0] != size:
        raise ValueError(f"{caller}: {name} must be a flat array of {size} entries, got shape {array.shape}")
    array = array.astype(np.float64)
    bad = np.flatnonzero(~finite32(array))
    if bad.size:
        raise ValueError(f"{caller}: {argument} holds NaN or infinite values at "
                         f"{', '.join(f'{field}[{i}]' for i in bad)} (or values beyond float32's range)")
    return array


def checked_state(state, *, coords: int, dofs: int, quaternions=(), caller: str = "Planner.compute_action",
                  argument: str = "world_state") -> tuple[np.ndarray, np.ndarray]:
    """``(joint_q, joint_qd)`` of an observed state, checked; every error is a ``ValueError`` naming ``argument``.

    Args:
        state: an object with ``joint_q`` (``coords`` entries) and ``joint_qd`` (``dofs`` entries), such as
            :class:`wmppi.simulator.WorldState`; anything else (None, an array, a tuple, a dict) is refused.
        coords: entries of ``joint_q``.
        dofs: entries of ``joint_qd``.
        quaternions: ``(first coordinate, joint label)`` of each quaternion of ``joint_q`` (xyzw).
        caller: who checks, named first in the messages.
        argument: the argument's name in the messages.

    Returns:
        Float64 copies; a quaternion of a length near 1 is normalised (with a ``RuntimeWarning`` beyond
        :data:`QUATERNION_WARN`), a zero one or one off unit length by more than :data:`QUATERNION_REFUSE` is refused.
    """
    if not (hasattr(state, "joint_q") and hasattr(state, "joint_qd")) or isinstance(state, (dict, tuple, list)):
        raise ValueError(f"{caller}: {argument} must be a WorldState (joint_q, joint_qd), got "
                         f"{'None' if state is None else type(state).__name__}")
    q = _numbers(state.joint_q, argument, "joint_q", coords, caller)
    qd = _numbers(state.joint_qd, argument, "joint_qd", dofs, caller)
    for start, label in quaternions:
        quat = q[start:start + 4]
        norm = float(np.linalg.norm(quat))
        where = f"{argument}.joint_q[{start}:{start + 4}] (the quaternion xyzw of {label!r})"
        if norm == 0.0:
            raise ValueError(f"{caller}: {where} is all zeros: not a rotation")
        if abs(norm - 1.0) > QUATERNION_REFUSE:
            raise ValueError(f"{caller}: {where} has length {norm:.6g}, not 1 (more than {QUATERNION_REFUSE:g} off): "
                             f"not a rotation; normalise it")
        if abs(norm - 1.0) > QUATERNION_WARN:
            warnings.warn(f"{caller}: {where} has length {norm:.6g}, not 1: normalised", RuntimeWarning,
                          stacklevel=3)
        q[start:start + 4] = quat / norm
    return q, qd
