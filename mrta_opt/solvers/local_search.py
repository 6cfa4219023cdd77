"""Moved to :mod:`mrta_opt.routes.search` (kept for plugins that import it from here)."""

from mrta_opt.routes.search.driver import LocalSearch, improve
from mrta_opt.routes.search.state import LocalSearchParams

__all__ = ["LocalSearch", "LocalSearchParams", "improve"]
