"""The shape model core: pure numpy/scipy, no files, no CLI, no plotting."""

from .chain import Chain, Equilibrium
from .estimate import solve
from .kinematics import backbone, link_frames, tip_position, world_way_points
from .solve import solve_fast, solve_paper
from .tendons import TendonSet, TendonState, tendon_state

__all__ = [
    "Chain", "Equilibrium", "TendonSet", "TendonState", "backbone", "link_frames", "solve",
    "solve_fast", "solve_paper", "tendon_state", "tip_position", "world_way_points",
]
