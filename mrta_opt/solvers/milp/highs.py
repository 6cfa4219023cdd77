"""HiGHS for the MILP models (:mod:`.packing`, :mod:`.arcs`) and the column generation's
master (:mod:`mrta_opt.solvers.colgen.master`): the one silent constructor (:func:`new_highs`),
an instance with the MILP run's options, a run bounded by the time limit (presolve or probing off when time is short,
a MIP-interrupt callback and an abandonable thread at the hard stop), and the result."""

from __future__ import annotations

import math
import threading
from typing import TYPE_CHECKING

import highspy
import numpy as np

from mrta_opt.solvers import backend_log
from mrta_opt.budget import HARD_STOP, MaxRuntime
from mrta_opt.solvers.base import SolveResult, Trace
from mrta_opt.tolerances import proven

if TYPE_CHECKING:
    from mrta_opt.solvers.milp.solver import MilpParams

#: HiGHS presolve rules ``presolve_rule_off`` switches off when little time is left: probing
#: (bit 15) and dual-fixing probing (bit 20), the rules that check the time limit least often.
PROBING_RULES = (1 << 15) | (1 << 20)


#: info["status"] of a run whose HiGHS call was abandoned at the hard stop.
ABANDONED = "HiGHS abandoned at the hard time limit"
#: info["status"] of a run HiGHS ended at ``mip_rel_gap`` / ``mip_abs_gap`` above the proof tolerance.
GAP_LIMIT = "Gap limit reached (mip_rel_gap / mip_abs_gap): optimality not proven"


def verdict(h, status, bound: float, trace: Trace) -> tuple[bool, str]:
    """(optimal, info status) of a finished HiGHS run: optimal only when ``bound`` proves the
    incumbent (:func:`mrta_opt.tolerances.proven`); HiGHS's own "Optimal" means within its MIP
    gaps, which the params may set loose."""
    optimal = proven(bound, trace.best_value)
    if status == highspy.HighsModelStatus.kOptimal and not optimal:
        return False, GAP_LIMIT
    return optimal, h.modelStatusToString(status)


class Model:
    """Columns and CSR rows collected in Python, passed to HiGHS in two calls."""

    def __init__(self) -> None:
        self.cost: list[float] = []
        self.upper: list[float] = []
        self.integer: list[int] = []
        self.row_lo: list[float] = []
        self.row_hi: list[float] = []
        self.starts: list[int] = []
        self.index: list[int] = []
        self.value: list[float] = []

    def col(self, cost: float, upper: float = 1.0, integer: bool = True) -> int:
        self.cost.append(float(cost))
        self.upper.append(float(upper))
        if integer:
            self.integer.append(len(self.cost) - 1)
        return len(self.cost) - 1

    def row(self, terms, lo: float, hi: float) -> None:
        self.starts.append(len(self.index))
        for c, v in terms:
            self.index.append(c)
            self.value.append(float(v))
        self.row_lo.append(lo)
        self.row_hi.append(hi)

    def to_highs(self, h: highspy.Highs) -> None:
        nc = len(self.cost)
        h.addCols(
            nc,
            np.array(self.cost),
            np.zeros(nc),
            np.array(self.upper),
            0,
            np.array([], dtype=np.int32),
            np.array([], dtype=np.int32),
            np.array([]),
        )
        if self.integer:
            idx = np.array(self.integer, dtype=np.int32)
            h.changeColsIntegrality(len(idx), idx, np.array([highspy.HighsVarType.kInteger] * len(idx)))
        h.addRows(
            len(self.row_lo),
            np.array(self.row_lo),
            np.array(self.row_hi),
            len(self.index),
            np.array(self.starts, dtype=np.int32),
            np.array(self.index, dtype=np.int32),
            np.array(self.value),
        )
        h.changeObjectiveSense(highspy.ObjSense.kMaximize)


def new_highs(seed: int, *, log: bool = False, threads: int | None = None):
    """A silent HiGHS object with ``random_seed`` set: every HiGHS model of mrta_opt starts here.

    The public ``highspy.Highs`` constructor calls a HiGHS method (``enableCallbacks``) before
    any option can be set, which prints the licence banner to stdout; solvers never print, so
    the core object is built and silenced first. ``log``: HiGHS's log on (it reaches stderr
    through a logging callback, never the console). ``threads``: None leaves HiGHS's option
    alone (HiGHS fixes its thread scheduler at the first parallel solve in a process and
    refuses a later object asking another count, so a count given here rebuilds it)."""
    h = highspy._core._Highs()  # noqa: SLF001  # the one place: see above
    h.setOptionValue("output_flag", bool(log))
    h.setOptionValue("log_to_console", False)
    if threads is not None:
        core = highspy._core._Highs  # noqa: SLF001
        if core.getThreadSchedulerNumThreads() not in (0, int(threads)):
            core.resetGlobalScheduler(True)
        h.setOptionValue("threads", int(threads))
    h.setOptionValue("random_seed", int(seed) % (2**31))
    return h


def highs(p: MilpParams, seed: int):
    """A HiGHS object with the MILP run's options (``params.log``, ``threads``, the MIP gaps)."""
    h = new_highs(seed, log=p.log, threads=p.threads)
    h.setOptionValue("mip_rel_gap", float(p.mip_rel_gap))
    h.setOptionValue("mip_abs_gap", float(p.mip_abs_gap))
    return h


def execute(h, budget: MaxRuntime, p: MilpParams) -> bool:
    """``h.run()`` within what is left of ``budget``; False if it was abandoned at the hard
    stop (:data:`mrta_opt.budget.HARD_STOP`; then ``h`` must not be touched again: HiGHS may
    still be running)."""
    left = budget.remaining()
    if left < p.presolve_min_time:
        h.setOptionValue("presolve", "off")
    elif left < p.probing_min_time:
        h.setOptionValue("presolve_rule_off", PROBING_RULES)
    h.setOptionValue("time_limit", max(0.01, left))
    hard = budget.hard_stop(HARD_STOP)
    stop = threading.Event()

    def interrupt(kind, message, data_out, data_in, user_data) -> None:
        if kind == highspy.cb.HighsCallbackType.kCallbackLogging:
            backend_log.stderr_text(message)
            return
        if data_in is not None and (stop.is_set() or hard.expired()):
            data_in.user_interrupt = True

    h.setCallback(interrupt, None)
    h.startCallback(highspy.cb.HighsCallbackType.kCallbackMipInterrupt)
    if p.log:
        h.startCallback(highspy.cb.HighsCallbackType.kCallbackLogging)
    # the thread keeps h (and the callback) alive if it is abandoned
    worker = threading.Thread(target=h.run, name="mrta-milp-highs", daemon=True)
    worker.start()
    worker.join(hard.remaining())
    if worker.is_alive():
        stop.set()  # HiGHS stops at its next interrupt check; its result is not waited for
        return False
    return True


def run(h, budget: MaxRuntime, start: np.ndarray | None, p: MilpParams):
    """Run HiGHS within what is left of ``budget``; (status, info, col values or None).
    status is None when the run was abandoned at the hard stop."""
    if start is not None:
        sol = highspy.HighsSolution()
        sol.col_value = list(start)
        sol.value_valid = True
        h.setSolution(sol)
    if not execute(h, budget, p):
        return None, None, None
    status, info = h.getModelStatus(), h.getInfo()
    values = np.asarray(h.getSolution().col_value) if info.primal_solution_status == 2 else None
    return status, info, values


def finish(h, trace: Trace, status, info, routes, extra: dict) -> SolveResult:
    if routes is not None:
        trace.offer(routes)
    else:
        trace.offer(tuple(() for _ in range(trace.instance.m)), 0.0)
    total = float(trace.instance.reward.sum())  # trivial bound: every cost is >= 0
    if status is None:
        return trace.result(
            optimal=False, bound=max(total, trace.best_value), info={"status": ABANDONED, "nodes": 0, **extra}
        )
    bound = float(info.mip_dual_bound)
    bound = min(total, bound) if math.isfinite(bound) else total
    bound = max(bound, trace.best_value)
    optimal, said = verdict(h, status, bound, trace)
    return trace.result(
        optimal=optimal,
        bound=bound,
        info={"status": said, "mip_gap": float(info.mip_gap), "nodes": int(info.mip_node_count), **extra},
    )
