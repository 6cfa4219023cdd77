"""``mrta plot``: an instance's map and, given a solution, each robot's route, as PNG or PDF."""

import sys
from pathlib import Path

from mrta_opt.errors import InputError

EXAMPLES = """examples:
  mrta plot instances/tiny/uniform-n6-m2-k3-s0.json -o map.png            # the map alone
  mrta solve inst.json --solver ortools -o sol.json && mrta plot inst.json sol.json -o plan.pdf"""

FORMATS = (".png", ".pdf")
#: Robots named in the legend up to this many (more: the colours alone).
LEGEND_MAX = 20


def register(sub) -> None:
    p = sub.add_parser(
        "plot",
        help="draw an instance and a solution's routes (PNG or PDF)",
        description="Draw the map of an mrta-instance/1: robots' start positions (squares, one "
        "colour each), tasks (dots, size ~ reward) and, given an mrta-solution/1, each "
        "robot's route in its colour (the report's route-map style). The title gives "
        "the evaluator's objective, not the file's claim. The format follows -o's suffix.",
        epilog=EXAMPLES,
    )
    p.add_argument("instance", help="mrta-instance/1 JSON file")
    p.add_argument("solution", nargs="?", default=None, help="mrta-solution/1 JSON file (optional)")
    p.add_argument("-o", "--out", dest="output", required=True, metavar="PATH", help="out.png or out.pdf")
    p.add_argument("--title", default=None, help="figure title (default: instance, sizes and objective)")
    p.add_argument("--dpi", type=int, default=150, help="PNG resolution")
    p.set_defaults(func=run)


def run(args) -> int:
    from mrta_opt.commands.options import load_instance
    from mrta_opt.io import refuse_overwrite, write_atomic

    suffix = Path(args.output).suffix.lower()
    if suffix not in FORMATS:
        raise InputError("--out", f"expected a path ending in .png or .pdf, got {args.output!r}")
    if not 10 <= args.dpi <= 1200:
        raise InputError("--dpi", f"expected 10..1200, got {args.dpi}")
    refuse_overwrite(args.output, {"instance": args.instance, "solution": args.solution})
    inst = load_instance(args.instance)
    routes, ev, solver = None, None, None
    if args.solution is not None:
        from mrta_opt.evaluator import evaluate
        from mrta_opt.solution import Solution

        sol = Solution.load(args.solution)
        if sol.instance and inst.name and sol.instance != inst.name:
            print(
                f"mrta plot: warning: {args.solution} is a solution of instance {sol.instance!r}, "
                f"but {args.instance} is {inst.name!r}",
                file=sys.stderr,
            )
        ev = evaluate(inst, sol.routes)
        unknown = [v for v in ev.violations if v.kind in ("unknown_robot", "unknown_task")]
        if unknown:
            raise InputError(
                f"{args.solution}: {unknown[0].message.split(':')[0]}",
                unknown[0].message.split(": ", 1)[1] + f" (not in {args.instance})",
            )
        routes, solver = sol.routes, sol.solver
    data = render(inst, routes, ev, solver, title=args.title, fmt=suffix[1:], dpi=args.dpi)
    write_atomic(args.output, data)
    print(
        f"plotted {inst.name or args.instance}" + (f" with {solver}'s plan" if solver else "") + f" -> {args.output}",
        file=sys.stderr,
    )
    return 0


def render(
    inst, routes, ev=None, solver: str | None = None, *, title: str | None = None, fmt: str = "png", dpi: int = 150
) -> bytes:
    """The figure's bytes (``fmt`` png or pdf): :func:`mrta_opt.plotting.draw_plan` on one axes."""
    import io

    import matplotlib.pyplot as plt

    from mrta_opt.plotting import draw_plan, robot_colour, style_map_axes

    fig, ax = plt.subplots(figsize=(7.0, 6.0), layout="constrained")
    try:
        draw_plan(ax, inst, routes)
        style_map_axes(ax)
        ax.set_aspect("equal", adjustable="box")  # the whole map, its edge drawn
        pad = 0.02 * max(inst.width, inst.height)
        ax.set_xlim(
            min(0.0, *inst.robot_pos[:, 0], *inst.task_pos[:, 0]) - pad,
            max(inst.width, *inst.robot_pos[:, 0], *inst.task_pos[:, 0]) + pad,
        )
        ax.set_ylim(
            min(0.0, *inst.robot_pos[:, 1], *inst.task_pos[:, 1]) - pad,
            max(inst.height, *inst.robot_pos[:, 1], *inst.task_pos[:, 1]) + pad,
        )
        ax.add_patch(plt.Rectangle((0, 0), inst.width, inst.height, fill=False, ls=":", lw=0.8, ec="grey"))
        if title is None:
            title = f"{inst.name or 'instance'} (n={inst.n}, m={inst.m})"
            if ev is not None:
                status = "feasible" if ev.feasible else f"INFEASIBLE: {len(ev.violations)} violations"
                title += (
                    f"\n{solver}: objective {ev.objective:.6g} ({status}), "
                    f"{ev.tasks_served}/{inst.n} tasks, {ev.robots_used}/{inst.m} robots"
                )
        ax.set_title(title, fontsize=9)
        if 0 < inst.m <= LEGEND_MAX:
            for i, rid in enumerate(inst.robot_ids):
                n_tasks = len((routes or {}).get(rid, ()))
                ax.scatter(
                    [],
                    [],
                    marker="s",
                    s=45,
                    color=robot_colour(i),
                    edgecolors="black",
                    label=f"{rid} ({n_tasks} tasks)" if routes is not None else rid,
                )
            ax.legend(
                loc="upper left",
                bbox_to_anchor=(1.01, 1.0),
                fontsize=7,
                frameon=False,
                title="robots (squares: start)",
                title_fontsize=7,
            )
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=dpi, metadata={"Software": None} if fmt == "png" else {"CreationDate": None})
        return buf.getvalue()
    finally:
        plt.close(fig)
