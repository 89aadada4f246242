"""Driving the robot: Dynamixel servo bus, gaits, plans and their safety checks, the
control loop and its log. The model core never imports this package."""

from .gaits import GAITS, helical_roll
from .plan import Plan, PlanCheck, check_plan, gait_plan, interpolate, read_sequence
from .run import RunLog, RunResult, execute
from .zero import load_zeros, record_zero, store_zeros

__all__ = [
    "GAITS", "Plan", "PlanCheck", "RunLog", "RunResult", "check_plan", "execute", "gait_plan",
    "helical_roll", "interpolate", "load_zeros", "read_sequence", "record_zero", "store_zeros",
]
