"""The planner as a ROS 2 node over Zenoh (rmw_zenoh's wire format), and a simulated robot behind the same topics.

Needs the ``robot`` extra (``pip install 'wmppi[robot]'``): Zenoh and rosbags' ROS 2 message types. Importing this
package imports neither; :func:`require` does, with a message naming the extra when they are missing.
"""

from __future__ import annotations

__all__ = ["require"]


def require(what: str = "the ROS 2 bridge") -> None:
    """Raise ``ImportError`` naming the ``robot`` extra when Zenoh or rosbags is missing."""
    missing = []
    for module, package in (("zenoh", "eclipse-zenoh"), ("rosbags.typesys", "rosbags")):
        try:
            __import__(module)
        except ImportError:
            missing.append(package)
    if missing:
        raise ImportError(f"{what} needs the robot extra ({', '.join(missing)} missing): "
                          f"pip install 'wmppi[robot]'")
