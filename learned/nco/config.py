"""The ``nco`` training configuration: one frozen dataclass, loadable from TOML
(``learned/configs/nco/nco.toml``), on the kit's config base (:class:`learned.kit.config.ConfigBase`).
Defaults are this implementation's choices, after Kool et al. (2019) and Kwon et al. (2020)
scaled to a 2-core CPU (see NCO notes in the closing notes)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from mrta_opt.errors import InputError
from learned.kit.config import ConfigBase

METHOD = "nco"
#: families training instances are drawn from (mrta_opt.generate)
FAMILIES = ("paper-static", "uniform", "clustered", "limited-robots")
OBJECTIVES = ("reinforce", "clone")
DEVICES = ("auto", "cpu", "cuda")
#: upper bounds on the network's size, checked before any network is built
MAX_DIM, MAX_LAYERS, MAX_FF, MAX_HEADS = 1024, 12, 8192, 64


@dataclass(frozen=True)
class NcoConfig(ConfigBase):
    #: selects this trainer in ``mrta train`` (the three-layer configs have no ``method``)
    method: str = METHOD
    #: network: embedding size d, encoder layers, attention heads, feed-forward width
    dim: int = 128
    layers: int = 3
    heads: int = 8
    ff: int = 512
    #: training instances: families (uniformly), task / robot count ranges (inclusive), the
    #: K values drawn (uniformly from the list) and the share of closed-route instances
    families: tuple[str, ...] = FAMILIES
    n_tasks: tuple[int, int] = (20, 100)
    n_robots: tuple[int, int] = (4, 20)
    k_values: tuple[int, ...] = (3, 3, 3, 3, 2, 1)
    closed_share: float = 0.15
    #: share of instances made to look like a dynamic round's residual instance: some robots
    #: already deployed (activation cost 0, the deployed flag set, part of their capacity used)
    residual_share: float = 0.0
    #: rollouts per instance (POMO shared baseline, distinct first moves)
    rollouts: int = 8
    #: size of one batch in robot-task cells: instances per batch = cells // (rollouts·n·m)
    batch_cells: int = 65536
    max_batch: int = 64
    #: Adam learning rate, gradient-norm clip; the decoder's few scalar weights (the move
    #: terms and the end bias) learn at ``scalar_lr`` (at the network's rate they would need
    #: ~10^4 steps to move by one)
    lr: float = 2e-4
    scalar_lr: float = 3e-3
    grad_clip: float = 1.0
    #: ×8 dihedral augmentation of positions in training (one random isometry per instance)
    augment: bool = True
    #: gradient steps in all (a resumed run continues to this count)
    steps: int = 100000
    #: validation (greedy decode on fixed held-out seeds) and checkpoint cadence, in steps
    eval_every: int = 100
    checkpoint_every: int = 50
    #: held-out validation seeds per validation family (seeds 100, 101, ...)
    validation_seeds: int = 3
    seed: int = 0
    threads: int = 1
    #: what a step optimises: "reinforce" (POMO shared baseline over ``rollouts`` sampled plans)
    #: or "clone" (behaviour cloning: teacher forcing on the plans of ``labels``)
    objective: str = "reinforce"
    #: cloning: the label file or folder (learned.nco.labels), labels per step (each under a random
    #: isometry when ``augment``, robots randomly reordered when ``permute_robots``), labels held out
    labels: str = ""
    clone_batch: int = 32
    permute_robots: bool = True
    label_holdout: int = 256
    #: a checkpoint whose weights a fresh run starts from (fine-tuning a cloned policy); "" = random
    init: str = ""
    #: REINFORCE: at least this many instances per step, whatever ``batch_cells`` gives
    min_batch: int = 1
    #: PyVRP's iteration budget for the validation set's reference plans (0: no PyVRP reference)
    validation_pyvrp_iterations: int = 1000
    #: "auto" (cuda when torch sees a GPU, else cpu), "cpu" or "cuda"
    device: str = "auto"

    def __post_init__(self) -> None:
        if self.method != METHOD:
            raise InputError("method", f"expected {METHOD!r}, got {self.method!r}")
        for name, hi in (
            ("dim", MAX_DIM),
            ("layers", MAX_LAYERS),
            ("heads", MAX_HEADS),
            ("ff", MAX_FF),
            ("rollouts", 1024),
            ("batch_cells", 1 << 24),
            ("max_batch", 4096),
            ("steps", 10**9),
            ("eval_every", 10**9),
            ("checkpoint_every", 10**9),
            ("validation_seeds", 100),
            ("clone_batch", 4096),
            ("label_holdout", 10**6),
            ("min_batch", 4096),
            ("validation_pyvrp_iterations", 10**6),
            ("seed", 2**31 - 1),
            ("threads", 256),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not (0 <= v <= hi):
                raise InputError(name, f"expected an integer in [0, {hi}], got {v!r}")
        for name in (
            "dim",
            "layers",
            "heads",
            "ff",
            "rollouts",
            "batch_cells",
            "max_batch",
            "threads",
            "eval_every",
            "checkpoint_every",
            "validation_seeds",
            "clone_batch",
            "min_batch",
        ):
            if getattr(self, name) < 1:
                raise InputError(name, f"expected an integer >= 1, got {getattr(self, name)!r}")
        if self.dim % self.heads:
            raise InputError("heads", f"dim {self.dim} is not a multiple of heads {self.heads}")
        for name, lo, hi in (("n_tasks", 1, 10000), ("n_robots", 1, 1000)):
            v = tuple(getattr(self, name))
            if (
                len(v) != 2
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in v)
                or not lo <= v[0] <= v[1] <= hi
            ):
                raise InputError(name, f"expected [low, high] integers with {lo} <= low <= high <= {hi}, got {list(v)}")
            object.__setattr__(self, name, v)
        fams = tuple(self.families)
        if not fams or any(f not in FAMILIES for f in fams):
            raise InputError("families", f"expected a non-empty list of {list(FAMILIES)}, got {list(fams)}")
        object.__setattr__(self, "families", fams)
        ks = tuple(self.k_values)
        if not ks or any(isinstance(x, bool) or not isinstance(x, int) or not 1 <= x <= 4 for x in ks):
            raise InputError("k_values", f"expected a non-empty list of integers in [1, 4], got {list(ks)}")
        object.__setattr__(self, "k_values", ks)
        for name, low, high in (
            ("closed_share", 0.0, 1.0),
            ("residual_share", 0.0, 1.0),
            ("lr", 1e-8, 1.0),
            ("scalar_lr", 1e-8, 1.0),
            ("grad_clip", 1e-6, 1e6),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not low <= v <= high:
                raise InputError(name, f"expected a number in [{low}, {high}], got {v!r}")
        for name in ("augment", "permute_robots"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(name, "expected true or false")
        for name, allowed in (("objective", OBJECTIVES), ("device", DEVICES)):
            if getattr(self, name) not in allowed:
                raise InputError(name, f"expected one of {list(allowed)}, got {getattr(self, name)!r}")
        for name in ("labels", "init"):
            if not isinstance(getattr(self, name), str):
                raise InputError(name, "expected a path (a string)")
        if self.objective == "clone" and not self.labels:
            raise InputError("labels", 'objective = "clone" needs a label file or folder')

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "config") -> NcoConfig:
        """:meth:`ConfigBase.from_dict`, with a non-table and a constructor's TypeError as one line."""
        if not isinstance(data, Mapping):
            raise InputError(source, "expected a table of settings")
        try:
            return super().from_dict(data, source)
        except TypeError as exc:
            raise InputError(source, str(exc)) from None
