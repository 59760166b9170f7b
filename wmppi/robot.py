"""Robot descriptions from URDF files: joints, limits, links, forward kinematics and kinematic chains.

A :class:`RobotDescription` is built with `pytorch-kinematics <https://github.com/UM-ARM-Lab/pytorch_kinematics>`_
from a URDF file. It knows the URDF alone: the planar base joint that wmppi adds for an omnidirectional base
is not part of it. Poses are in the frame of the URDF's root link, lengths in metres, angles in radians.

``import wmppi.robot`` is light: torch and pytorch-kinematics are imported by :meth:`RobotDescription.from_urdf`.

Example:

    >>> robot = RobotDescription.from_urdf("robots/mobile_manipulator.urdf")
    >>> robot.chain("base", "panda_grasp")[:2]
    ('panda_joint1', 'panda_joint2')
    >>> lower, upper = robot.joint_limits
    >>> poses = robot.forward_kinematics((lower + upper) / 2)
    >>> poses["panda_grasp"].shape
    (4, 4)
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

__all__ = ["RobotDescription", "JointLimit", "read_joint_limits"]


@dataclasses.dataclass(frozen=True)
class _Link:
    parent: str | None  # parent link, None for the root
    joint: str | None  # joint from the parent, None for the root
    joint_type: str | None  # "revolute", "prismatic" or "fixed" (a continuous joint is "revolute")


class RobotDescription:
    """The kinematic description of one URDF robot.

    Build it with :meth:`from_urdf`. Actuated joints are the URDF's revolute, continuous and prismatic joints
    (a ``<mimic>`` joint counts as an independent joint); their order, the *chain order*, is the depth-first
    order of the kinematic tree from the root link, the order of the configuration vector ``q`` everywhere in
    this class.

    Attributes:
        source: the URDF file.
        name: the robot's name (the ``<robot name=...>`` attribute).
        root_link: the root link of the kinematic tree; the frame that poses are given in.
    """

    def __init__(self, source: Path, name: str, chain, links: dict[str, _Link]):
        self.source = source
        self.name = name
        self._chain = chain  # pytorch_kinematics.Chain, float64
        self._links = links
        self.root_link = next(n for n, link in links.items() if link.parent is None)
        self._joint_names = tuple(chain.get_joint_parameter_names())
        lower, upper = chain.get_joint_limits()
        self._lower = np.array([-math.inf if v is None else float(v) for v in lower], dtype=np.float64)
        self._upper = np.array([math.inf if v is None else float(v) for v in upper], dtype=np.float64)
        vel = chain.get_joint_velocity_limits()[1]
        self._velocity = np.array([math.inf if v is None else float(v) for v in vel], dtype=np.float64)
        eff = chain.get_joint_effort_limits()[1]
        self._effort = np.array([math.inf if v is None else float(v) for v in eff], dtype=np.float64)

    # ------------------------------------------------------------------------------------ building
    @classmethod
    def from_urdf(cls, path: str | Path) -> RobotDescription:
        """Read a URDF file.

        Args:
            path: the URDF file. Meshes it names are not loaded.

        Returns:
            The robot's description.

        Raises:
            ValueError: the file does not exist, or is not a valid URDF (the message names the file).
        """
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"{path}: URDF file not found")
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}: cannot read the URDF file: {e}") from e
        try:
            import pytorch_kinematics as pk
            import torch
            from pytorch_kinematics import frame as pk_frame
            from pytorch_kinematics.urdf_parser_py.urdf import URDF

            robot = URDF.from_xml_string(text.encode())  # bytes: the file may carry an encoding declaration
            links = _link_tree(robot)
            if robot.joints:
                chain = pk.build_chain_from_urdf(text.encode())
            else:  # pytorch-kinematics needs a joint to find the root: build the one-link chain here
                root = next(iter(links))
                root_frame = pk_frame.Frame(root)
                root_frame.joint = pk_frame.Joint()
                root_frame.link = pk_frame.Link(root)
                chain = pk.chain.Chain(root_frame)
            chain = chain.to(dtype=torch.float64)
        except ValueError as e:
            raise ValueError(f"{path}: not a valid URDF: {e}") from e
        except Exception as e:  # lxml syntax errors, KeyError for an unknown link, AssertionError, ...
            raise ValueError(f"{path}: not a valid URDF: {type(e).__name__}: {e}") from e
        return cls(path, str(robot.name), chain, links)

    # ------------------------------------------------------------------------------------ properties
    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints, in chain order."""
        return self._joint_names

    @property
    def dof(self) -> int:
        """The number of actuated joints."""
        return len(self._joint_names)

    @property
    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Position limits ``(lower, upper)`` of the actuated joints, in chain order [rad or m].

        A continuous joint, or one without a ``<limit>``, has ``(-inf, inf)``.
        """
        return self._lower.copy(), self._upper.copy()

    @property
    def velocity_limits(self) -> np.ndarray:
        """Speed limits of the actuated joints, in chain order [rad/s or m/s]; ``inf`` where the URDF has none."""
        return self._velocity.copy()

    @property
    def effort_limits(self) -> np.ndarray:
        """Effort limits of the actuated joints, in chain order [N m or N]; ``inf`` where the URDF has none."""
        return self._effort.copy()

    @property
    def link_names(self) -> tuple[str, ...]:
        """Names of all links, the root first, depth first."""
        return tuple(self._chain.get_link_names())

    # ------------------------------------------------------------------------------------ kinematics
    def forward_kinematics(self, q) -> dict[str, np.ndarray]:
        """Poses of all links in the root link's frame.

        Args:
            q: joint positions in chain order [rad or m], shape ``(dof,)``, or a batch ``(batch, dof)``.

        Returns:
            For each link name, its homogeneous transform: shape ``(4, 4)``, or ``(batch, 4, 4)`` for a batch.

        Raises:
            ValueError: ``q`` has the wrong shape or is not finite.
        """
        import torch

        q = np.asarray(q, dtype=np.float64)
        batched = q.ndim == 2
        if q.ndim not in (1, 2) or q.shape[-1] != self.dof:
            raise ValueError(f"{self.name}: q must have shape ({self.dof},) or (batch, {self.dof}), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"{self.name}: q must be finite, got {q}")
        th = torch.as_tensor(np.atleast_2d(q), dtype=torch.float64)
        poses = self._chain.forward_kinematics(th)
        out = {}
        for link in self.link_names:
            m = poses[link].get_matrix().detach().cpu().numpy()
            out[link] = m if batched else m[0]
        return out

    def chain(self, root_link: str, tip_link: str, *, include_fixed: bool = False) -> tuple[str, ...]:
        """The joints on the kinematic chain from one link down to another.

        Args:
            root_link: the upper end of the chain.
            tip_link: the lower end; ``root_link`` must be one of its ancestors (or itself).
            include_fixed: list fixed joints too.

        Returns:
            Joint names from ``root_link`` to ``tip_link`` (actuated ones only, unless ``include_fixed``).

        Raises:
            ValueError: a link is unknown, or ``tip_link`` does not hang below ``root_link``.
        """
        for link in (root_link, tip_link):
            self._check_link(link)
        joints = []
        link = tip_link
        while link != root_link:
            node = self._links[link]
            if node.parent is None:
                raise ValueError(f"{self.source}: link {tip_link!r} is not below link {root_link!r}")
            if include_fixed or node.joint_type != "fixed":
                joints.append(node.joint)
            link = node.parent
        return tuple(reversed(joints))

    def fixed_ancestor(self, link: str) -> tuple[str, np.ndarray]:
        """The link that ``link`` is welded to, and the constant pose of ``link`` in its frame.

        Walks up through fixed joints: the result is the body that ``link`` is merged into when Newton collapses
        fixed joints (``add_urdf(..., collapse_fixed_joints=True)``), so that a frame such as an end-effector
        link can be followed on the merged body. A link whose own joint moves is its own fixed ancestor.

        Args:
            link: a link name.

        Returns:
            ``(ancestor, T)``: the ancestor's name and the 4x4 transform of ``link`` in the ancestor's frame.

        Raises:
            ValueError: the link is unknown.
        """
        self._check_link(link)
        ancestor = link
        while self._links[ancestor].parent is not None and self._links[ancestor].joint_type == "fixed":
            ancestor = self._links[ancestor].parent
        poses = self.forward_kinematics(np.zeros(self.dof))
        return ancestor, np.linalg.solve(poses[ancestor], poses[link])

    def _check_link(self, link: str):
        if link not in self._links:
            raise ValueError(f"{self.source}: no link {link!r} (links: {', '.join(self._links)})")

    def __repr__(self) -> str:
        return (f"RobotDescription({self.name!r}, {self.dof} joints, {len(self._links)} links, "
                f"from {str(self.source)!r})")


def _link_tree(robot) -> dict[str, _Link]:
    """Parent, joint and joint type of every link of a parsed URDF; the root first. Raises ValueError."""
    names = [link.name for link in robot.links]
    if not names:
        raise ValueError("no <link>")
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate link names: {sorted({n for n in names if names.count(n) > 1})}")
    parent: dict[str, tuple[str, str, str]] = {}
    for j in robot.joints:
        for end in (j.parent, j.child):
            if end not in names:
                raise ValueError(f"joint {j.name!r} names an unknown link {end!r}")
        if j.type not in ("revolute", "continuous", "prismatic", "fixed"):
            raise ValueError(f"joint {j.name!r}: unsupported type {j.type!r}")
        if j.child in parent:
            raise ValueError(f"link {j.child!r} is the child of two joints")
        kind = "revolute" if j.type == "continuous" else j.type
        parent[j.child] = (j.parent, j.name, kind)
    roots = [n for n in names if n not in parent]
    if len(roots) != 1:
        raise ValueError(f"the links must form one tree, found roots {roots}")
    tree = {roots[0]: _Link(None, None, None)}
    for n in names:  # a cycle would never reach the root
        seen, link = set(), n
        while link in parent:
            if link in seen:
                raise ValueError(f"kinematic loop through link {link!r}")
            seen.add(link)
            link = parent[link][0]
        if n in parent:
            tree[n] = _Link(*parent[n])
    return tree


@dataclasses.dataclass(frozen=True)
class JointLimit:
    """One URDF joint's type and ``<limit>``: position [rad or m], velocity [rad/s or m/s], effort [N m or N];
    ``inf`` where the URDF gives none (a continuous joint has no position limits)."""

    type: str
    lower: float
    upper: float
    velocity: float
    effort: float


def read_joint_limits(path: str | Path) -> dict[str, JointLimit]:
    """The joints of a URDF file by name, with their limits, read without building a kinematic chain (no torch):
    what :class:`RobotDescription`'s ``joint_limits``, ``velocity_limits`` and ``effort_limits`` give for its
    actuated joints, and the type of every joint (``fixed`` ones too). Reading a task file uses it."""
    import xml.etree.ElementTree as ET

    def number(element, name, default):
        value = None if element is None else element.get(name)
        return default if value is None else float(value)

    out = {}
    for joint in ET.parse(path).getroot().findall("joint"):
        kind = joint.get("type", "")
        limit = joint.find("limit")
        bounded = kind in ("revolute", "prismatic") and limit is not None
        out[joint.get("name")] = JointLimit(
            type=kind, lower=number(limit, "lower", 0.0) if bounded else -math.inf,
            upper=number(limit, "upper", 0.0) if bounded else math.inf,
            velocity=number(limit, "velocity", math.inf), effort=number(limit, "effort", math.inf))
    return out
