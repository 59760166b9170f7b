"""The ``wmppi serve`` and ``wmppi sim-robot`` argument parsers (light: the commands load their modules when run)."""

from __future__ import annotations

__all__ = ["add_parsers", "add_common_arguments"]


def add_parsers(sub) -> None:
    """Add ``serve`` and ``sim-robot`` to the ``wmppi`` command's subparsers."""
    add_serve_parser(sub)
    add_sim_robot_parser(sub)


def _serve(args) -> int:
    from wmppi.bridge.node import run

    return run(args)


def _sim_robot(args) -> int:
    from wmppi.bridge.sim_robot import run

    return run(args)


def add_serve_parser(sub) -> None:
    p = sub.add_parser("serve", help="plan for a ROS 2 robot over Zenoh (rmw_zenoh's format)",
                       description="Subscribe to the robot's state topics, plan at the control rate, publish the "
                                   "command. Needs the robot extra: pip install 'wmppi[robot]'.")
    add_common_arguments(p)
    p.add_argument("--samples", type=int, default=None, help="K, the number of samples (default: the task's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the planner's noise and rollout randomization")
    p.add_argument("--watchdog", type=float, default=None, metavar="S",
                   help="stop (publish zeros) when a state topic is older than S seconds (default: 2 periods)")
    p.add_argument("--stats", default=None, metavar="FILE", help="write latency and drop figures (JSON) at exit")
    p.set_defaults(handler=_serve)


def add_common_arguments(p) -> None:
    """The arguments ``wmppi serve`` and ``wmppi sim-robot`` share (so that both sides agree on the topics)."""
    p.add_argument("task", help="a shipped task (push_box) or a task YAML file")
    p.add_argument("--pose", default=None, help="problem configuration (default: the task's)")
    p.add_argument("--state", nargs="+", action="extend", default=None, metavar="[ACTOR=]TOPIC[:TYPE]",
                   help="state topics (default: /joint_states for the robot, /<object>/pose for each free object); "
                        "TYPE JointState, Odometry or PoseStamped")
    p.add_argument("--command", default=None, metavar="TOPIC[:TYPE]",
                   help="command topic (default: /cmd_vel:Twist); TYPE Twist, Float64MultiArray or JointState")
    p.add_argument("--mapping", default=None, metavar="FILE", help="a YAML file with domain_id, state, command")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: 0)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="control rate (default: 1 / the task's simulation.dt)")
    p.add_argument("--zenoh", default=None, metavar="CONFIG", help="a Zenoh json5 configuration file "
                   "(default: local only, peer mode, no multicast scouting)")
    p.add_argument("--listen", nargs="+", default=None, metavar="ENDPOINT", help="Zenoh listen endpoints")
    p.add_argument("--connect", nargs="+", default=None, metavar="ENDPOINT",
                   help="Zenoh connect endpoints (a ROS 2 router: tcp/localhost:7447)")
    p.add_argument("--device", default=None, help="cpu or cuda (default: Warp's default device)")


def add_sim_robot_parser(sub) -> None:
    p = sub.add_parser("sim-robot", help="a simulated robot behind ROS 2 topics over Zenoh (for wmppi serve)",
                       description="Publish a simulated world's state on the robot's topics and apply the commands "
                                   "that come back. Needs the robot extra: pip install 'wmppi[robot]'.")
    add_common_arguments(p)
    p.add_argument("--seed", type=int, default=0, help="seed of the world's randomization")
    p.add_argument("--lockstep", action="store_true",
                   help="advance only when the command answering the last state has come (else real time)")
    p.add_argument("--max-time", type=float, default=None, help="simulated time limit [s] (default: the task's)")
    p.add_argument("--keep-going", action="store_true", help="do not stop at success")
    p.add_argument("--result", default=None, metavar="FILE", help="write the outcome (JSON) at exit")
    p.set_defaults(handler=_sim_robot)
