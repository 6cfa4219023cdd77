"""Deprecated: the paper's experiment harness moved to the top-level ``paper/`` package of the
checkout (issue 22); ``python -m learned.experiments ...`` forwards to ``python -m paper ...``."""
