"""Certified exact solver: a mixed-integer programme solved by HiGHS (via highspy), with two
models, one module each: set packing over enumerated routes (:mod:`.packing`, the
``"auto"`` default when the enumeration fits ``max_states``) and a per-robot arc-flow model
(:mod:`.arcs`) beyond; both are built directly on highspy (addRows/addCols) and run by
:mod:`.highs`.

Budget: both start from the greedy solver's plan (HiGHS ``setSolution``), so the result is
never worse than greedy, and stop at the time limit. HiGHS checks its ``time_limit`` only at
some points of its presolve (probing, on the arc model, ran 20–40 s past a 2 s limit on a
loaded machine), so with little time left probing or the whole presolve is switched off, a
MIP-interrupt callback stops HiGHS once the hard stop (:data:`mrta_opt.budget.HARD_STOP`)
has passed, and HiGHS runs in a thread that is abandoned (still interrupted at its next
check) if it has not returned by then: the run returns its incumbent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from mrta_opt.budget import MaxRuntime
from mrta_opt.evaluator import IndexRoutes
from mrta_opt.instance import Instance
from mrta_opt.solvers.base import SolveResult, Trace, Unsupported, exact_size_refusal, make_params
from mrta_opt.solvers.incumbent import open_exact
from mrta_opt.solvers.milp.arcs import solve_arcs
from mrta_opt.solvers.milp.packing import solve_routes
from mrta_opt.solvers.route_enum import TooManyStates


@dataclass(frozen=True)
class MilpParams:
    #: HiGHS threads (None: HiGHS's own default).
    threads: int | None = None
    #: Relative / absolute MIP gap at which HiGHS stops; the run is optimal only when its bound
    #: meets the plan within 1e-6 relative (tolerances.proven), so a looser gap gives no proof.
    mip_rel_gap: float = 1e-7
    mip_abs_gap: float = 1e-6
    #: Order identical robots (used ones first, by smallest task served).
    symmetry_breaking: bool = True
    #: Add the 2-cycle cuts x_ab + x_ba <= y_a.
    two_cycle_cuts: bool = True
    #: "auto" (routes when enumeration fits max_states, else arcs), "routes" or "arcs".
    formulation: str = "auto"
    #: Budget of (subset, last task) states for route enumeration, over all robot classes.
    max_states: int = 3_000_000
    #: Share of the time limit route enumeration may use before "auto" switches to arcs.
    enumeration_time_share: float = 0.3
    #: Columns added per round when the route LP is solved by column generation.
    lp_batch: int = 2000
    #: When more columns survive reduced-cost fixing, first solve a MIP over this many
    #: best-reduced-cost columns (a quarter of the remaining time) for a better incumbent.
    restricted_columns: int = 5000
    #: supports() refuses instances above these sizes (the model has m·n² arc columns).
    max_tasks: int = 60
    max_arcs: int = 40_000
    #: Start from the greedy solver's plan (never return less than greedy).
    greedy_start: bool = True
    #: With fewer seconds than this left for a HiGHS run, its presolve skips probing; with
    #: fewer than ``presolve_min_time``, HiGHS runs without presolve.
    probing_min_time: float = 60.0
    presolve_min_time: float = 15.0
    #: HiGHS's own log (``output_flag``; through its logging callback, not the console) on stderr.
    log: bool = False

    def __post_init__(self) -> None:
        if self.threads is not None and not 1 <= self.threads <= 1024:
            raise ValueError("threads must lie in [1, 1024]")
        if not (0 <= self.presolve_min_time <= self.probing_min_time < math.inf):
            raise ValueError("0 <= presolve_min_time <= probing_min_time (finite) required")
        if not (0 <= self.mip_rel_gap < 1 and self.mip_abs_gap >= 0):
            raise ValueError("mip gaps must be >= 0 (relative < 1)")
        if self.formulation not in ("auto", "routes", "arcs"):
            raise ValueError("formulation must be 'auto', 'routes' or 'arcs'")


class MilpSolver:
    name: ClassVar[str] = "milp"
    description: ClassVar[str] = (
        "certified exact MILP on HiGHS: task-set packing per robot class, "
        "per-robot arc-flow model when the sets are too many"
    )
    params_type: ClassVar[type[MilpParams]] = MilpParams
    warm_start: ClassVar[bool] = True
    #: HiGHS is deterministic for a seed: same routes whenever it ends before the limit.
    deterministic: ClassVar[bool] = True

    def supports(self, instance: Instance, params: MilpParams | None = None) -> str | None:
        p = params or MilpParams()
        return exact_size_refusal("milp", instance, p.max_tasks, p.max_arcs)

    def solve(
        self,
        instance: Instance,
        *,
        time_limit: float,
        seed: int,
        params: MilpParams | None = None,
        initial: IndexRoutes | None = None,
    ) -> SolveResult:
        budget = MaxRuntime(time_limit)
        p = make_params(MilpParams, params)
        trace = Trace(instance, start=budget.start)
        done = open_exact(trace, initial, p.greedy_start, budget)
        if done is not None:
            return done

        if p.formulation != "arcs":
            try:
                return solve_routes(instance, p, trace, budget, seed)
            except TooManyStates as exc:
                if p.formulation == "routes":
                    raise Unsupported("params.formulation", f"route enumeration too large: {exc}") from None
        return solve_arcs(instance, p, trace, budget, seed)
