"""``python -m paper {all,train,report} --budget NAME -o DIR [--jobs N] [--only LIST]
[--runs DIR] [--root DIR]``: the paper's experiments (Table 2's learned arms, Fig. 6–10) as one
command, run from a checkout (``paper`` is not installed with ``mrta_opt`` / ``learned``).

``train`` runs the training queue (resumable; runs in ``--runs``, default the budget's
``runs_dir``, log in ``<runs>/queue.log``); ``report`` builds ``-o`` (figures, per-experiment
CSV and markdown tables, README.md, claims.md) from whatever runs exist, partial runs
reported as partial; ``all`` does both. Every path is handed in: ``-o``, ``--runs`` and
``--root`` (the checkout whose ``instances/`` and ``reports/full`` Table 2 reads; default the
current directory); relative ones are relative to the current directory.

``python -m paper readings {train,report} --budget NAME`` trains and evaluates the paper's
readings as named variants (:mod:`paper.readings`).

``python -m paper envb [-o DIR] [--budget envb]`` evaluates the Env B runs at the paper's budget
(:mod:`paper.envb`).

``python -m paper ceiling [-o DIR] [--root DIR]`` recomputes the distance-blind ceiling
(:mod:`paper.ceiling`: ``ceiling.csv``, ``ceiling-length.csv``, table2.md's section).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from mrta_opt.errors import InputError
from mrta_opt.io import write_atomic
from paper import ablations, budget as B, claims as C, generalization, runs as R

#: --only names, in queue order (Table 2's arms first, Env B's Fig. 8 last).
NAMES = ("table2", "fig6", "fig7", "fig9", "fig10", "fig8", "fig10-B")


def queue(budget: B.Budget, only: tuple[str, ...]) -> list[R.Run]:
    out: list[R.Run] = []
    for name in only:
        if name == "table2":
            out += R.table2_runs(budget)
        elif name in generalization.SPECS:
            out += generalization.runs(budget, name)
        else:
            out += ablations.runs(budget, name)
    return out


def parse_only(text: str | None) -> tuple[str, ...]:
    if text is None:
        return NAMES
    names = [x.strip() for x in text.split(",") if x.strip()]
    if not names:
        raise InputError(
            "--only",
            f"expected a comma-separated subset of {','.join(NAMES)}, got {text!r} "
            "(leave --only out for every experiment)",
        )
    bad = [x for x in names if x not in NAMES]
    if bad or not names:
        raise InputError("--only", f"unknown experiment {bad[0] if bad else text!r} (known: {', '.join(NAMES)})")
    return tuple(n for n in NAMES if n in names)


def parse_arms(text: str | None, runs: list[R.Run]) -> tuple[str, ...] | None:
    """``--arms``: run-key prefixes (``experiment[/arm[/seedK]]``); each must match a run of the
    queue ``--only`` gives."""
    if text is None:
        return None
    prefixes = tuple(x.strip().rstrip("/") for x in text.split(",") if x.strip())
    if not prefixes:
        raise InputError("--arms", f"expected comma-separated run-key prefixes, got {text!r}")
    for p in prefixes:
        if not any(r.key == p or r.key.startswith(p + "/") for r in runs):
            raise InputError("--arms", f"{p!r} matches no run of the queue (e.g. {runs[0].key if runs else '-'})")
    return prefixes


def filter_arms(runs: list[R.Run], arms: tuple[str, ...] | None) -> list[R.Run]:
    if arms is None:
        return runs
    return [r for r in runs if any(r.key == p or r.key.startswith(p + "/") for p in arms)]


#: The file that marks a folder as a report of this command: ``-o`` must be new, empty or hold it
#: (it wrote README.md and claims.md into any folder: ``-o .`` replaced a checkout's README).
MARKER = ".learned-experiments.json"  # its name from before the move to paper/: old reports stay ours


def check_folder(path: Path, flag: str) -> None:
    """``path`` may be a folder or not exist yet; a file is an InputError naming ``flag``."""
    for p in (path, *path.parents):
        if p.exists():
            if not p.is_dir():
                raise InputError(flag, f"{p} is a file, expected a folder" + ("" if p == path else f" above {path}"))
            break


def check_report_folder(out: Path, budget: B.Budget, partial: bool) -> None:
    """``-o``: a new or empty folder, or a report of this command (its marker file) of the same
    budget (a partial report, ``--only``, merges into it)."""
    check_folder(out, "-o")
    if not out.is_dir() or not any(out.iterdir()):
        return
    marker = out / MARKER
    if not marker.is_file():
        raise InputError("-o", f"{out} holds files this command did not make (no {MARKER}); name a new or empty folder")
    try:
        made = json.loads(marker.read_text(encoding="utf-8")).get("budget")
    except (OSError, ValueError, AttributeError):
        raise InputError("-o", f"{marker} is not this command's marker (expected JSON with a budget)") from None
    if made != budget.name:
        what = "a partial report would mix budgets" if partial else "it would be replaced"
        raise InputError(
            "-o", f"{out} is a report of budget {made!r}, not {budget.name!r}: {what} (name another folder)"
        )


def write_marker(out: Path, budget: B.Budget) -> None:
    write_atomic(out / MARKER, json.dumps({"made_by": "python -m paper", "budget": budget.name}) + "\n")


def table2_claims(
    budget: B.Budget, out: Path, jobs: int, from_tables: bool = False, root: Path = Path(".")
) -> list[C.Claim]:
    """Table 2 through :mod:`paper.table2` (``run`` then ``claim_rows``; with
    ``from_tables`` only ``claim_rows`` of the report's table2.json)."""
    try:
        from paper import table2
    except ImportError as exc:
        return [C.Claim("T2", "Table 2", "Table 2 comparison", "Table 2", reason=f"table2 module missing ({exc})")]
    try:
        if not from_tables:
            table2.run(budget, out, jobs, runs_dir=budget.runs_dir, root=root)
        elif (out / "table2.json").is_file():  # table2.md from its own table (and ceiling.csv)
            from mrta_opt.io import read_json
            from paper.table2 import render

            write_atomic(out / "table2.md", render.markdown(read_json(out / "table2.json"), out) + "\n")
        rows = table2.claim_rows(out)
    except Exception as exc:  # reported as a row: the rest of the report still gets built
        return [
            C.Claim(
                "T2",
                "Table 2",
                "Table 2 comparison",
                "Table 2",
                reason=f"table2 failed: {type(exc).__name__}: {str(exc)[:200]}",
            )
        ]
    claims: list[C.Claim] = []
    for i, r in enumerate(rows, 1):
        c = C.from_dict(r)
        c.id, c.figure = c.id or f"T2.{i}", c.figure or "Table 2"
        c.budget = c.budget or (
            f"budget {budget.name}: Env A arms {budget.episodes_of('table2-A')} episodes, Env B "
            f"{budget.episodes_of('table2-B')} (paper: 1000), {len(budget.seeds)} seeds; "
            "table2.md"
        )
        claims.append(c)
    from paper import ceiling

    row = ceiling.claim_row(out)  # the distance-blind ceiling (issue 21), from ceiling.csv when present
    if row is not None:
        claims.append(C.from_dict(row))
    from paper import readings

    claims += [C.from_dict(r) for r in readings.claim_rows(out)]  # the readings (issue 21), from readings.csv
    return claims


def build_report(
    budget: B.Budget,
    out: Path,
    only: tuple[str, ...],
    jobs: int,
    *,
    command: str,
    train_wall: float | None,
    from_tables: bool = False,
    root: Path = Path("."),
) -> list[C.Claim]:
    """The report of ``only`` in ``out``; a partial one (``only`` not every experiment) keeps the
    other experiments' claims of the report already there. ``from_tables``: figures, tables and
    claims from the report's own CSVs and table2.json (no training runs needed; README.md is
    left as it is)."""
    out.mkdir(parents=True, exist_ok=True)
    write_marker(out, budget)
    old = C.read(out)
    new: list[C.Claim] = []
    walls: dict[str, float] = {}
    for name in only:
        t0 = time.perf_counter()
        if name == "table2":
            rows = table2_claims(budget, out, jobs, from_tables, root)
        elif name in generalization.SPECS:
            rows = generalization.report(budget, out, _tables(out, name) if from_tables else None, name)
        else:
            rows = ablations.report(name, budget, out, _tables(out, name) if from_tables else None)
        for c in rows:
            c.experiment = name
        new += rows
        walls[name] = time.perf_counter() - t0
    claims = C.merge(old, new, only, NAMES) if set(only) != set(NAMES) else new
    kept = len(claims) - len(new)
    rs = queue(budget, NAMES)
    status = {r.key: R.status(r, budget.runs_dir) for r in rs}
    runs_text = (
        f"Training runs: {sum(s == 'done' for s in status.values())} of {len(status)} done; details in README.md."
        if not from_tables
        else "Rebuilt from the report's own tables (curves.csv, final.csv, table2.json): the training runs "
        "are not in git; README.md describes them."
    )
    header = (
        f"Built by `{command}` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; budget "
        f"**{budget.name}** ({budget.note}). {runs_text}"
        + (f" {kept} rows of other experiments kept from the report already here." if kept else "")
    )
    C.write(out, claims, header=header, smoke=budget.smoke)
    if not from_tables:
        write_readme(out, budget, only, rs, status, command=command, train_wall=train_wall, report_walls=walls)
    return claims


def _tables(out: Path, name: str) -> Any:
    from paper.report import Tables

    return Tables.read(out / name)


def _run_walls(rs: list[R.Run], runs_dir: str) -> dict[str, float]:
    out = {}
    for r in rs:
        try:
            out[r.key] = float(json.loads((r.out(runs_dir) / "run.json").read_text())["wall_s"])
        except (OSError, ValueError, KeyError):
            pass
    return out


def _queue_span(log: Path) -> str:
    """The training queue's passes and span, from its log (timestamps open every line)."""
    try:
        lines = [ln for ln in log.read_text(encoding="utf-8").splitlines() if ln[:4].isdigit()]
    except OSError:
        return "No training queue log."
    starts = [ln.split()[0] for ln in lines if " queue: " in ln]
    if not lines or not starts:
        return "No training queue log."
    return (
        f"Training queue (`{log.name}`): {len(starts)} invocations, first {starts[0]}, last line "
        f"{lines[-1].split()[0]}."
    )


def _rates(rs: list[R.Run], runs_dir: str, walls: dict[str, float]) -> list[str]:
    """Measured training throughput per experiment and arm (episodes / training wall s)."""
    acc: dict[tuple[str, str], list[float]] = {}
    for r in rs:
        done, w = R.episodes_done(r.out(runs_dir)), walls.get(r.key)
        if done and w:
            acc.setdefault((r.experiment, f"{r.arm} ({r.config['family']}, {r.env})"), []).append(done / w)
    return [f"| {e} | {a} | {sum(v) / len(v):.2f} | {len(v)} |" for (e, a), v in acc.items()]


NOTES = (
    "- Table 2's learned arms: `table2-A/{three-layer,sac-flat,two-stage}` trained on `paper-table2` (Env A) and "
    "`table2-B/{three-layer,two-stage}` on `paper-table2-dynamic` (Env B), from "
    "`learned/configs/three_layer/paper-static.toml`, `sac_flat/sac-flat.toml`, `two_stage/two-stage.toml`, "
    "`three_layer/paper-dynamic.toml`, `two_stage/two-stage-dynamic.toml` with the family's sizes; "
    "`paper/table2/` evaluates their checkpoints beside the classical baselines (`table2.md`).",
    "- Fig. 6-8: `global` (the three layers) against `selection-only` (`global_layer = false`: robots select in "
    "turn from the shared task set). The global arm is evaluated with the paper's decode (argmax of π, the "
    "checkpoint's `global_decode`) and, as a named variant of the same checkpoints, the capacity-aware packing "
    "decode (`-pack` rows). Fig. 6's line is `milp` (the budget's `optimum_time_limit` per instance) on the "
    "held-out instances; the legend says how many it proved optimal.",
    "- Fig. 9: the allocation layers train on the eq. 13 reward, which does not involve the visiting order, so "
    "both arms share the trained networks: each checkpoint is evaluated with the Sequence layer (pointer network; "
    "insertion + 2-opt as a second line) and without it (pick order). Panel (a) is then identical by construction.",
    "- Fig. 10: source `paper-static`, targets `paper-static-new-tasks` / `-new-robots` / `-new-both` "
    "(mrta_opt/generate/paper.py); Env A, because an Env B episode cost 4-8 Env A episodes when this was decided "
    "(10:25 UTC; 2-3 in the final runs' rates below, after the simulator got faster) and Fig. 10 needs 7 runs "
    "per seed, so the robots' arrival frequency (Env B only) is not varied. "
    "Zero-shot = the fine-tuning run's episode-0 point (the source's final networks on the target).",
    "- Fig. 10 in Env B (`fig10-B`, as the paper runs it): source `paper-dynamic`, targets "
    "`paper-dynamic-new-tasks` / `-new-robots` (resources replaced and the robots' appearance frequency doubled: "
    "a group every 15 time units instead of 30) / `-new-both`; reference bar `rolling:greedy` episodes.",
    "- Every curve point is the greedy policy on held-out instances (seeds 0..N-1 of the family; training uses "
    "seeds >= 10^6), scored by the evaluator (Env A) or the simulator (Env B).",
)


def write_readme(
    out: Path,
    budget: B.Budget,
    only,
    rs: list[R.Run],
    status: dict[str, str],
    *,
    command: str,
    train_wall: float | None,
    report_walls: dict[str, float],
) -> None:
    walls = _run_walls(rs, budget.runs_dir)
    lines = [
        "# The paper's experiments, reproduced on this machine",
        "",
        f"Built by `{command}` (UTC {time.strftime('%Y-%m-%d %H:%M', time.gmtime())}).",
        "",
        "Rebuild (resumable: finished runs and curve points are skipped):",
        "",
        "```bash",
        f".venv/bin/python -m paper all --budget {budget.name} -o {out} --jobs 2",
        "```",
        "",
        "`claims.md` opens with the verdict counts and has one short row per claim (its numbers, reason and "
        "budget in `claims-detail.md`); each experiment's folder has its figure (PNG and PDF), `curves.csv`, "
        "`final.csv`, `summary.csv` and `table.md`.",
        "",
        "## What each experiment is",
        "",
        *NOTES,
        "",
        "## Budget",
        "",
        f"**{budget.name}**: {budget.note}.",
        "",
        "| experiment | episodes per run | paper |",
        "|---|---|---|",
    ]
    for e in B.EXPERIMENTS:
        lines.append(f"| {e} | {budget.episodes_of(e)} | 1000 |")
    lines += [
        f"| fig10 fine-tuning | {budget.finetune_episodes} | 200–300 |",
        "",
        f"Training seeds per arm: {list(budget.seeds)}; held-out instances: seeds 0–"
        f"{budget.eval_instances - 1} of each family (Env A), 0–{budget.eval_instances_dynamic - 1} (Env B); "
        f"curve points every episodes/{budget.curve_points}; sizes: "
        f"{dict(budget.sizes) or 'the families own'}; config overrides: {dict(budget.overrides) or 'none'}.",
        "",
        "## Machine",
        "",
        f"{platform.platform()}, Python {platform.python_version()}, {os.cpu_count()} CPU cores shared with "
        "other work; torch 1 thread per run, runs in parallel processes (`--jobs`).",
        "",
    ]
    if train_wall is not None:
        lines.append(f"Training queue wall time in this invocation: {train_wall:.0f} s.")
    lines.append(_queue_span(Path(budget.runs_dir) / "queue.log"))
    lines += [
        "Report build time per experiment (s): " + ", ".join(f"{k} {v:.0f}" for k, v in report_walls.items()),
        "",
        "Training throughput measured in these runs (episodes per second of a run's own training wall "
        "time, one torch thread, two runs at once beside other work on the 2 cores):",
        "",
        "| experiment | arm (family, env) | episodes/s | runs |",
        "|---|---|---|---|",
        *_rates(rs, budget.runs_dir, walls),
        "",
        "## Runs",
        "",
        "| run | status | training wall s |",
        "|---|---|---|",
    ]
    for r in rs:
        w = walls.get(r.key)
        lines.append(f"| {r.key} | {status[r.key]} | {'' if w is None else f'{w:.0f}'} |")
    write_atomic(out / "README.md", "\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    args_in = sys.argv[1:] if argv is None else argv
    if args_in[:1] == ["ceiling"]:  # the distance-blind ceiling: no training, no budget
        from paper import ceiling

        return ceiling.main(args_in[1:])
    if args_in[:1] == ["readings"]:  # the paper's readings as trained variants (paper/readings.py)
        from paper import readings

        return readings.main(args_in[1:])
    if args_in[:1] == ["envb"]:  # Env B at the paper's 1000 episodes, evaluated (paper/envb.py)
        from paper import envb

        return envb.main(args_in[1:])
    ap = argparse.ArgumentParser(prog="python -m paper", description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("all", "train", "report"))
    ap.add_argument("--budget", default="tiny", help=f"one of {', '.join(B.BUDGETS)}")
    ap.add_argument(
        "-o",
        "--out",
        default=None,
        help="report folder: new, empty or an earlier report of this command (default: the budget's "
        "report_dir; tiny: runs/paper-tiny/report, full: reports/paper)",
    )
    ap.add_argument("--jobs", type=int, default=1, help="runs trained at once (processes, 1 torch thread each)")
    ap.add_argument("--only", default=None, help=f"comma-separated subset of {','.join(NAMES)}")
    ap.add_argument(
        "--arms", default=None, help="comma-separated run-key prefixes kept from the queue (e.g. table2-B,fig8/global)"
    )
    ap.add_argument("--runs", default=None, help="training runs folder (default: the budget's runs_dir)")
    ap.add_argument(
        "--root",
        default=".",
        help="the checkout Table 2 reads instances/ and reports/full from (default: the current directory)",
    )
    ap.add_argument(
        "--from-tables",
        action="store_true",
        help="report only: rebuild figures and claims from the report's own CSVs and table2.json",
    )
    args = ap.parse_args(argv)
    try:
        budget = B.get(args.budget)
        if args.runs is not None:
            if not args.runs:
                raise InputError("--runs", "expected a folder, got ''")
            budget = budget.replace(runs_dir=args.runs)
        only = parse_only(args.only)
        arms = parse_arms(args.arms, queue(budget, only))
        if args.jobs < 1:
            raise InputError("--jobs", f"expected an integer >= 1, got {args.jobs}")
        if args.from_tables and args.action != "report":
            raise InputError("--from-tables", f"only with the report action, got {args.action!r}")
        out = Path(args.out if args.out is not None else budget.report_dir)
        if args.out == "":
            raise InputError("-o", "expected a folder, got ''")
        check_folder(Path(budget.runs_dir), "--runs")
        if not args.root or not Path(args.root).is_dir():
            raise InputError(
                "--root",
                f"expected the checkout's folder, got {args.root!r}" + ("" if not args.root else " (not a folder)"),
            )
        if args.action in ("all", "report"):
            check_report_folder(out, budget, partial=set(only) != set(NAMES))
            if args.from_tables and not (out / MARKER).is_file():
                raise InputError("-o", f"--from-tables rebuilds an existing report; {out} has none")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    command = "python -m paper " + " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    train_wall = None
    failed: list[str] = []
    if args.action in ("all", "train"):
        t0 = time.perf_counter()
        res = R.run_queue(
            filter_arms(queue(budget, only), arms),
            budget.runs_dir,
            jobs=args.jobs,
            log=Path(budget.runs_dir) / "queue.log",
            echo=lambda s: print(s, file=sys.stderr, flush=True),
        )
        train_wall = time.perf_counter() - t0
        failed = [k for k, v in res.items() if not v.get("ok")]
        print(f"training queue: {len(res)} runs, {len(failed)} failed, {train_wall:.0f} s", file=sys.stderr)
    if args.action in ("all", "report"):
        try:
            claims = build_report(
                budget,
                out,
                only,
                args.jobs,
                command=command,
                train_wall=train_wall,
                from_tables=args.from_tables,
                root=Path(args.root),
            )
        except InputError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(f"{out}/claims.md: {len(claims)} claims ({', '.join(f'{k} {v}' for k, v in C.counts(claims).items())})")
    if failed:
        print(
            f"error: {len(failed)} training runs failed: {', '.join(failed)} (details in "
            f"{Path(budget.runs_dir) / 'queue.log'})",
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
