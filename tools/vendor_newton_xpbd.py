"""Writes ``kernels/xpbd_folded_solves.py`` (Newton's XPBD constraint solves that read folded poses),
``kernels/xpbd_listed_mimics.py`` (Newton's mimic solve over a list of follower joints) and
``kernels/xpbd_lean.py`` (Newton's joint and listed mimic solves without the paths of joint types a model lacks).

    python tools/vendor_newton_xpbd.py            # (re)write the three files from the installed Newton
    python tools/vendor_newton_xpbd.py --check    # exit 1, with a diff, if a file is not what it would write

``FusedXPBD``'s folded Jacobi mode (``wmppi.kernels.xpbd_folded``) runs a solver iteration's contact, joint and
mimic solves and the previous iteration's delta application in one launch: each solve reads a body's pose as the
previous iteration's application would have left it (``folded_body``). Newton's solves read ``body_q[b]`` and
``body_qd[b]`` from arrays, so they are copied here from the installed Newton (Apache-2.0) with only those reads
changed, and made ``wp.func``s of the thread index. The edits below are the whole difference: every one must match
Newton's text exactly as often as stated, or this script stops, so a Newton release that changes these kernels is
caught here rather than copied wrongly. The test suite runs ``--check`` against the Newton version the file names.
"""

from __future__ import annotations

import argparse
import difflib
import inspect
import sys
from pathlib import Path

KERNELS = Path(__file__).resolve().parent.parent / "kernels"
TARGET = KERNELS / "xpbd_folded_solves.py"
LISTED_TARGET = KERNELS / "xpbd_listed_mimics.py"
LEAN_TARGET = KERNELS / "xpbd_lean.py"

# (Newton's module, its function, our name, [(old, new, times)]); old and new are exact text
JOINTS = ("newton._src.solvers.xpbd.kernels", "solve_body_joints", "solve_body_joints_folded", [
    ("@wp.kernel\ndef solve_body_joints(\n    body_q: wp.array[wp.transform],\n    body_qd: wp.array[wp.spatial_vector],\n",
     "@wp.func\ndef solve_body_joints_folded(\n    bodies: FoldedBodies,\n", 1),
    ("    joint_impulse: wp.array[wp.spatial_vector],\n):\n    tid = wp.tid()\n",
     "    joint_impulse: wp.array[wp.spatial_vector],\n    tid: int,\n):\n", 1),
    ("        pose_p = body_q[id_p]\n", "        pose_p, qd_p = folded_body(bodies, id_p, dt)\n", 1),
    ("body_qd[id_p]", "qd_p", 2),
    ("    pose_c = body_q[id_c]\n", "    pose_c, qd_c = folded_body(bodies, id_c, dt)\n", 1),
    ("body_qd[id_c]", "qd_c", 2),
])
CONTACTS = ("newton._src.solvers.xpbd.kernels", "_solve_body_contact_positions", "solve_body_contact_folded", [
    ("def _solve_body_contact_positions(\n    body_q: wp.array[wp.transform],\n    body_qd: wp.array[wp.spatial_vector],\n",
     "def solve_body_contact_folded(\n    bodies: FoldedBodies,\n", 1),
    ("    if body_a >= 0:\n        X_wb_a = body_q[body_a]\n    if body_b >= 0:\n        X_wb_b = body_q[body_b]\n",
     "    qd_a = wp.spatial_vector()\n    qd_b = wp.spatial_vector()\n"
     "    if body_a >= 0:\n        X_wb_a, qd_a = folded_body(bodies, body_a, dt)\n"
     "    if body_b >= 0:\n        X_wb_b, qd_b = folded_body(bodies, body_b, dt)\n"
     "    pose_a = X_wb_a\n    pose_b = X_wb_b\n", 1),
    ("body_q[body_a]", "pose_a", 1),
    ("body_q[body_b]", "pose_b", 1),
    ("body_qd[body_a]", "qd_a", 2),
    ("body_qd[body_b]", "qd_b", 2),
])
COORDINATE = ("newton._src.sim.joint_mimic", "eval_joint_mimic_coordinate", "eval_joint_mimic_coordinate_folded", [
    ("def eval_joint_mimic_coordinate(\n", "def eval_joint_mimic_coordinate_folded(\n", 1),
    ("    body_q: wp.array[wp.transform],\n", "    parent_pose: wp.transform,\n    child_pose: wp.transform,\n", 1),
    ("        pose_p = body_q[parent]\n", "        pose_p = parent_pose\n", 1),
    ("    pose_c = body_q[child]\n", "    pose_c = child_pose\n", 1),
])
MASS = ("newton._src.solvers.xpbd.kernels", "_joint_mimic_effective_mass", "joint_mimic_effective_mass_folded", [
    ("def _joint_mimic_effective_mass(\n", "def joint_mimic_effective_mass_folded(\n", 1),
    ("    body_q: wp.array[wp.transform],\n", "    pose: wp.transform,\n", 1),
    ("body_q[body]", "pose", 1),
])
_POSES = ("    # the four bodies' poses, folded once (a coordinate and an effective mass read them 6 times each)\n"
          "    pose_0 = wp.transform_identity()\n    pose_1 = wp.transform_identity()\n"
          "    pose_2 = wp.transform_identity()\n    pose_3 = wp.transform_identity()\n"
          "    unused = wp.spatial_vector()\n"
          "    if follower_parent >= 0:\n        pose_0, unused = folded_body(bodies, follower_parent, dt)\n"
          "    pose_1, unused = folded_body(bodies, follower_child, dt)\n"
          "    if reference_parent >= 0:\n        pose_2, unused = folded_body(bodies, reference_parent, dt)\n"
          "    pose_3, unused = folded_body(bodies, reference_child, dt)\n\n")
MIMICS = ("newton._src.solvers.xpbd.kernels", "solve_joint_mimics", "solve_joint_mimics_folded", [
    ('@wp.kernel(module="unique")\ndef solve_joint_mimics(\n    body_q: wp.array[wp.transform],\n',
     "@wp.func\ndef solve_joint_mimics_folded(\n    bodies: FoldedBodies,\n", 1),
    ("    joint_impulse: wp.array[wp.spatial_vector],\n):\n", "    joint_impulse: wp.array[wp.spatial_vector],\n    tid: int,\n):\n", 1),
    ("    follower = wp.tid()\n", "    follower = tid\n", 1),
    ("    for component in range(6):\n", _POSES + "    for component in range(6):\n", 1),
    ("eval_joint_mimic_coordinate(\n            follower,\n            component,\n            body_q,\n",
     "eval_joint_mimic_coordinate_folded(\n            follower,\n            component,\n            pose_0,\n"
     "            pose_1,\n", 1),
    ("eval_joint_mimic_coordinate(\n            reference,\n            component,\n            body_q,\n",
     "eval_joint_mimic_coordinate_folded(\n            reference,\n            component,\n            pose_2,\n"
     "            pose_3,\n", 1),
    ("_joint_mimic_effective_mass(body_0, gradient_0, body_q,", "joint_mimic_effective_mass_folded(body_0, gradient_0, pose_0,", 1),
    ("_joint_mimic_effective_mass(body_1, gradient_1, body_q,", "joint_mimic_effective_mass_folded(body_1, gradient_1, pose_1,", 1),
    ("_joint_mimic_effective_mass(body_2, gradient_2, body_q,", "joint_mimic_effective_mass_folded(body_2, gradient_2, pose_2,", 1),
    ("_joint_mimic_effective_mass(body_3, gradient_3, body_q,", "joint_mimic_effective_mass_folded(body_3, gradient_3, pose_3,", 1),
])

# Newton launches its mimic solve over every joint, and a thread returns unless its joint follows another: at
# K = 1024 pick has 14 joints a world and one follower, so 448 warps of a 255-register kernel run for 1024
# threads' work. The listed kernel runs one thread a follower: its thread tid solves joint mimic_joints[tid].
LISTED_MIMICS = ("newton._src.solvers.xpbd.kernels", "solve_joint_mimics", "solve_listed_joint_mimics", [
    ('@wp.kernel(module="unique")\ndef solve_joint_mimics(\n',
     "@wp.kernel\ndef solve_listed_joint_mimics(\n    mimic_joints: wp.array[int],\n", 1),
    ("    follower = wp.tid()\n", "    follower = mimic_joints[wp.tid()]\n", 1),
])

# The lean solves: Newton's kernels compiled without the code of joint types a model does not have. Each removed
# path sits under a condition on the joint's type; ``wp.static(False)`` in its place leaves its body out of the
# generated code, and every other line, so every other joint type's arithmetic, is Newton's. ``FusedXPBD`` launches
# them only for a model without those types (``lean_solves``): no DISTANCE joint and no D6 joint of two or three
# angular axes for the joint solve; followers and references that are all PRISMATIC or REVOLUTE (one coordinate
# each) for the mimic solve. On sm_90 the joint solve's machine code shrinks from 106 to 63 KiB and its
# local-memory spills (a 176-byte stack frame) vanish; the listed mimic solve's from 479 to 37 KiB and 255 to 80
# registers.
LEAN_JOINTS = ("newton._src.solvers.xpbd.kernels", "solve_body_joints", "solve_lean_body_joints", [
    ("@wp.kernel\ndef solve_body_joints(\n", "@wp.kernel\ndef solve_lean_body_joints(\n", 1),
    ("    if type == JointType.DISTANCE:\n", "    if wp.static(False):  # DISTANCE: not in a lean model\n", 1),
    ("    if type == JointType.D6 and ang_axis_count >= 2:\n",
     "    if wp.static(False):  # D6 of two or three angular axes: not in a lean model\n", 1),
])
LEAN_COORDINATE = ("newton._src.sim.joint_mimic", "eval_joint_mimic_coordinate", "eval_single_mimic_coordinate", [
    ("def eval_joint_mimic_coordinate(\n", "def eval_single_mimic_coordinate(\n", 1),
    ("    elif type == JointType.D6:\n", "    elif wp.static(False):  # D6: not in a lean model\n", 1),
])
# the listed mimic solve's edits (its name replaced), then one coordinate a follower
LEAN_MIMICS = ("newton._src.solvers.xpbd.kernels", "solve_joint_mimics", "solve_lean_listed_mimics", [
    *((old, new.replace(LISTED_MIMICS[2], "solve_lean_listed_mimics"), times) for old, new, times in LISTED_MIMICS[3]),
    ("    for component in range(6):\n        if component >= coordinate_count:\n            continue\n",
     "    for component in range(1):  # a lean model's followers have one coordinate (coordinate_count 1)\n", 1),
    ("eval_joint_mimic_coordinate(\n", "eval_single_mimic_coordinate(\n", 2),
])

LEAN_HEADER = '''"""Newton {version}'s XPBD joint and listed mimic solves without the code of joint types a model lacks.

GENERATED by ``tools/vendor_newton_xpbd.py`` from the installed Newton {version} (Apache-2.0, Copyright (c) 2025
The Newton Developers); do not edit by hand. The functions below are Newton's ``solve_body_joints``,
``eval_joint_mimic_coordinate`` and ``solve_joint_mimics``, line for line, except for the edits that script lists:
the paths of DISTANCE joints and of D6 joints of two or three angular axes are left out at compile time
(``wp.static(False)``), and the mimic solve takes the list of follower joints (as ``xpbd_listed_mimics``) and
solves one coordinate a follower. Every other joint type's arithmetic is Newton's. ``wmppi.fused_xpbd.FusedXPBD``
launches them for models without those joint types (``lean_solves``).
"""

import warp as wp
from newton._src.math import vec_max, vec_min  # noqa: F401  (the solves call them)
from newton._src.sim import JointType  # noqa: F401
from newton._src.sim.articulation import eval_angular_coordinates  # noqa: F401
from newton._src.solvers.xpbd.kernels import (  # noqa: F401
    _joint_mimic_effective_mass,
    compute_angular_correction,
    compute_positional_correction,
    update_joint_axis_limits,
    update_joint_axis_weighted_target,
)

wp.set_module_options({{"enable_backward": False}})  # a differentiable model steps Newton's own kernels

NEWTON_VERSION = "{version}"
'''

LISTED_HEADER = '''"""Newton {version}'s XPBD mimic solve, one thread a follower joint.

GENERATED by ``tools/vendor_newton_xpbd.py`` from the installed Newton {version} (Apache-2.0, Copyright (c) 2025
The Newton Developers); do not edit by hand. The kernel below is Newton's ``solve_joint_mimics``, line for line,
except for the edits that script lists: it takes the list of follower joints (``mimic_joints``) and its thread
``tid`` solves joint ``mimic_joints[tid]``, where Newton's runs a thread for every joint. A follower's arithmetic
is Newton's. ``wmppi.fused_xpbd.FusedXPBD`` launches it (``listed_mimics``).
"""

import warp as wp
from newton._src.sim import JointType  # noqa: F401  (the solve calls them)
from newton._src.sim.joint_mimic import eval_joint_mimic_coordinate  # noqa: F401
from newton._src.solvers.xpbd.kernels import _joint_mimic_effective_mass  # noqa: F401

wp.set_module_options({{"enable_backward": False}})  # a differentiable model steps Newton's own kernel

NEWTON_VERSION = "{version}"
'''

HEADER = '''"""Newton {version}'s XPBD constraint solves, reading each body's pose through ``folded_body``.

GENERATED by ``tools/vendor_newton_xpbd.py`` from the installed Newton {version} (Apache-2.0, Copyright (c) 2025
The Newton Developers); do not edit by hand. Each function below is Newton's, line for line, except for the edits
that script lists: the body poses and velocities come from ``folded_body(bodies, b, dt)`` instead of
``body_q[b]`` and ``body_qd[b]``, the kernels are ``wp.func``s of the thread index ``tid``, and the mimic solve
folds its four bodies' poses once before its loop. ``wmppi.kernels.xpbd_folded`` launches them.
"""

import warp as wp
from newton._src.math import velocity_at_point, vec_max, vec_min  # noqa: F401  (the solves call them)
from newton._src.sim import BodyFlags, JointType  # noqa: F401
from newton._src.sim.articulation import eval_angular_coordinates  # noqa: F401
from newton._src.sim.contacts import contact_surface_point, contact_surface_separation  # noqa: F401
from newton._src.solvers.xpbd.kernels import (  # noqa: F401
    compute_angular_correction,
    compute_angular_correction_3d,
    compute_contact_constraint_delta,
    compute_linear_correction_3d,
    compute_positional_correction,
    update_joint_axis_limits,
    update_joint_axis_weighted_target,
)

from wmppi.kernels.xpbd import FoldedBodies, folded_body  # noqa: F401

NEWTON_VERSION = "{version}"
'''


def vendored(spec, forbidden=("body_q[", "body_qd[", "wp.tid()")) -> str:
    """One function's text: Newton's source with ``spec``'s edits, each checked to match as often as stated, and
    none of ``forbidden`` left."""
    import importlib

    module, name, ours, edits = spec
    text = inspect.getsource(getattr(importlib.import_module(module), name).func)  # with its decorator
    for old, new, times in edits:
        found = text.count(old)
        if found != times:
            raise SystemExit(f"vendor_newton_xpbd: {module}.{name}: {old!r} occurs {found} times, expected {times}: "
                             f"Newton changed; review the edits")
        text = text.replace(old, new)
    for left in forbidden:
        if left in text:
            raise SystemExit(f"vendor_newton_xpbd: {ours}: {left!r} is left after the edits")
    return text


def generate() -> str:
    """The text of ``TARGET``."""
    import newton

    parts = [HEADER.format(version=newton.__version__)]
    for spec in (MASS, COORDINATE, MIMICS, JOINTS, CONTACTS):
        parts.append("\n\n" + vendored(spec))
    return "".join(parts).rstrip() + "\n"


def generate_listed() -> str:
    """The text of ``LISTED_TARGET``."""
    import newton

    return (LISTED_HEADER.format(version=newton.__version__) + "\n\n"
            + vendored(LISTED_MIMICS, forbidden=("wp.tid()\n",))).rstrip() + "\n"


def generate_lean() -> str:
    """The text of ``LEAN_TARGET``."""
    import newton

    parts = [LEAN_HEADER.format(version=newton.__version__)]
    for spec in (LEAN_JOINTS, LEAN_COORDINATE, LEAN_MIMICS):
        parts.append("\n\n" + vendored(spec, forbidden=("JointType.DISTANCE:", "ang_axis_count >= 2:")))
    return "".join(parts).rstrip() + "\n"


def targets() -> dict:
    """Each generated file and its text."""
    return {TARGET: generate(), LISTED_TARGET: generate_listed(), LEAN_TARGET: generate_lean()}


def check() -> str:
    """The diff between the generated files and what this script writes ("" when they agree)."""
    diffs = []
    for path, want in targets().items():
        have = path.read_text() if path.exists() else ""
        diffs.append("".join(difflib.unified_diff(have.splitlines(True), want.splitlines(True), str(path),
                                                  "generated")))
    return "".join(diffs)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    args = parser.parse_args(argv)
    if args.check:
        diff = check()
        sys.stdout.write(diff or f"{TARGET.name}, {LISTED_TARGET.name}, {LEAN_TARGET.name}: up to date\n")
        return 1 if diff else 0
    for path, text in targets().items():
        path.write_text(text)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
