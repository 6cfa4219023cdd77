"""``mrta report``: report.md, a self-contained index.html (figures embedded as data URIs),
every figure as PNG and PDF and every table as CSV and LaTeX beside them, written into a
temporary folder and renamed into place.

A report opens with the conditions the runs were made under and the integrity checks, then
gives one section per instance set: rankings, gaps, spreads and latencies are computed within
a set (a rank on tiny instances says nothing about one on CVRPLIB), each with its
quality-versus-latency figure. References per instance and package versions close it.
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
from typing import Sequence

from mrta_opt.bench import plots, tables
from mrta_opt.bench.gaps import REFERENCE_KINDS
from mrta_opt.bench.labels import label_of, variant_labels  # noqa: F401  (variant_labels re-exported)
from mrta_opt.bench.sections import (ReportData, SetData, collect, conditions_table, distance_gap_table_of,
                                     distance_ranking_table, episode_table, gap_by_size_table,
                                     latency_table_of, packages_table, quality_points, quality_table,
                                     ranking_table, reference_table)
from mrta_opt.bench.store import Store
from mrta_opt.bench.tables import Table
from mrta_opt.errors import InputError

__all__ = ["ReportData", "SetData", "collect", "render", "write_report", "ranking_text", "gap_text",
           "variant_labels", "write_dir"]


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
        if r["status"] == "ok" and r["feasible"]:
            solvers.setdefault(r["instance_sha256"], set()).add(r["solver"])
            size[r["instance_sha256"]] = r["n"]
    if not solvers:
        return None
    most = max(len(v) for v in solvers.values())
    # the largest instance that (nearly) every solver took: a solver refusing big instances
    # should not pull the showcase down to the smallest size
    return max(solvers, key=lambda x: (len(solvers[x]) >= most - 1, size[x], len(solvers[x]), x))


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
        out.append((f"{s.slug}-quality-latency",
                    f"Quality against decision time on {s.short}: one point per solver, the Pareto front dashed",
                    plots.encode(plots.quality_latency_figure(pts, styles, s.base_of, front, xlabel=when, ylabel=what,
                                                              title=f"Quality vs decision time on {s.short}"))))
    if s.quality == "dgap" and any(r["dgap"] is not None for r in s.rows):
        out.append((f"{s.slug}-distance-gap", f"Distance gap to the published optimum on {s.short}, per solver "
                    "and instance (runs serving every task; lower is better)",
                    plots.encode(plots.gap_figure(s.rows, s.order, styles, groups, value="dgap",
                                                  what="distance gap to published optimum",
                                                  by="instance_name", by_label="instance"))))
    elif any(r["gap"] is not None for r in s.rows):
        out.append((f"{s.slug}-gap", f"Optimality gap by solver and size on {s.short} (lower is better)",
                    plots.encode(plots.gap_figure(s.rows, s.order, styles, groups))))
    if s.latency:
        out.append((f"{s.slug}-latency", f"Wall time per solve against task count on {s.short} (log scale)",
                    plots.encode(plots.latency_figure(s.latency, styles, groups))))
    sha = showcase_instance(s)
    if sha is not None:
        ref = data.refs.get(sha)
        rs = [r for r in s.rows if r["instance_sha256"] == sha]
        name = rs[0]["instance_name"]
        out.append((f"{s.slug}-anytime", f"Anytime curves on {name}",
                    plots.encode(plots.anytime_figure(rs, styles, groups, name, ref.value if ref else None))))
        ok = [r for r in rs if r["status"] == "ok" and r["feasible"]]
        out.append((f"{s.slug}-routes", f"Plans on {name}, one map per solver (its best-ranked variant)",
                    plots.encode(plots.routes_figure(store.instance(sha), ok, best_variants(s), value=s.quality,
                                                     what="distance gap" if s.quality == "dgap" else "gap"))))
    logged = [r for r in s.episodes if r["status"] == "ok" and (r["metrics"] or {}).get("events")]
    if logged:
        first = min(logged, key=lambda r: r["instance_name"])["instance_sha256"]
        eps = sorted((r for r in logged if r["instance_sha256"] == first), key=lambda r: (label_of(r), r["seed"]))
        seen: dict[str, list] = {}
        for r in eps:
            seen.setdefault(label_of(r), r["metrics"]["events"])  # one episode per policy
        out.append((f"{s.slug}-timeline", f"Robots' activity in one episode per policy on {eps[0]['instance_name']}",
                    plots.encode(plots.timeline_figure(list(seen.items()), eps[0]["instance_name"]))))
    return out


# ---------------------------------------------------------------- writing
#: bytes of PNG an index.html embeds before it links the remaining figures' files
EMBED_BUDGET = 3 * 1024 * 1024


class _Page:
    """Markdown and HTML written side by side, with a table of contents."""

    def __init__(self) -> None:
        self.md: list[str] = []
        self.body: list[str] = []
        self.toc: list[tuple[int, str, str]] = []  # (level, anchor, text)
        self.embedded = 0  # PNG bytes embedded in the HTML so far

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

    def table(self, t: Table, caption: bool = True) -> None:
        files = f"[CSV]({t.key}.csv), [LaTeX]({t.key}.tex)"
        if caption:
            self.md += [f"*{t.title}* ({files})", ""]
            self.body.append(f'<p class="cap">{html.escape(t.title)} (<a href="{t.key}.csv">CSV</a>, '
                             f'<a href="{t.key}.tex">LaTeX</a>)</p>')
        self.md += [tables.markdown(t), ""]
        self.body.append(f'<div class="scroll">{tables.html_table(t)}</div>')

    def figure(self, stem: str, caption: str, enc: dict[str, bytes]) -> None:
        self.md += [f"![{caption}]({stem}.png)", "", f"*{caption}* ([PDF]({stem}.pdf))", ""]
        # figures are embedded (a self-contained page) until EMBED_BUDGET bytes; later ones link
        # the PNG written beside the page, so a long all-sets report stays a few MiB
        self.embedded += len(enc["png"])
        uri = ("data:image/png;base64," + base64.b64encode(enc["png"]).decode()
               if self.embedded <= EMBED_BUDGET else f"{stem}.png")
        self.body.append(f'<figure><img src="{uri}" alt="{html.escape(caption)}"><figcaption>'
                         f'{html.escape(caption)} (<a href="{stem}.pdf">PDF</a>)</figcaption></figure>')

    def contents(self) -> tuple[list[str], str]:
        md = ["## Contents", ""]
        h = ['<nav><h2>Contents</h2><ul>']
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


def render(store: Store, data: ReportData, title: str) -> dict[str, bytes]:
    from mrta_opt.bench.failures import error_lines  # solver errors: one line per distinct error

    kinds = reference_counts(data)
    kinds_line = ", ".join(f"{k}: {kinds[k]}" for k in REFERENCE_KINDS if kinds[k]) or "no instances"
    n_status = Counter(r["status"] for r in data.runs)
    when = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    errors = error_lines(data.runs)
    intro = [f"Results store: `{data.db}`; generated {when}.",
             f"{len(data.refs)} instances in {len({s.name for s in data.sets})} set(s), {len(data.runs)} runs "
             f"({', '.join(f'{k} {v}' for k, v in sorted(n_status.items()))}).",
             f"Reference per instance: {kinds_line}. Gap = (reference − objective) / |reference|; "
             "certified = both exact solvers proved the same optimum; proven = one solver proved it; "
             "colgen bound = no proof: the column-generation upper bound (so the gap bounds the true gap); "
             "best-known = best feasible stored run or best_known.json; bound = relaxation upper bound.",
             "Each instance set has its own section: ranks, gaps and spreads are computed within the set. "
             "Spread across seeds: the 95 % Student-t interval of the per-seed mean gap, where a solver ran "
             "several seeds.",
             f"Integrity failures: **{len(data.failures)}**; solver errors: **{len(errors)}**."]
    page = _Page()
    all_tables: list[Table] = []
    figures: list[Figure] = []

    cond = conditions_table(data)
    all_tables.append(cond)
    page.heading(2, "Conditions", "conditions")
    page.table(cond)

    page.heading(2, "Integrity", "integrity")
    # the integrity failures, then (E1's hook) each distinct solver error in one line
    page.items(data.failures + errors or ["none: every plan feasible, exact solvers agree, no run beats a "
                                          "proven optimum, no solver raised"], bad=bool(data.failures or errors))

    for s in data.sets:
        page.heading(2, s.title, f"set-{s.slug}")
        n_inst = len(s.instances)
        within = "this part of the set (its instances ran other jobs than the rest)" if s.part[1] > 1 else "this set"
        page.para(f"{n_inst} instances, {len(s.rows)} static runs, {len(s.episodes)} episodes; "
                  f"{len(s.order) or len({r['solver'] for r in s.episodes})} solver variants ranked within {within}.")
        ts = set_tables(s, data)
        figs = set_figures(store, data, s)
        all_tables += ts
        figures += figs
        qvl = [f for f in figs if f[0].endswith("-quality-latency")]
        for t in ts:
            page.heading(3, t.title.split(": ")[0], t.key)
            page.table(t)
            if t.key.endswith("-quality-latency") and qvl:
                page.figure(*qvl[0])
        rest = [f for f in figs if f not in qvl]
        if rest:
            page.heading(3, f"Figures on {s.short}", f"{s.slug}-figures")
            for f in rest:
                page.figure(*f)

    refs = reference_table(data)
    pkgs = packages_table(data)
    all_tables += [refs, pkgs]
    page.heading(2, "References per instance", "references")
    page.table(refs)
    page.heading(2, "Package versions", "packages")
    page.table(pkgs)
    page.heading(2, "Files", "files")
    page.para("Every table above as CSV (raw numbers: percentages in %, an interval as mean and half-width "
              "columns, an empty cell where there is no value) and LaTeX (booktabs); every figure as PNG and PDF:")
    page.items([f"`{t.key}.csv`, `{t.key}.tex`: {t.title}" for t in all_tables]
               + [f"`{stem}.png`, `{stem}.pdf`: {cap}" for stem, cap, _ in figures])

    toc_md, toc_html = page.contents()
    md = [f"# {title}", ""] + [line + "  " for line in intro] + [""] + toc_md + page.md
    body = ([f"<h1>{html.escape(title)}</h1>"] + [f"<p>{_md_inline(line)}</p>" for line in intro]
            + [toc_html] + page.body)
    doc = ("<!doctype html><html><head><meta charset='utf-8'><title>" + html.escape(title) +
           "</title><style>" + _CSS + "</style></head><body>" + "\n".join(body) + "</body></html>\n")
    files: dict[str, bytes] = {"report.md": "\n".join(md).encode(), "index.html": doc.encode()}
    files.update(tables.write_tables(all_tables))
    for stem, _, enc in figures:
        for ext, blob in enc.items():
            files[f"{stem}.{ext}"] = blob
    return files


def _md_inline(text: str) -> str:
    out = html.escape(text)
    parts = out.split("`")
    out = "".join(f"<code>{p}</code>" if i % 2 else p for i, p in enumerate(parts))
    parts = out.split("**")
    return "".join(f"<strong>{p}</strong>" if i % 2 else p for i, p in enumerate(parts))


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


def check_report_dir(out: str | os.PathLike, db: str | os.PathLike | None = None,
                     extra: Sequence[str] = ()) -> None:
    """InputError unless ``out`` is free, an empty folder or an earlier report: ``report.md``
    and nothing but regular files it links to, ``REPORT_FILES`` or names in ``extra`` (what
    is about to be written); always when the results store ``db`` lies inside ``out``."""
    target = report_target(out)
    if db is not None:
        store = Path(os.path.abspath(db)).resolve()
        if store == target or target in store.parents:
            raise InputError(str(out), f"holds the results store {db}: the report would replace it; "
                             "choose another --out")
    if target.exists() and not target.is_dir():
        raise InputError(str(out), "exists and is not a directory")
    if not target.is_dir():
        return
    entries = list(target.iterdir())
    if not entries:
        return
    if not (target / "report.md").is_file():
        raise InputError(str(out), "is a folder that holds no earlier report (no report.md); "
                         "choose a new or empty folder")
    known = set(REPORT_FILES) | set(extra) | _linked_files(target / "report.md")
    foreign = sorted(e.name for e in entries if e.is_symlink() or not e.is_file() or e.name not in known)
    if foreign:
        raise InputError(str(out), f"holds files the report does not write ({', '.join(foreign[:3])}"
                         f"{', ...' if len(foreign) > 3 else ''}), which replacing it would delete; "
                         "choose a new or empty folder")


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


def write_report(db: str | os.PathLike, out: str | os.PathLike, *, title: str = "mrta-opt benchmark report",
                 bounds: bool = True, sets: Sequence[str] | None = None) -> Path:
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
