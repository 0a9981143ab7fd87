"""Robot descriptions: built-in SDA10 and Baxter, or any URDF / MJCF."""

from dualarm.robot.limits import JointLimits
from dualarm.robot.loader import BUILTIN_ROBOTS, load_robot
from dualarm.robot.model import RobotModel

__all__ = ["BUILTIN_ROBOTS", "JointLimits", "RobotModel", "load_robot"]
