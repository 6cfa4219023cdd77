"""The distance rule lives in the model layer, :mod:`mrta_opt.distance`; this name stays for
outside code (and ``learned/``) that imports it from here."""

from __future__ import annotations

from mrta_opt.distance import LEG_BLOCK, ROUNDINGS, leg, legs, paired_legs, point_path

__all__ = ["LEG_BLOCK", "ROUNDINGS", "leg", "legs", "paired_legs", "point_path"]
