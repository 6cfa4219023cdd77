"""``mrta report``: report.md, a self-contained index.html (figures embedded as data URIs),
every figure as PNG and PDF and every table as CSV and LaTeX beside them, written into a
temporary folder and renamed into place.

A report leads with the answer: a summary per instance set (the winner at each time budget,
who ties with it, a headline table and the quality-versus-latency figure), then the
definitions, the conditions the runs were made under (with the code versions that made them),
the integrity checks and the solvers' refusal reasons, then one section per set: rankings,
gaps, spreads and latencies are computed within a set (a rank on tiny instances says nothing
about one on CVRPLIB). With several sets the index links one page per set (``set-SLUG.html``
and ``.md``) instead of holding them all. Names from the store (instances, sets) are escaped
in Markdown and HTML (:func:`~mrta_opt.bench.tables.md_escape`).
"""

from __future__ import annotations

import base64
import html
import os
import shutil
import tempfile
from collections import Counter
from datetime import datetime, UTC
from pathlib import Path
from typing import Any, Sequence

from mrta_opt.bench import plots, tables
from mrta_opt.bench.gaps import REFERENCE_KINDS
from mrta_opt.bench.labels import label_of, variant_labels  # noqa: F401  (variant_labels re-exported)
from mrta_opt.bench.sections import (
    ReportData,
    SetData,
    collect,
    conditions_table,
    distance_gap_table_of,
    distance_ranking_table,
    episode_table,
    gap_by_size_table,
    latency_table_of,
    packages_table,
    quality_points,
    quality_table,
    ranking_table,
    reference_table,
)
from mrta_opt.bench.store import Store
from mrta_opt.bench.tables import Table, clean, md_escape
from mrta_opt.errors import InputError

__all__ = [
    "ReportData",
    "SetData",
    "collect",
    "render",
    "write_report",
    "ranking_text",
    "gap_text",
    "variant_labels",
    "write_dir",
]


# ---------------------------------------------------------------- tables
def set_tables(s: SetData, data: ReportData) -> list[Table]:
    """A set's tables in the order its section shows them."""
    out = []
    if s.rows:
        out.append(ranking_table(s))
        if s.distance_gaps:
            out.append(distance_ranking_table(s))
    if s.rows or s.episodes:
        out.append(quality_table(s, data.refs))
    if s.rows:
        out += [gap_by_size_table(s), latency_table_of(s)]
        if s.distance_gaps:
            out.append(distance_gap_table_of(s))
    if s.episodes:
        out.append(episode_table(s, data.refs))
    return out


def ranking_text(data: ReportData) -> str:
    """The rankings as aligned text for the terminal, one per set."""
    return "\n\n".join(f"{s.short}:\n{tables.text(ranking_table(s))}" for s in data.sets if s.rows)


def gap_text(data: ReportData) -> str:
    return "\n\n".join(f"{s.short}:\n{tables.text(gap_by_size_table(s))}" for s in data.sets if s.rows)


def reference_counts(data: ReportData) -> Counter:
    return Counter(r.kind for r in data.refs.values())


# ---------------------------------------------------------------- figures
def showcase_instance(s: SetData) -> str | None:
    """The instance for anytime curves and route maps: the largest with a feasible plan from
    all solvers but at most one."""
    solvers: dict[str, set] = {}
    size: dict[str, int] = {}
    for r in s.rows:
        if r.status == "ok" and r.feasible:
            solvers.setdefault(r.instance_sha256, set()).add(r.solver)
            size[r.instance_sha256] = r.n
    if not solvers:
        return None
    most = max(len(v) for v in solvers.values())
    # the largest instance that (nearly) every solver took: a solver refusing big instances
    # should not pull the showcase down to the smallest size
    return max(solvers, key=lambda x: (len(solvers[x]) >= most - 1, size[x], len(solvers[x]), x))


def routes_instance(s: SetData) -> str | None:
    """The instance for the route maps: where the solvers' plans differ most (most distinct
    plans among the best variants, then the widest spread of objectives, then the largest),
    among those (nearly) every best variant has a plan on; six maps of one plan say nothing."""
    import json

    best = set(best_variants(s))
    plans: dict[str, dict[str, tuple[int, str, float]]] = {}
    size: dict[str, int] = {}
    for r in s.rows:
        if r.status == "ok" and r.feasible and r.routes is not None and r.objective is not None and label_of(r) in best:
            mine = plans.setdefault(r.instance_sha256, {})
            cand = (r.seed, json.dumps(r.routes, sort_keys=True), float(r.objective))
            if label_of(r) not in mine or cand[0] < mine[label_of(r)][0]:
                mine[label_of(r)] = cand
            size[r.instance_sha256] = r.n
    if not plans:
        return None
    most = max(len(v) for v in plans.values())

    def score(sha: str) -> tuple:
        got = plans[sha].values()
        objs = [o for _, _, o in got]
        return (len(plans[sha]) >= most - 1, len({p for _, p, _ in got}), max(objs) - min(objs), size[sha], sha)

    return max(plans, key=score)


def best_variants(s: SetData) -> list[str]:
    """The best-ranked variant of each registered solver (one route map each, not one per
    time limit)."""
    seen: set[str] = set()
    out = []
    for label in s.order:
        base = s.base_of.get(label, label)
        if base not in seen:
            seen.add(base)
            out.append(label)
    return out


#: (file stem, caption, {"png": bytes, "pdf": bytes})
Figure = tuple[str, str, dict[str, bytes]]


def set_figures(store: Store, data: ReportData, s: SetData) -> list[Figure]:
    labels = s.order + sorted({label_of(r) for r in s.episodes} - set(s.order))
    styles = plots.solver_styles(labels, s.base_of)
    groups = plots.facets(s.order, s.time_limit_of)
    out: list[Figure] = []
    pts, front, what, when = quality_points(s, data.refs)
    if pts:
        out.append(
            (
                f"{s.slug}-quality-latency",
                f"Quality against decision time on {s.short}: one point per solver (its median), the whisker up to "
                "its p95 gap, hollow: median time to within 1 % for solvers that use their whole time limit; the "
                "Pareto front dashed",
                plots.encode(
                    plots.quality_latency_figure(
                        pts,
                        styles,
                        s.base_of,
                        front,
                        xlabel=when,
                        ylabel=what,
                        title=f"Quality vs decision time on {s.short}",
                    )
                ),
            )
        )
    if s.quality == "dgap" and any(r.dgap is not None for r in s.rows):
        out.append(
            (
                f"{s.slug}-distance-gap",
                f"Distance gap to the published optimum on {s.short}, per solver "
                "and instance (runs serving every task; lower is better)",
                plots.encode(
                    plots.gap_figure(
                        s.rows,
                        s.order,
                        styles,
                        groups,
                        value="dgap",
                        what="distance gap to published optimum",
                        by="instance_name",
                        by_label="instance",
                    )
                ),
            )
        )
    elif any(r.gap is not None for r in s.rows):
        out.append(
            (
                f"{s.slug}-gap",
                f"Optimality gap by solver and size on {s.short} (lower is better)",
                plots.encode(plots.gap_figure(s.rows, s.order, styles, groups)),
            )
        )
    if s.latency:
        out.append(
            (
                f"{s.slug}-latency",
                f"Wall time per solve against task count on {s.short} (log scale)",
                plots.encode(plots.latency_figure(s.latency, styles, groups)),
            )
        )
    sha = showcase_instance(s)
    if sha is not None:
        ref = data.refs.get(sha)
        rs = [r for r in s.rows if r.instance_sha256 == sha]
        name = rs[0].instance_name
        out.append(
            (
                f"{s.slug}-anytime",
                f"Anytime curves on {name}",
                plots.encode(plots.anytime_figure(rs, styles, groups, name, ref.value if ref else None)),
            )
        )
    sha = routes_instance(s)
    if sha is not None:
        rs = [r for r in s.rows if r.instance_sha256 == sha]
        name = rs[0].instance_name
        ok = [r for r in rs if r.status == "ok" and r.feasible]
        out.append(
            (
                f"{s.slug}-routes",
                f"Plans on {name}, where the solvers' plans differ most: one map per "
                "distinct plan (each solver's best-ranked variant; solvers with the same plan share a map)",
                plots.encode(
                    plots.routes_figure(
                        store.instance(sha),
                        ok,
                        best_variants(s),
                        value=s.quality,
                        what="distance gap" if s.quality == "dgap" else "gap",
                    )
                ),
            )
        )
    logged = [r for r in s.episodes if r.status == "ok" and (r.metrics or {}).get("events")]
    if logged:
        first = min(logged, key=lambda r: r.instance_name).instance_sha256
        eps = sorted((r for r in logged if r.instance_sha256 == first), key=lambda r: (label_of(r), r.seed))
        seen: dict[str, list] = {}
        for r in eps:
            seen.setdefault(label_of(r), (r.metrics or {})["events"])  # one episode per policy
        out.append(
            (
                f"{s.slug}-timeline",
                f"Robots' activity in one episode per policy on {eps[0].instance_name}",
                plots.encode(plots.timeline_figure(list(seen.items()), eps[0].instance_name)),
            )
        )
    return out


# ---------------------------------------------------------------- writing
#: bytes of PNG an index.html embeds before it links the remaining figures' files
EMBED_BUDGET = 3 * 1024 * 1024


class _Page:
    """Markdown and HTML written side by side, with a table of contents.

    :meth:`heading`, :meth:`para` and :meth:`items` take Markdown text (``**bold**``,
    `` `code` ``, backslash escapes): names from the store must go through
    :func:`~mrta_opt.bench.tables.md_escape` first. :meth:`table`, :meth:`figure` and
    :meth:`link` take plain text and escape it themselves."""

    def __init__(self) -> None:
        self.md: list[str] = []
        self.body: list[str] = []
        self.toc: list[tuple[int, str, str]] = []  # (level, anchor, text)
        self.embedded = 0  # PNG bytes embedded in the HTML so far
        self.toc_at = (0, 0)  # where the contents go in (md, body): see contents_here

    def contents_here(self) -> None:
        """Put the table of contents here (after the summary: the answer comes first)."""
        self.toc_at = (len(self.md), len(self.body))

    def heading(self, level: int, text: str, anchor: str) -> None:
        self.toc.append((level, anchor, text))
        self.md += [f'<a id="{anchor}"></a>', "", f"{'#' * level} {text}", ""]
        self.body.append(f'<h{level} id="{anchor}">{_md_inline(text)}</h{level}>')

    def para(self, text: str) -> None:
        self.md += [text, ""]
        self.body.append(f"<p>{_md_inline(text)}</p>")

    def items(self, items: Sequence[str], bad: bool = False) -> None:
        self.md += [f"- {x}" for x in items] + [""]
        cls = "bad" if bad else "ok"
        self.body.append(f'<ul class="{cls}">' + "".join(f"<li>{_md_inline(x)}</li>" for x in items) + "</ul>")

    def link(self, before: str, text: str, stem: str, after: str = "", html_stem: str | None = None) -> None:
        """A paragraph linking page ``stem`` (``stem.md`` from Markdown, ``stem.html`` or
        ``html_stem.html`` from HTML); ``before``/``after`` are Markdown, ``text`` plain."""
        target = html_stem or stem
        self.md += [f"{before}[{md_escape(text)}]({stem}.md) ([HTML]({target}.html)){after}", ""]
        self.body.append(
            f'<p>{_md_inline(before)}<a href="{target}.html">{html.escape(clean(text))}</a>{_md_inline(after)}</p>'
        )

    def files(self, entries: Sequence[tuple[Sequence[str], str]]) -> None:
        """One item per (file names, plain description), each name linked."""
        self.md += [
            "- " + ", ".join(f"[`{n}`]({n})" for n in names) + f": {md_escape(what)}" for names, what in entries
        ] + [""]
        self.body.append(
            '<ul class="ok">'
            + "".join(
                "<li>"
                + ", ".join(f'<a href="{n}"><code>{n}</code></a>' for n in names)
                + f": {html.escape(clean(what))}</li>"
                for names, what in entries
            )
            + "</ul>"
        )

    def table(self, t: Table, caption: bool = True) -> None:
        files = f"[CSV]({t.key}.csv), [LaTeX]({t.key}.tex)"
        if caption:
            self.md += [f"*{md_escape(t.title)}* ({files})", ""]
            self.body.append(
                f'<p class="cap">{html.escape(clean(t.title))} (<a href="{t.key}.csv">CSV</a>, '
                f'<a href="{t.key}.tex">LaTeX</a>)</p>'
            )
        self.md += [tables.markdown(t), ""]
        self.body.append(f'<div class="scroll">{tables.html_table(t)}</div>')

    def figure(self, stem: str, caption: str, enc: dict[str, bytes]) -> None:
        cap = md_escape(caption)
        self.md += [f"![{cap}]({stem}.png)", "", f"*{cap}* ([PDF]({stem}.pdf))", ""]
        # figures are embedded (a self-contained page) until EMBED_BUDGET bytes; later ones link
        # the PNG written beside the page, so a long report stays a few MiB
        self.embedded += len(enc["png"])
        uri = (
            "data:image/png;base64," + base64.b64encode(enc["png"]).decode()
            if self.embedded <= EMBED_BUDGET
            else f"{stem}.png"
        )
        text = html.escape(clean(caption))
        self.body.append(
            f'<figure><img src="{uri}" alt="{text}"><figcaption>'
            f'{text} (<a href="{stem}.pdf">PDF</a>)</figcaption></figure>'
        )

    def contents(self) -> tuple[list[str], str]:
        md = ["## Contents", ""]
        h = ["<nav><h2>Contents</h2><ul>"]
        for level, anchor, text in self.toc:
            if level > 3:
                continue
            md.append(f"{'  ' * (level - 2)}- [{text.replace('`', '')}](#{anchor})")
        md.append("")
        prev = 2
        for level, anchor, text in self.toc:
            if level > 3:
                continue
            if level > prev:
                h.append("<ul>")
            elif level < prev:
                h.append("</ul>")
            prev = level
            h.append(f'<li><a href="#{anchor}">{_md_inline(text)}</a></li>')
        h.append("</ul>" * (prev - 1) + "</nav>")
        return md, "".join(h)

    def document(self, title: str, lead: Sequence[str], toc: bool = True) -> dict[str, bytes]:
        """(report.md text, index.html text) of this page under ``title`` (plain) with the
        Markdown lines ``lead`` before the contents."""
        toc_md, toc_html = self.contents() if toc else ([], "")
        at_md, at_body = self.toc_at
        md = (
            [f"# {md_escape(title)}", ""]
            + [line + "  " for line in lead]
            + [""]
            + self.md[:at_md]
            + toc_md
            + self.md[at_md:]
        )
        body = (
            [f"<h1>{html.escape(clean(title))}</h1>"]
            + [f"<p>{_md_inline(line)}</p>" for line in lead]
            + self.body[:at_body]
            + [toc_html]
            + self.body[at_body:]
        )
        doc = (
            "<!doctype html><html><head><meta charset='utf-8'><title>"
            + html.escape(clean(title))
            + "</title><style>"
            + _CSS
            + "</style></head><body>"
            + "\n".join(body)
            + "</body></html>\n"
        )
        return {"md": "\n".join(md).encode(), "html": doc.encode()}


# ---------------------------------------------------------------- the summary
#: Solvers a set's headline table shows at most (the winners and the Pareto front always).
HEADLINE_ROWS = 8


def _cells(t: Table, row: tuple) -> dict[str, Any]:
    return dict(zip(t.head, row))


def winner_lines(s: SetData, rank_table: Table) -> list[str]:
    """Markdown lines: the best solver at each time budget of a set, and who ties with it."""
    rows = [_cells(rank_table, r) for r in rank_table.rows]
    by_limit: dict[float, list[dict[str, Any]]] = {}
    for r in rows:
        by_limit.setdefault(r["time limit (s)"], []).append(r)
    out = []
    for limit in sorted(by_limit, key=lambda x: (x is None, x or 0.0)):
        rs = [r for r in by_limit[limit] if r["median gap"] is not None]
        if not rs:
            continue
        best = rs[0]
        tied = [r["solver"] for r in rs[1:] if r["rank"] == best["rank"]]
        budget = f"{limit:g} s" if limit is not None else "any time limit"
        line = (
            f"**{budget}**: **{md_escape(best['solver'])}**, median gap {tables.fmt(best['median gap'], 'pct')}"
            f" (p95 {tables.fmt(best['p95 gap'], 'pct')}), solved to the reference "
            f"{tables.fmt(best['solved to ref.'], 'pct')}, median time "
            f"{tables.fmt(best['median time (s)'], 'num')} s"
        )
        if best["refused"]:
            line += f" (over the instances it took: it refused {best['refused']} run(s))"
        if tied:
            line += f"; tied on gap with {', '.join(md_escape(t) for t in tied)}, and the fastest of them"
        out.append(line)
    return out


def headline_table(s: SetData, rank_table: Table, quality: Table) -> Table:
    """The summary's table of a set: rank, gaps and time of the winners at each time budget,
    the Pareto front and the best-ranked others, at most :data:`HEADLINE_ROWS` (+ those)."""
    front = {r[0] for r in quality.rows if r[-1] == "yes"}
    rows = [_cells(rank_table, r) for r in rank_table.rows]
    firsts: dict[Any, str] = {}
    for r in rows:
        firsts.setdefault(r["time limit (s)"], r["solver"])
    keep = set(firsts.values()) | front
    shown = [r for i, r in enumerate(rows) if r["solver"] in keep or i < HEADLINE_ROWS]
    head = (
        "rank",
        "solver",
        "time limit (s)",
        "median gap",
        "p95 gap",
        "solved to ref.",
        "median time (s)",
        "Pareto front",
    )
    out = tuple(
        (
            r["rank"],
            r["solver"],
            r["time limit (s)"],
            r["median gap"],
            r["p95 gap"],
            r["solved to ref."],
            r["median time (s)"],
            "yes" if r["solver"] in front else "no",
        )
        for r in shown
    )
    more = len(rows) - len(shown)
    return Table(
        f"{s.slug}-headline",
        f"Headline on {s.short}: best first" + (f" ({more} more solvers in the full ranking)" if more > 0 else ""),
        head,
        ("int", "str", "num", "pct", "pct", "pct", "num", "str"),
        out,
    )


# ---------------------------------------------------------------- pages
def _set_section(page: _Page, s: SetData, ts: list[Table], figs: list[Figure], level: int) -> None:
    n_inst = len(s.instances)
    within = "this part of the set (its instances ran other jobs than the rest)" if s.part[1] > 1 else "this set"
    page.para(
        f"{n_inst} instances, {len(s.rows)} static runs, {len(s.episodes)} episodes; "
        f"{len(s.order) or len({r['solver'] for r in s.episodes})} solver variants ranked within {within}."
    )
    qvl = [f for f in figs if f[0].endswith("-quality-latency")]
    for t in ts:
        page.heading(level, md_escape(t.title.split(": ")[0]), t.key)
        page.table(t)
        if t.key.endswith("-quality-latency") and qvl:
            page.figure(*qvl[0])
    rest = [f for f in figs if f not in qvl]
    if rest:
        page.heading(level, f"Figures on {md_escape(s.short)}", f"{s.slug}-figures")
        for f in rest:
            page.figure(*f)


def _definitions(data: ReportData) -> list[str]:
    kinds = reference_counts(data)
    kinds_line = ", ".join(f"{k}: {kinds[k]}" for k in REFERENCE_KINDS if kinds[k]) or "no instances"
    return [
        f"Reference per instance: {kinds_line}. Gap = (reference − objective) / |reference|; "
        "certified = both exact solvers proved the same optimum; proven = one solver proved it; "
        "colgen bound = no proof: the column-generation upper bound (so the gap bounds the true gap); "
        "best-known = best feasible stored run or best\\_known.json; bound = relaxation upper bound.",
        "Each instance set has its own section: ranks, gaps and spreads are computed within the set. "
        "Solvers are ranked by median gap, then mean gap; solvers tied on both share a rank and the faster "
        "(median wall time) is listed first. Spread across seeds: the 95 % Student-t interval of the "
        "per-seed mean gap, where a solver ran several seeds. Quality against decision time: the whisker "
        "reaches the p95 gap; a hollow marker is the median time to within 1 % of the reference of a solver "
        "that uses its whole time limit (an anytime solver).",
    ]


def render(store: Store, data: ReportData, title: str) -> dict[str, bytes]:
    """Every file of the report. One set: everything on index.html / report.md, the summary
    first. Several sets (or parts): the index holds the summary of each set, the conditions and
    the integrity checks, and links a page per set (``set-SLUG.html`` / ``.md``) with its
    tables, figures and references."""
    from mrta_opt.bench.failures import error_lines, refusal_lines

    n_status = Counter(r.status for r in data.runs)
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    errors = error_lines(data.runs)
    refusals = refusal_lines(data.runs)
    split = len(data.sets) > 1
    built = []
    for s in data.sets:
        ts = set_tables(s, data)
        built.append((s, ts, set_figures(store, data, s)))
    all_tables: list[Table] = [t for _, ts, _ in built for t in ts]
    figures: list[Figure] = [f for _, _, figs in built for f in figs]
    lead = [
        f"Results store: {md_escape(data.db)}; generated {when}.",
        f"{len(data.refs)} instances in {len({s.name for s in data.sets})} set(s), {len(data.runs)} runs "
        f"({', '.join(f'{k} {v}' for k, v in sorted(n_status.items()))}); integrity failures: "
        f"**{len(data.failures)}**; solver errors: **{len(errors)}**; refusal reasons: **{len(refusals)}**.",
    ]
    codes = {(r.code_tree, r.code_commit) for r in data.runs}
    if len(codes) > 1:  # rows from several versions of the code side by side: say so up front
        lead.append(
            f"**The runs were made by {len(codes)} versions of the code** (one of them may be unknown: "
            "stored before code versions were recorded); see the code row under Conditions."
        )
    page = _Page()
    page.heading(2, "Summary", "summary")
    problems = data.failures + errors
    if problems:  # a ranking over infeasible plans or crashed runs is no answer: say so first
        page.items(
            [
                f"**{len(data.failures)} integrity failure(s), {len(errors)} solver error(s)**: the results "
                "below are not to be trusted until they are fixed (all of them under Integrity)"
            ]
            + [md_escape(x) for x in problems[:5]]
            + ([f"... and {len(problems) - 5} more"] if len(problems) > 5 else []),
            bad=True,
        )
    for s, ts, figs in built:
        page.heading(3, md_escape(s.title), f"summary-{s.slug}")
        by_key = {t.key: t for t in ts}
        rank = by_key.get(f"{s.slug}-ranking")
        quality = by_key.get(f"{s.slug}-quality-latency")
        if rank is not None and quality is not None:
            page.items(winner_lines(s, rank))
            head = headline_table(s, rank, quality)
            all_tables.append(head)
            page.table(head)
        elif s.episodes:
            page.para("Dynamic episodes only: the episode table ranks the policies.")
        for f in figs:
            if f[0].endswith("-quality-latency"):
                page.figure(*f)
        if split:
            page.link("All tables and figures of this set: ", f"set {s.short}", f"set-{s.slug}")

    page.contents_here()
    page.heading(2, "Definitions", "definitions")
    for line in _definitions(data):
        page.para(line)
    cond = conditions_table(data)
    all_tables.append(cond)
    page.heading(2, "Conditions", "conditions")
    page.table(cond)
    page.heading(2, "Integrity", "integrity")
    page.items(
        [md_escape(x) for x in data.failures + errors]
        or ["none: every plan feasible, exact solvers agree, no run beats a proven optimum, no solver raised"],
        bad=bool(data.failures or errors),
    )
    page.heading(2, "Refusals", "refusals")
    page.para(
        "A solver may decline an instance (too large for it, another resource count than it was trained for): "
        "not a failure, but it explains why a solver has fewer runs. Each distinct reason:"
    )
    page.items([md_escape(x) for x in refusals] or ["none: every solver took every instance"])

    out: dict[str, bytes] = {}
    refs = reference_table(data)
    if split:
        page.heading(2, "Sets", "sets")
        for s, _, _ in built:
            page.link(
                "",
                s.short,
                f"set-{s.slug}",
                f": {len(s.instances)} instances, {len(s.rows)} static runs, {len(s.episodes)} episodes",
            )
        for s, ts, figs in built:
            sub = _Page()
            sub.link("Back to the ", "summary and conditions", "report", html_stem="index")
            sub.heading(2, md_escape(s.title), f"set-{s.slug}")
            _set_section(sub, s, ts, figs, 3)
            mine = reference_table(data, s.instance_shas)
            mine = Table(
                f"{s.slug}-references", f"Reference per instance of {s.short}", mine.head, mine.kinds, mine.rows
            )
            all_tables.append(mine)
            sub.heading(3, "References per instance", f"{s.slug}-references")
            sub.table(mine)
            doc = sub.document(f"{title}: {s.short}", [f"Results store: {md_escape(data.db)}; generated {when}."])
            out[f"set-{s.slug}.md"], out[f"set-{s.slug}.html"] = doc["md"], doc["html"]
    else:
        for s, ts, figs in built:
            page.heading(2, md_escape(s.title), f"set-{s.slug}")
            _set_section(page, s, ts, figs, 3)
        all_tables.append(refs)
        page.heading(2, "References per instance", "references")
        page.table(refs)
    pkgs = packages_table(data)
    all_tables.append(pkgs)
    page.heading(2, "Package versions", "packages")
    page.table(pkgs)
    page.heading(2, "Files", "files")
    page.para(
        "Every table as CSV (raw numbers: percentages in %, an interval as mean and half-width "
        "columns, an empty cell where there is no value) and LaTeX (booktabs); every figure as PNG and PDF:"
    )
    entries: list[tuple[Sequence[str], str]] = []
    if split:
        entries += [([f"set-{s.slug}.md", f"set-{s.slug}.html"], f"the page of set {s.short}") for s in data.sets]
    entries += [([f"{t.key}.csv", f"{t.key}.tex"], t.title) for t in all_tables]
    entries += [([f"{stem}.png", f"{stem}.pdf"], cap) for stem, cap, _ in figures]
    page.files(entries)

    doc = page.document(title, lead)
    out["report.md"], out["index.html"] = doc["md"], doc["html"]
    out.update(tables.write_tables(all_tables))
    for stem, _, enc in figures:
        for ext, blob in enc.items():
            out[f"{stem}.{ext}"] = blob
    return out


def _md_inline(text: str) -> str:
    """HTML of one line of the report's Markdown: backslash escapes, `` `code` `` and
    ``**bold**``; everything else is text (escaped)."""
    out: list[str] = []
    code = strong = False
    i = 0
    while i < len(text):
        ch = text[i]
        if ch == "\\" and i + 1 < len(text) and not code:
            out.append(html.escape(text[i + 1]))
            i += 2
            continue
        if ch == "`":
            out.append("</code>" if code else "<code>")
            code = not code
        elif text.startswith("**", i) and not code:
            out.append("</strong>" if strong else "<strong>")
            strong = not strong
            i += 1
        else:
            out.append(html.escape(ch))
        i += 1
    return "".join(out) + ("</code>" if code else "") + ("</strong>" if strong else "")


_CSS = """body{font-family:system-ui,sans-serif;max-width:1300px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1.2em;font-size:13px}th,td{border:1px solid #ccc;padding:3px 8px;
text-align:right}th{background:#f2f2f2}td.l,th.l{text-align:left}
div.scroll{overflow-x:auto}h2{border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:2em}
p.cap{color:#555;font-size:14px;margin-bottom:0}nav{background:#f7f7f7;padding:.5em 1.5em;border:1px solid #e3e3e3}
nav h2{border:0;margin:.3em 0}nav ul{margin:.2em 0}
ul.bad li{color:#b00}img{max-width:100%}figure{margin:1.5em 0}figcaption{color:#555;font-size:14px}"""


#: Always written by the report writer; every other file it writes is linked from report.md
#: (figures, their PDFs, table CSV/LaTeX), which is how an earlier report's files are told
#: from someone else's.
REPORT_FILES = ("report.md", "index.html")


def _linked_files(report_md: Path) -> set[str]:
    """Plain file names that ``report_md`` links to (``](name)``)."""
    import re

    try:
        with open(report_md, "rb") as fh:
            text = fh.read(64 * 2**20).decode("utf-8", errors="replace")
    except OSError:
        return set()
    return {t for t in re.findall(r"\]\(([^)\s]+)\)", text) if "/" not in t and "\\" not in t}


def report_target(out: str | os.PathLike) -> Path:
    """The folder a report at ``out`` is written to: ``out`` made absolute, or where it points
    when it is a symbolic link (the link itself is left as it is)."""
    path = Path(os.path.abspath(out))
    return path.resolve() if path.is_symlink() else path


def check_report_dir(out: str | os.PathLike, db: str | os.PathLike | None = None, extra: Sequence[str] = ()) -> None:
    """InputError unless ``out`` is free, an empty folder or an earlier report: ``report.md``
    and nothing but regular files it links to, ``REPORT_FILES`` or names in ``extra`` (what
    is about to be written); always when the results store ``db`` lies inside ``out``."""
    target = report_target(out)
    if db is not None:
        store = Path(os.path.abspath(db)).resolve()
        if store == target or target in store.parents:
            raise InputError(
                str(out), f"holds the results store {db}: the report would replace it; choose another --out"
            )
    if target.exists() and not target.is_dir():
        raise InputError(str(out), "exists and is not a directory")
    if not target.is_dir():
        return
    entries = list(target.iterdir())
    if not entries:
        return
    if not (target / "report.md").is_file():
        raise InputError(
            str(out), "is a folder that holds no earlier report (no report.md); choose a new or empty folder"
        )
    known = set(REPORT_FILES) | set(extra) | _linked_files(target / "report.md")
    foreign = sorted(e.name for e in entries if e.is_symlink() or not e.is_file() or e.name not in known)
    if foreign:
        raise InputError(
            str(out),
            f"holds files the report does not write ({', '.join(foreign[:3])}"
            f"{', ...' if len(foreign) > 3 else ''}), which replacing it would delete; "
            "choose a new or empty folder",
        )


def write_dir(out: Path, files: dict[str, bytes], db: str | os.PathLike | None = None) -> None:
    """Write ``files`` into a temp folder beside ``out`` and swap it into place, so a reader
    never sees a half-written report.

    Only an empty folder or an earlier report (``report.md`` and nothing but report files) is
    replaced: the swap deletes what stood at ``out``, so a mistyped ``--out`` must not take a
    file, the results store or someone's folder with it. A symbolic link at ``out`` stays and
    the report replaces the folder it points to.
    """
    check_report_dir(out, db, extra=list(files))
    target = report_target(out)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(str(out), f"cannot write here ({exc.strerror or exc})") from None
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        old = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
            os.rmdir(old)
            os.replace(target, old)
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; a report is for reading
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_report(
    db: str | os.PathLike,
    out: str | os.PathLike,
    *,
    title: str = "mrta-opt benchmark report",
    bounds: bool = True,
    sets: Sequence[str] | None = None,
) -> Path:
    """Read the store read-only (it must be an mrta-opt store of this schema) and write the
    report; relaxation bounds computed on the way are then cached in the store when it is
    writable, and simply not cached when it is not."""
    dbp = Path(db)
    check_report_dir(Path(out), dbp)  # before the (slow) bounds, not after
    if not dbp.is_file():
        raise InputError("--db", f"{dbp}: no such results store")
    with Store(dbp, readonly=True) as store:
        data = collect(store, bounds=bounds, sets=sets)
        files = render(store, data, title)
        pending = list(store.pending_bounds.values())
    out = Path(out)
    write_dir(out, files, dbp)
    if pending:
        _cache_bounds(dbp, pending)
    return out


def _cache_bounds(db: Path, rows: list[tuple]) -> None:
    import sqlite3

    try:
        with Store(db) as store:
            for row in rows:
                store.put_bound(*row[:5])
    except (InputError, sqlite3.Error, OSError):
        pass  # a read-only or busy store: the next report computes them again
