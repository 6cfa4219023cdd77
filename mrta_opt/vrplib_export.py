"""A plan as a VRPLIB ``.sol`` file (the inverse of :func:`mrta_opt.vrplib_import.read_vrplib_solution`).

Node numbering: customer ``c`` (``c = 1..n``) is task ``c - 1`` of the instance, in the order
of its ``tasks`` list (for an instance made by ``mrta import-vrplib``, task ``T{j}`` is the
``.vrp`` file's ``j``-th customer, so the numbers are CVRPLIB's own); the depot, node 0, is
not written. One ``Route #r`` line per robot that serves at least one task, in the
instance's robot order; a comment line names each route's robot, since VRPLIB routes carry no
vehicle (each robot starts from its own position in a multi-robot instance). ``Cost``: the
evaluator's distance cost when the instance is a CVRP one (one depot shared by every robot,
closed routes, one resource, no activation cost: as ``mrta import-vrplib`` makes them), so it
matches CVRPLIB's published costs; otherwise the plan's objective (eq. 4: reward -
activation - distance, to be maximised). A comment line says which. Comment lines start with
``#``, which VRPLIB readers (``vrplib.read_solution``) skip.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from mrta_opt.errors import InputError
from mrta_opt.evaluator import Evaluation, evaluate
from mrta_opt.instance import Instance


def is_cvrp(inst: Instance) -> bool:
    """One depot shared by every robot, closed routes, one resource, no activation cost."""
    return (
        inst.m > 0
        and inst.k == 1
        and inst.return_to_start
        and not np.any(inst.activation_cost)
        and bool(np.all(inst.robot_pos == inst.robot_pos[0]))
    )


def _number(x: float) -> int | float:
    return int(round(x)) if abs(x - round(x)) < 1e-9 else float(x)


def vrplib_routes(inst: Instance, routes) -> tuple[list[str], list[list[int]]]:
    """(robot ids, customer-numbered routes) of the non-empty robots, in the instance's robot order."""
    robots, out = [], []
    for rid in inst.robot_ids:
        tasks = list(routes.get(rid, ()))
        if tasks:
            robots.append(rid)
            out.append([inst.task_index(t) + 1 for t in tasks])
    return robots, out


def solution_text(inst: Instance, routes, *, source: str = "") -> tuple[str, Evaluation]:
    """The ``.sol`` text of ``routes`` (robot id -> task ids; checked by the evaluator) and its
    evaluation. Raises InputError for a plan the evaluator does not accept (unknown ids,
    a task served twice, capacity exceeded): a VRPLIB solution is a feasible plan."""
    import vrplib  # a core dependency; imported here so `import mrta_opt` stays light

    ev = evaluate(inst, routes)
    if ev.violations:
        v = ev.violations[0]
        more = f" (and {len(ev.violations) - 1} more)" if len(ev.violations) > 1 else ""
        raise InputError(
            f"{source or 'solution'}: {v.message.split(': ', 1)[0]}",
            f"{v.message.split(': ', 1)[-1]}{more}; only a feasible plan exports",
        )
    robots, numbered = vrplib_routes(inst, routes)
    cvrp = is_cvrp(inst)
    cost = _number(ev.distance_cost if cvrp else ev.objective)
    with tempfile.TemporaryDirectory(prefix="mrta-export-") as tmp:
        path = Path(tmp) / "plan.sol"
        vrplib.write_solution(path, numbered, data={"Cost": cost})
        body = path.read_text(encoding="utf-8")
    unserved = inst.n - ev.tasks_served
    head = [
        f"# mrta-opt plan of {inst.name or 'an instance'}: customer c = task c-1 of its tasks list "
        f"(1 = {inst.task_ids[0] if inst.n else '-'}), depot 0 not written",
        "# Cost: the evaluator's distance cost (a CVRP instance: one depot, closed routes)"
        if cvrp
        else f"# Cost: the plan's objective (eq. 4, maximised; distance cost {ev.distance_cost:.6g}): "
        "not a CVRP instance",
        "# robots: " + (", ".join(f"route {r + 1} = {rid}" for r, rid in enumerate(robots)) or "none used"),
    ]
    if unserved:
        head.append(f"# {unserved} of {inst.n} tasks not served")
    return "\n".join(head) + "\n" + body, ev


def write_solution(path: str | os.PathLike, inst: Instance, routes, *, source: str = "") -> Evaluation:
    """Write the ``.sol`` file atomically (see :func:`solution_text`)."""
    from mrta_opt.io import write_atomic

    text, ev = solution_text(inst, routes, source=source)
    write_atomic(path, text)
    return ev
