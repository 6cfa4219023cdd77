"""What failed in a sweep, said in a few lines: stored solver errors grouped by (solver,
headline), for ``mrta bench`` (printed after the run, and ``--check`` fails on them) and for
the report's Integrity section.

A worker stores the last 4000 characters of the traceback; its headline is the exception line
(``ValueError: ...``), not ``Traceback (most recent call last):``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping

#: Instances named in one group's line; the rest are counted.
SHOWN_INSTANCES = 3


def headline(error: str | None) -> str:
    """The one line that says what went wrong: a traceback's exception line, else the first line."""
    lines = [ln.strip() for ln in (error or "").splitlines() if ln.strip()]
    if not lines:
        return "(no message)"
    if lines[0].startswith("Traceback (most recent call last)") or lines[-1].split(":", 1)[0].endswith(
        ("Error", "Exception", "Interrupt", "Exit")
    ):
        return lines[-1]
    return lines[0]


@dataclass(frozen=True)
class ErrorGroup:
    solver: str
    headline: str
    instances: tuple[str, ...]  # in the order first seen, one entry per failed run

    def line(self) -> str:
        names = list(dict.fromkeys(self.instances))
        shown = ", ".join(names[:SHOWN_INSTANCES]) + (
            f" and {len(names) - SHOWN_INSTANCES} more" if len(names) > SHOWN_INSTANCES else ""
        )
        runs = len(self.instances)
        return f"{self.solver} on {shown} ({runs} run{'s' * (runs != 1)}): {self.headline}"


def refusal_reason(r: Mapping[str, Any]) -> str:
    """A refusal's reason without the ``solver: S does not support INSTANCE:`` prefix (the
    group's line names the solver and the instances)."""
    head = headline(r.get("error"))
    prefix = f"solver: {r['solver']} does not support {r['instance_name']}: "
    return head[len(prefix) :] if head.startswith(prefix) else head


def error_groups(runs: Iterable[Mapping[str, Any]], status: str = "error") -> list[ErrorGroup]:
    """Runs with ``status`` ('error', or 'refused': the solver's reason) grouped by (solver,
    headline), most frequent first. Refusals whose reasons differ only in their numbers (``this
    instance has n = 15`` / ``n = 20``) are one group, its line the first reason after "e.g."."""
    import re

    groups: dict[tuple[str, str], list[str]] = {}
    heads: dict[tuple[str, str], list[str]] = {}
    for r in runs:
        if r.get("status") != status:
            continue
        head = refusal_reason(r) if status == "refused" else headline(r.get("error"))
        key = (str(r["solver"]), re.sub(r"\d+(\.\d+)?", "#", head) if status == "refused" else head)
        groups.setdefault(key, []).append(str(r["instance_name"]))
        heads.setdefault(key, []).append(head)
    out = [
        ErrorGroup(
            solver,
            heads[(solver, k)][0] if len(set(heads[(solver, k)])) == 1 else f"e.g. {heads[(solver, k)][0]}",
            tuple(names),
        )
        for (solver, k), names in groups.items()
    ]
    return sorted(out, key=lambda g: -len(g.instances))


def error_lines(runs: Iterable[Mapping[str, Any]]) -> list[str]:
    """One line per distinct error (the report's Integrity section lists these)."""
    return [f"solver error: {g.line()}" for g in error_groups(runs)]


def refusal_lines(runs: Iterable[Mapping[str, Any]]) -> list[str]:
    """One line per distinct refusal reason (a solver declining an instance: not a failure,
    but a reader must see why a solver has fewer runs)."""
    return [f"refused: {g.line()}" for g in error_groups(runs, "refused")]


def stored_errors(store: Any, keys: Iterable[tuple] | None = None, status: str = "error") -> list[dict[str, Any]]:
    """Error rows (or ``status`` rows: 'refused') of ``store`` (a
    :class:`~mrta_opt.bench.store.Store`), limited to the job keys ``keys``
    (:attr:`~mrta_opt.bench.jobs.Job.key`) when given: the errors of one ``mrta bench``
    invocation, whether its jobs ran now or failed in an earlier run and were skipped."""
    wanted = None if keys is None else set(keys)
    cur = store.conn.execute(
        "SELECT kind, instance_sha256, solver, params, seed, time_limit, instance_name, "
        "status, error FROM runs WHERE status = ? ORDER BY id",
        (status,),
    )
    out = []
    for row in cur:
        row = tuple(row)
        if wanted is None or row[:6] in wanted:
            out.append({"solver": row[2], "instance_name": row[6], "seed": row[4], "status": row[7], "error": row[8]})
    return out
