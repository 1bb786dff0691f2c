"""Exact shortest Dubins paths to a circle (Z. Chen, Automatica 117, 2020), pure and vectorised.

Frame: local, x east, y north, metres; heading in radians from +x, counter-clockwise.
"""

from .path import DubinsPath, Segment
from .circle import shortest_path_to_circle
from .with_turn import shortest_path_with_turn
from .batch import BatchPaths, shortest_paths_to_circle
from .c2c import shortest_path
from .dbm import dbm_path_to_circle

__all__ = ["DubinsPath", "Segment"]
__all__ += ["shortest_path", "dbm_path_to_circle"]
__all__ += ["shortest_path_to_circle", "shortest_path_with_turn", "BatchPaths", "shortest_paths_to_circle"]
