"""Actor configuration: robots from URDF, primitive objects, static obstacles and the goal marker.

Frames and units: world frame Z up, positions [m], yaw about +Z [rad], masses [kg]; quaternions are
Newton's ``(x, y, z, w)`` everywhere in wmppi.
"""

from __future__ import annotations

import dataclasses

from wmppi.config import LIVE
from wmppi.schema import check

__all__ = [
    "RandomizeConfig",
    "ControlConfig",
    "DifferentialConfig",
    "RobotConfig",
    "ObjectConfig",
    "BASE_KINDS",
    "CONTROL_MODES",
    "SHAPES",
    "OMNI_DOFS",
    "DIFFERENTIAL_COMMANDS",
]

BASE_KINDS = ("fixed", "omnidirectional", "differential", "floating")
CONTROL_MODES = ("velocity", "effort", "position")
SHAPES = ("box", "sphere", "cylinder")
OMNI_DOFS = ("base_x", "base_y", "base_yaw")
"""Names of the planar base's DOFs: world-frame x [m], y [m] and yaw [rad]."""
DIFFERENTIAL_COMMANDS = ("v", "omega")
"""Names of the differential drive's commands: forward speed [m/s] and yaw rate [rad/s]."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class RandomizeConfig:
    """Per-world domain randomization of one actor.

    Attributes:
        mass: relative half-range of a uniform mass scale, ``m * U(1 - mass, 1 + mass)``.
        friction: relative half-range of a uniform friction scale.
        size_sigma: standard deviation of Gaussian noise on every size entry [m].
    """

    mass: float = 0.0
    friction: float = 0.0
    size_sigma: float = 0.0

    def validate(self, source, path):
        check(0.0 <= self.mass < 1.0, source, f"{path}.mass", f"must be in [0, 1), got {self.mass}")
        check(0.0 <= self.friction < 1.0, source, f"{path}.friction", f"must be in [0, 1), got {self.friction}")
        check(self.size_sigma >= 0.0, source, f"{path}.size_sigma", f"must be >= 0 [m], got {self.size_sigma}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class ControlConfig:
    """One control input: a DOF of the robot (a URDF joint, a base DOF or a differential command).

    Attributes:
        joint: the joint name in the URDF, one of :data:`OMNI_DOFS`, or one of :data:`DIFFERENTIAL_COMMANDS`.
        mode: one of :data:`CONTROL_MODES`: a velocity target [m/s or rad/s], an effort [N or N m] or
            a position target [m or rad].
        lower: the lower limit of the command. Left out of a task file, the URDF's limit on the command: the
            joint's velocity limit for a velocity control, its effort limit for an effort control, its position
            limits for a position control (:func:`wmppi.control_limits.fill_control_bounds`); -1 where the URDF
            has none (a base DOF, a joint without that limit).
        upper: the upper limit of the command (likewise; 1 where the URDF has none).
        noise_sigma: standard deviation of the MPPI noise on this command, in its units, >= 0 (live).
        gain: the drive gain: damping [N s/m or N m s/rad] for velocity, stiffness [N/m or N m/rad] for position.
        damping: the damping of a position drive [N s/m or N m s/rad].
    """

    joint: str
    mode: str = "velocity"
    lower: float = -1.0
    upper: float = 1.0
    noise_sigma: float = dataclasses.field(default=0.5, metadata=LIVE)
    gain: float = 1000.0
    damping: float = 0.0

    def validate(self, source, path):
        check(self.mode in CONTROL_MODES, source, f"{path}.mode", f"must be one of {CONTROL_MODES}, got {self.mode!r}")
        check(self.lower <= self.upper, source, f"{path}.lower", f"must be <= upper={self.upper}, got {self.lower}")
        check(self.noise_sigma >= 0.0, source, f"{path}.noise_sigma", f"must be >= 0, got {self.noise_sigma}")
        check(self.gain >= 0.0, source, f"{path}.gain", f"must be >= 0, got {self.gain}")
        check(self.damping >= 0.0, source, f"{path}.damping", f"must be >= 0, got {self.damping}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class DifferentialConfig:
    """The wheels of a differential-drive base: a command ``(v, omega)`` becomes two wheel speeds.

    ``w_left = (v - omega * track / 2) / radius`` and ``w_right = (v + omega * track / 2) / radius`` [rad/s].

    Attributes:
        left_wheel: the left wheel's joint name.
        right_wheel: the right wheel's joint name.
        wheel_radius: [m].
        track: distance between the wheel contact points [m].
        gain: the wheels' velocity-drive damping [N m s/rad].
        casters: links of passive ball casters, each on a fixed joint in the URDF; the simulator joins them by a
            free ball joint instead, so they roll without dragging (a zero-friction shape does not: XPBD takes
            the mean of the two shapes' friction against the ground, MuJoCo the max).
    """

    left_wheel: str
    right_wheel: str
    wheel_radius: float
    track: float
    gain: float = 50.0
    casters: tuple[str, ...] = ()

    def validate(self, source, path):
        check(self.wheel_radius > 0.0, source, f"{path}.wheel_radius", f"must be > 0 [m], got {self.wheel_radius}")
        check(self.track > 0.0, source, f"{path}.track", f"must be > 0 [m], got {self.track}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class RobotConfig:
    """A robot from a URDF file, on its base.

    Attributes:
        name: the actor's name, unique in the task.
        urdf: the URDF file, relative to the task file's folder, then to the shipped ``robots/`` folder.
        base: one of :data:`BASE_KINDS`; ``omnidirectional`` adds a planar (x, y, yaw) joint with velocity drives.
        base_height: height of the URDF root above the ground [m].
        controls: the control inputs, in the order of the control vector.
        differential: the wheels, when ``base`` is ``differential``.
        base_gain: velocity-drive damping of the omnidirectional base [N s/m] (yaw: times ``yaw_gain_scale``).
        yaw_gain_scale: ratio of the yaw drive's damping [N m s/rad] to ``base_gain``.
        friction: friction coefficient of the robot's collision shapes.
        link_friction: friction coefficients of the shapes of named links, overriding ``friction`` (0 for
            the passive casters of a differential drive, which roll freely on the real robot).
        collapse_fixed_joints: merge links joined by fixed joints (a tool link on a fixed joint then has no
            body of its own: set false to name it in a term or the success criterion).
        self_collision: the robot's links collide with each other (not a link with its parent, which its
            joint holds); off, a link passes through the robot's own base and other links.
        initial_joints: start positions of URDF joints by name [rad or m] (others start at 0).
        gravity_compensation: cancel gravity on the robot's bodies (an arm's controller does; XPBD's soft
            drives would otherwise let the arm sag). Reading a task file warns where it is not set and a URDF
            joint is velocity-driven; set it false for a robot that carries its own weight.
        randomize: per-world randomization.
        color: RGB in [0, 1] for viewers.
    """

    name: str
    urdf: str
    base: str = "fixed"
    base_height: float = 0.0
    controls: tuple[ControlConfig, ...] = ()
    differential: DifferentialConfig | None = None
    base_gain: float = 3000.0
    yaw_gain_scale: float = 0.02
    friction: float = 0.5
    link_friction: dict[str, float] = dataclasses.field(default_factory=dict)
    collapse_fixed_joints: bool = True
    self_collision: bool = False
    initial_joints: dict[str, float] = dataclasses.field(default_factory=dict)
    gravity_compensation: bool = False
    randomize: RandomizeConfig = RandomizeConfig()
    color: tuple[float, float, float] = (0.2, 0.4, 0.8)

    def validate(self, source, path):
        check(self.base in BASE_KINDS, source, f"{path}.base", f"must be one of {BASE_KINDS}, got {self.base!r}")
        check(len(self.controls) > 0, source, f"{path}.controls", "must list at least one control")
        names = [c.joint for c in self.controls]
        check(len(set(names)) == len(names), source, f"{path}.controls", f"joints listed twice: {names}")
        if self.base == "differential":
            check(self.differential is not None, source, f"{path}.differential", "required for a differential base")
            check(sorted(names) == sorted(DIFFERENTIAL_COMMANDS), source, f"{path}.controls",
                  f"a differential base is commanded by {DIFFERENTIAL_COMMANDS}, got {names}")
        else:
            check(self.differential is None, source, f"{path}.differential", "only for a differential base")
        for i, c in enumerate(self.controls):
            if c.joint in OMNI_DOFS:
                check(self.base == "omnidirectional", source, f"{path}.controls[{i}].joint",
                      f"{c.joint!r} needs base: omnidirectional")
                check(c.mode == "velocity", source, f"{path}.controls[{i}].mode",
                      "the omnidirectional base is velocity-controlled")
        check(self.base_gain > 0.0, source, f"{path}.base_gain", f"must be > 0, got {self.base_gain}")
        check(self.friction >= 0.0, source, f"{path}.friction", f"must be >= 0, got {self.friction}")
        check(self.yaw_gain_scale >= 0.0, source, f"{path}.yaw_gain_scale", f"must be >= 0, got {self.yaw_gain_scale}")
        for link, mu in self.link_friction.items():
            check(mu >= 0.0, source, f"{path}.link_friction.{link}", f"must be >= 0, got {mu}")
        _check_color(self.color, source, path)


def _check_color(color, source, path):
    check(all(0.0 <= c <= 1.0 for c in color), source, f"{path}.color", f"must be RGB in [0, 1], got {list(color)}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class ObjectConfig:
    """A primitive object: free, fixed (a static obstacle) or the goal marker.

    Attributes:
        name: the actor's name, unique in the task.
        shape: one of :data:`SHAPES`.
        size: box ``(x, y, z)`` full extents, sphere ``(radius,)``, cylinder ``(radius, height)`` [m].
        mass: [kg] (ignored when fixed).
        friction: friction coefficient.
        rolling_friction: rolling-resistance arm [m]: the resisting torque is this times the normal force
            (None: Newton's default, 1e-4 m). XPBD averages it with the ground's.
        fixed: a static obstacle, attached to the world.
        goal_marker: visual only, collides with nothing (the goal pose of a task).
        randomize: per-world randomization.
        color: RGB in [0, 1] for viewers.
    """

    name: str
    shape: str = "box"
    size: tuple[float, ...] = (0.3, 0.3, 0.3)
    mass: float = 1.0
    friction: float = 0.5
    rolling_friction: float | None = None
    fixed: bool = False
    goal_marker: bool = False
    randomize: RandomizeConfig = RandomizeConfig()
    color: tuple[float, float, float] = (0.8, 0.5, 0.2)

    def validate(self, source, path):
        check(self.shape in SHAPES, source, f"{path}.shape", f"must be one of {SHAPES}, got {self.shape!r}")
        expected = {"box": 3, "sphere": 1, "cylinder": 2}[self.shape]
        check(len(self.size) == expected, source, f"{path}.size",
              f"a {self.shape} needs {expected} size entries [m], got {len(self.size)}")
        check(all(s > 0.0 for s in self.size), source, f"{path}.size", f"must be > 0 [m], got {list(self.size)}")
        check(self.mass > 0.0, source, f"{path}.mass", f"must be > 0 [kg], got {self.mass}")
        check(self.friction >= 0.0, source, f"{path}.friction", f"must be >= 0, got {self.friction}")
        check(self.rolling_friction is None or self.rolling_friction >= 0.0, source, f"{path}.rolling_friction",
              f"must be >= 0 [m], got {self.rolling_friction}")
        check(not (self.fixed and self.goal_marker), source, f"{path}.goal_marker", "cannot also be fixed")
        _check_color(self.color, source, path)

    @property
    def half_extents(self) -> tuple[float, float, float]:
        """Half extents of the bounding box [m]."""
        if self.shape == "box":
            return tuple(0.5 * s for s in self.size)
        if self.shape == "sphere":
            return (self.size[0],) * 3
        return (self.size[0], self.size[0], 0.5 * self.size[1])
