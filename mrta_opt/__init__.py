"""mrta-opt: multi-robot task allocation (ST-SR-TA) under multiple resource constraints.

Layers, bottom up: :mod:`mrta_opt.instance` (immutable problem data) →
:mod:`mrta_opt.evaluator` (the one place feasibility and the eq. 4 objective are
computed) → :mod:`mrta_opt.solvers` and :mod:`mrta_opt.dynamic` → :mod:`mrta_opt.bench`
→ :mod:`mrta_opt.cli`. This package never imports torch.
"""

from mrta_opt.errors import InputError
from mrta_opt.evaluator import Evaluation, evaluate
from mrta_opt.instance import Instance
from mrta_opt.solution import Solution

__all__ = ["Evaluation", "InputError", "Instance", "Solution", "evaluate"]
__version__ = "0.1.0"

from mrta_opt import gym_register as _gym_register  # noqa: E402  (registers mrta/Dynamic-v0, lazily)

_gym_register.install()
