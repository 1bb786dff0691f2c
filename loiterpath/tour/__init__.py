"""Data-collection tours: many loiters, exact legs, a good order (docs/tour.md).

Local frame x east, y north (m), math headings (rad) inside; :func:`plan_tour` is the entry point.
"""

from .loiters import Loiter
from .cost import ReturnTo, Visit, tour_lengths, tour_paths
from .legs import Legs, free_departure_legs, legs_after_arrival
from .matrix import CostMatrix, cost_matrix
from .planner import TourResult, plan_tour

__all__ = ["Loiter", "ReturnTo", "Visit", "tour_lengths", "tour_paths", "Legs", "free_departure_legs",
           "legs_after_arrival", "CostMatrix", "cost_matrix", "TourResult", "plan_tour"]
