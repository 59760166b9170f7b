"""Wheeled bases in Newton: wheel joints XPBD can drive past pi, and ball casters that do not drag.

A URDF differential-drive base (two driven continuous wheels, two caster spheres on fixed joints) imports
with two weaknesses under XPBD, measured in ``tasks/push_box_diffdrive.yaml``: a wheel about its URDF axis Y
stalls at an angle of pi (:func:`align_axis_with_x`), and a fixed zero-friction caster still rubs the ground
(XPBD takes the mean of the two shapes' friction), so the casters go on free ball joints
(:func:`split_ball_casters`, :func:`add_ball_caster`). Dimensions, masses and inertias stay the URDF's.
"""

from __future__ import annotations

import newton
import numpy as np
import warp as wp

from wmppi.config import ConfigError

__all__ = ["split_ball_casters", "add_ball_caster", "align_axis_with_x"]


def _floats(text: str | None, n: int = 3) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split()) if text else (0.0,) * n


def _origin(element) -> wp.transform:
    """A URDF ``<origin xyz rpy>`` (fixed-axis roll, pitch, yaw) as a transform; identity when absent."""
    o = element.find("origin") if element is not None else None
    xyz = _floats(o.get("xyz") if o is not None else None)
    roll, pitch, yaw = _floats(o.get("rpy") if o is not None else None)
    q = wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), yaw) * wp.quat_from_axis_angle(wp.vec3(0.0, 1.0, 0.0), pitch) \
        * wp.quat_from_axis_angle(wp.vec3(1.0, 0.0, 0.0), roll)
    return wp.transform(wp.vec3(*xyz), q)


def split_ball_casters(path, links, task_source):
    """The URDF text without the caster ``links`` and their fixed joints, and what is needed to add them back.

    Returns ``(urdf_text, casters)``; each caster a dict with the link and joint names, the parent link, the joint
    origin, the inertial (mass, inertia, origin) and the collision sphere (radius, origin), all from the URDF.
    """
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(str(path)).getroot()
    except (OSError, ET.ParseError) as e:
        raise ConfigError(f"{task_source}: field 'robots.urdf': {path} could not be read: {e}") from e
    casters = []
    for i, name in enumerate(links):
        field = f"{task_source}: field 'robots.differential.casters[{i}]'"
        link = root.find(f"link[@name='{name}']")
        joint = next((j for j in root.findall("joint")
                      if j.find("child") is not None and j.find("child").get("link") == name), None)
        sphere = link.find("collision/geometry/sphere") if link is not None else None
        if link is None or joint is None or joint.get("type") != "fixed" or sphere is None:
            raise ConfigError(f"{field}: {name!r} must be a link of {path} on a fixed joint with a sphere collision")
        inertial = link.find("inertial")
        if inertial is None or inertial.find("mass") is None or inertial.find("inertia") is None:
            raise ConfigError(f"{field}: the caster link {name!r} of {path} needs an <inertial> with mass and inertia")
        origin = inertial.find("origin")
        if origin is not None and any(abs(v) > 0.0 for v in _floats(origin.get("rpy"))):
            raise ConfigError(f"{field}: the caster link {name!r} of {path} has a rotated inertial frame (rpy); "
                              "give its inertia in the link frame")
        mass = float(inertial.find("mass").get("value"))
        ii = inertial.find("inertia").attrib
        g = {k: float(ii.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        casters.append({
            "link": name, "joint": joint.get("name"), "parent": joint.find("parent").get("link"),
            "origin": _origin(joint), "mass": mass, "com": wp.transform_get_translation(_origin(inertial)),
            "inertia": wp.mat33(g["ixx"], g["ixy"], g["ixz"], g["ixy"], g["iyy"], g["iyz"], g["ixz"], g["iyz"],
                                g["izz"]),
            "radius": float(sphere.get("radius")), "shape_origin": _origin(link.find("collision")),
        })
        root.remove(link)
        root.remove(joint)
    return ET.tostring(root, encoding="unicode"), casters


def add_ball_caster(b: newton.ModelBuilder, caster: dict, joint0: int, body0: int) -> None:
    """Add a caster split off by :func:`split_ball_casters` to the robot just imported, on a free ball joint.

    The robot's links are labelled ``<robot>/<link>``; the joint joins the robot's articulation (the last one).
    """
    prefix = b.body_label[body0].rsplit("/", 1)[0]
    label = f"{prefix}/{caster['parent']}"
    if label not in b.body_label[body0:]:
        raise ConfigError(f"robots.differential.casters: the parent link {caster['parent']!r} of caster "
                          f"{caster['link']!r} is not a body of the imported robot (merged by collapse_fixed_joints?)")
    parent = b.body_label.index(label, body0)
    xform = wp.transform_multiply(b.body_q[parent], caster["origin"])
    body = b.add_link(xform=xform, mass=caster["mass"], com=caster["com"], inertia=caster["inertia"],
                      label=f"{prefix}/{caster['link']}")
    cfg = b.default_shape_cfg.copy()
    cfg.density = 0.0  # the URDF's inertial is the link's mass, as the importer does
    b.add_shape_sphere(body, xform=caster["shape_origin"], radius=caster["radius"], cfg=cfg,
                       label=f"{prefix}/{caster['link']}")
    j = b.add_joint_ball(parent, body, parent_xform=caster["origin"], child_xform=wp.transform_identity(),
                         label=f"{prefix}/{caster['joint']}")
    art = b.joint_articulation[joint0]
    if b.articulation_end[art] != j:
        raise RuntimeError("Simulator: a ball caster must follow its robot's joints")
    b.joint_articulation[j] = art
    b.articulation_end[art] = j + 1


def align_axis_with_x(b: newton.ModelBuilder, joint: int) -> None:
    """Turn a revolute joint's frames so that its axis is the joint frame's X; the same joint physically.

    XPBD measures a revolute joint's angle by a swing-twist split with the twist about the joint frame's X. A joint
    about another axis (a URDF wheel about Y) is then a *swing*, whose Jacobian vanishes at an angle of pi: a
    velocity-driven wheel stalls there. About X (the twist) the angle wraps at pi with a Jacobian of unit length.
    Both frames turn by the same rotation, so ``joint_q`` keeps its meaning and sign for every solver.
    """
    dof = b.joint_qd_start[joint]
    a = np.asarray(b.joint_axis[dof], dtype=np.float64)
    a = a / np.linalg.norm(a)
    x = np.array([1.0, 0.0, 0.0])
    c = float(np.dot(x, a))
    if c > 1.0 - 1e-9:
        return
    if c < -1.0 + 1e-9:
        r = (0.0, 0.0, 1.0, 0.0)  # pi about Z
    else:
        v = np.cross(x, a)
        q = np.array([v[0], v[1], v[2], 1.0 + c])
        r = tuple(q / np.linalg.norm(q))
    turn = wp.transform((0.0, 0.0, 0.0), wp.quat(*r))
    b.joint_X_p[joint] = wp.transform_multiply(b.joint_X_p[joint], turn)
    b.joint_X_c[joint] = wp.transform_multiply(b.joint_X_c[joint], turn)
    b.joint_axis[dof] = wp.vec3(1.0, 0.0, 0.0)
