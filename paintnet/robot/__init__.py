"""Will a robot run it? Reachability, joint limits, collisions and cycle time of a program.

``check_program(program, mesh=None, timing=None, robot="irb6640", base="auto", track_mm=None)
-> ReachReport`` is the stage's entry point (used by ``paintnet reach`` and the planner). Robot
kinematics come from Pinocchio (optional ``robot`` extra, imported lazily): built-in DH tables
(``paintnet/robot/data``), the user's DH table (JSON) or URDF. See :mod:`paintnet.robot.check`.
"""

from paintnet.robot.check import (
    STATUSES,
    BasePose,
    ReachConfig,
    ReachReport,
    check_program,
)
from paintnet.robot.model import (
    DEFAULT_ROBOT,
    ROBOT_EXTRA_HINT,
    Gun,
    RobotModel,
    RobotUnavailable,
    builtin_robots,
    load_robot,
)

__all__ = [
    "DEFAULT_ROBOT",
    "ROBOT_EXTRA_HINT",
    "STATUSES",
    "BasePose",
    "Gun",
    "ReachConfig",
    "ReachReport",
    "RobotModel",
    "RobotUnavailable",
    "builtin_robots",
    "check_program",
    "load_robot",
]
