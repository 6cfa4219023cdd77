"""What a learned solver's stored runs record about its checkpoint (no torch import).

The benchmark runner calls a solver's optional ``provenance(params) -> dict`` in the parent
process before the sweep (:func:`mrta_opt.bench.provenance.solver_provenance`) and stores its
``checkpoint_sha256`` with every row, so ``mrta bench`` reruns rows made with another
checkpoint. A plugin implements it as::

    def provenance(self, params):
        from learned.kit.provenance import checkpoint_provenance
        return checkpoint_provenance(params.checkpoint if params is not None else "", self.default_checkpoint)

(Until a plugin does, the runner reads ``params.checkpoint`` and the solver's
``default_checkpoint`` / its module's ``DEFAULT_CHECKPOINT`` or ``CHECKPOINT`` itself.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def checkpoint_provenance(given: str | Path | None, default: str | Path | None) -> dict[str, Any]:
    """``{"checkpoint": path, "checkpoint_sha256": hex}`` of the checkpoint a solve loads:
    ``given`` (``params.checkpoint``) when set, else ``default``; sha256 None when missing."""
    from mrta_opt.bench.provenance import checkpoint_provenance as of_file

    return of_file(given or default)
