"""Moved to :mod:`mrta_opt.routes` (kept for plugins that import it from here)."""

from mrta_opt.routes.insertion import SMALL_INSERTION
from mrta_opt.routes.kit import RouteKit, node_distances
from mrta_opt.tolerances import EPS

__all__ = ["EPS", "SMALL_INSERTION", "RouteKit", "node_distances"]
