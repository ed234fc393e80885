"""navigation core (ROS-free): occupancy grid + inflation (``grid``), A* / Dijkstra global planner
with line-of-sight pruning and goal feasibility (``planner``), pure-pursuit path follower with
TIAGo velocity limits and obstacle stop (``follower``)."""
from __future__ import annotations

from social_active_perception.navigation.follower import (
    TIAGO_LIMITS,
    FollowerCommand,
    FollowerConfig,
    PathFollower,
    VelocityLimiter,
    VelocityLimits,
    obstacle_distance_ahead,
)
from social_active_perception.navigation.grid import NavigableMap, OccupancyGrid, inflate
from social_active_perception.navigation.planner import (
    GlobalPlanner,
    PlannerConfig,
    PlanResult,
    grid_search,
    prune_path,
)

__all__ = [
    "TIAGO_LIMITS",
    "FollowerCommand",
    "FollowerConfig",
    "GlobalPlanner",
    "NavigableMap",
    "OccupancyGrid",
    "PathFollower",
    "PlanResult",
    "PlannerConfig",
    "VelocityLimiter",
    "VelocityLimits",
    "grid_search",
    "inflate",
    "obstacle_distance_ahead",
    "prune_path",
]
