import csv
import io
import json
import re

import pytest

from bench_helpers import CheatingSolver, EmptySolver, FakeExact, GreedyTestSolver, RefusingSolver
from mrta_opt.bench.executors import InlineExecutor
from mrta_opt.bench.jobs import InstanceRef, make_jobs
from mrta_opt.bench.runner import run_jobs
from mrta_opt.bench.store import Store
from mrta_opt.cli import main


def _bench(db, make_instance, solvers):
    refs = [InstanceRef.from_instance(make_instance(n, 2, seed=s), set_name="t") for n, s in ((4, 0), (6, 1), (8, 2))]
    with Store(db) as st:
        run_jobs(make_jobs(refs, solvers, [0], 1.0), st, InlineExecutor(), progress=False)


def test_report_files_ranking_and_self_contained_html(tmp_path, make_instance, capsys):
    db = tmp_path / "r.sqlite"
    _bench(db, make_instance, [EmptySolver(), GreedyTestSolver(), RefusingSolver(), FakeExact()])
    out = tmp_path / "reports" / "x"
    assert main(["report", "--db", str(db), "--out", str(out), "--no-bounds"]) == 0
    assert "index.html" in capsys.readouterr().out
    names = sorted(p.name for p in out.iterdir())
    figs = ["t-anytime", "t-gap", "t-latency", "t-quality-latency", "t-routes"]
    tabs = [
        "conditions",
        "packages",
        "references",
        "t-gap-by-size",
        "t-headline",
        "t-latency",
        "t-quality-latency",
        "t-ranking",
    ]
    assert names == sorted(
        ["index.html", "report.md"]
        + [f + e for f in figs for e in (".png", ".pdf")]
        + [t + e for t in tabs for e in (".csv", ".tex")]
    )
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for pdf in out.glob("*.pdf"):
        assert pdf.read_bytes()[:5] == b"%PDF-"
    md = (out / "report.md").read_text()
    assert "integrity failures: **0**" in md and "proven: 3" in md
    # the answer first: the summary (winner, headline table, Pareto figure) before definitions and conditions
    assert md.index("## Summary") < md.index("## Definitions") < md.index("## Conditions") < md.index("\n## Set t")
    summary = md.split("## Summary")[1].split("## Definitions")[0]
    # three solvers tie at 0 %; the fastest of them leads, and which one that is depends on the
    # machine's timing, so the test checks the rule, not the name: the lead is one of the tied,
    # the line names the other two, and a lead that refused runs says so
    lead = re.search(r"\*\*1 s\*\*: \*\*([\w-]+)\*\*", summary).group(1)
    tied = {"test-greedy", "test-fake-exact", "test-refuse"}
    assert lead in tied
    a, b = sorted(tied - {lead})
    assert f"tied on gap with {a}, {b}" in summary or f"tied on gap with {b}, {a}" in summary
    assert ("it refused 2 run(s)" in summary) == (lead == "test-refuse")
    assert "](t-quality-latency.png)" in summary and "*Headline on t: best first*" in summary
    # the refusal's reason is in the report, not only in the store
    refusals = md.split("## Refusals")[1].split("<a id=")[0]
    assert "refused: test-refuse on" in refusals and r"n=6 \> 5" in refusals  # ">" escaped in Markdown
    ranking = md.split("### Ranking on t")[1].split("<a id=")[0]
    ranked = re.findall(r"^\| \d+ \| ([\w-]+) \|", ranking, flags=re.M)
    # the greedy plan is what FakeExact "proves", so the empty plan must rank last
    assert set(ranked) == {"test-empty", "test-greedy", "test-refuse", "test-fake-exact"}
    assert ranked[-1] == "test-empty"
    assert "| test-refuse | 6 | 1 |" in md  # the refused size shows up, not hidden
    for f in figs:  # every figure shown, and its PDF linked
        assert "![" in md and f"]({f}.png)" in md and f"({f}.pdf)" in md
    page = (out / "index.html").read_text()
    assert page.count("data:image/png;base64,") == len(figs) + 1  # the Pareto figure in the summary too
    # the summary is the first thing on the page (the contents come after it)
    assert page.index("<h2") == page.index('<h2 id="summary">') < page.index("<nav>")
    assert not re.search(r"""src=["'](?!data:)""", page)  # nothing loaded from outside the file
    # rewriting replaces the folder whole (stale files go) and leaves no temp folders behind
    from mrta_opt.bench.report import write_dir

    write_dir(out, {"report.md": b"new"})
    assert sorted(p.name for p in out.iterdir()) == ["report.md"]
    assert (out / "report.md").read_bytes() == b"new"
    assert sorted(p.name for p in out.parent.iterdir()) == ["x"]


def test_report_puts_integrity_failures_on_top(tmp_path, make_instance):
    db = tmp_path / "r.sqlite"
    _bench(db, make_instance, [GreedyTestSolver(), CheatingSolver()])
    from mrta_opt.bench.report import write_report

    out = write_report(db, tmp_path / "rep", bounds=False)
    md = (out / "report.md").read_text()
    head, _, rest = md.partition("\n## Set t")
    summary = head.split("## Summary")[1].split("## Definitions")[0]
    assert "integrity failure(s)" in summary and "test-cheat" in summary
    assert rest and "integrity failures: **" in head and "integrity failures: **0**" not in head
    assert "test-cheat" in head and "infeasible plan" in head
    assert main(["report", "--db", str(tmp_path / "none.sqlite"), "--out", str(tmp_path / "o")]) == 2


def _two_set_store(tmp_path, make_instance):
    """Set a: two instances, fake-exact and empty, seeds 0 and 1. Set b: two instances with a
    published distance (best_known.json, as instances/cvrplib), greedy and empty at 1 s, and a
    third instance that ran greedy at 2 s only (another comparison: part 2 of set b)."""
    a = [InstanceRef.from_instance(make_instance(n, 2, seed=s), set_name="a") for n, s in ((4, 0), (6, 1))]
    folder = tmp_path / "b"
    folder.mkdir()
    b = []
    for n, s in ((6, 8), (7, 4), (9, 5)):
        inst = make_instance(n, 2, seed=s)
        f = folder / f"{inst.name}.json"
        f.write_text(json.dumps(inst.to_dict()))
        b.append(InstanceRef.from_instance(inst, set_name="b", path=str(f)))
    db = tmp_path / "r.sqlite"
    with Store(db) as st:
        run_jobs(make_jobs(a, [FakeExact(), EmptySolver()], [0, 1], 1.0), st, InlineExecutor(), progress=False)
        run_jobs(make_jobs(b[:2], [GreedyTestSolver(), EmptySolver()], [0], 1.0), st, InlineExecutor(), progress=False)
        run_jobs(make_jobs(b[2:], [GreedyTestSolver()], [0], 2.0), st, InlineExecutor(), progress=False)
        greedy = {r["instance_name"]: r for r in st.runs() if r["solver"] == "test-greedy"}
    # the "published optimum" is greedy's own plan: its distance gap is 0
    best = {}
    for ref in b[:2]:
        r = greedy[ref.name]
        assert r["distance_cost"] > 0 and r["reward"] > 0  # a plan that serves tasks
        best[ref.name] = {
            "objective": r["reward"] - r["distance_cost"],
            "distance": r["distance_cost"],
            "source": "test",
        }
    (folder / "best_known.json").write_text(json.dumps(best))
    return db


def _section(md, anchor):
    return md.split(f'<a id="{anchor}"></a>')[1].split('<a id="set-')[0]


def _ranks(section, heading):
    table = section.split(heading)[1].split("<a id=")[0]
    return re.findall(r"^\| (\d+) \| ([\w -]+?) \|", table, flags=re.M)


def test_ranks_spreads_figures_and_table_files_are_per_set(tmp_path, make_instance):
    from mrta_opt.bench import conditions
    from mrta_opt.bench.report import write_report

    db = _two_set_store(tmp_path, make_instance)
    out = write_report(db, tmp_path / "rep", bounds=False)
    md = (out / "report.md").read_text()
    # one page per set (set b split in two: its third instance ran other jobs), each ranked alone;
    # the index holds the summaries and links them
    contents = md.split("## Contents")[1].split("## Definitions")[0]
    for anchor in ("summary-a", "summary-b-1", "summary-b-2", "conditions", "integrity", "refusals", "packages"):
        assert f"](#{anchor})" in contents
    for stem in ("set-a", "set-b-1", "set-b-2"):
        assert f"]({stem}.md)" in md and f"]({stem}.html)" in md
    assert "### Ranking on" not in md and "## References per instance" not in md
    pages = {stem: (out / f"{stem}.md").read_text() for stem in ("set-a", "set-b-1", "set-b-2")}
    assert "## Set b, part 2 of 2:" in pages["set-b-2"]
    a, b1, b2 = (_section(pages[k], k) for k in ("set-a", "set-b-1", "set-b-2"))
    assert "### References per instance" in a and "](index.html)" not in a
    assert _ranks(a, "### Ranking on a") == [("1", "test-fake-exact"), ("2", "test-empty")]
    assert _ranks(b1, "### Ranking on b (part 1 of 2)") == [("1", "test-greedy"), ("2", "test-empty")]
    assert _ranks(b2, "### Ranking on b (part 2 of 2)") == [("1", "test-greedy")]
    # spread across seeds only where there are several: set a ran seeds 0 and 1
    assert "mean gap over seeds (95% CI)" in a and "mean gap over seeds" not in b1
    # set b's published distances: its figures plot the distance gap; greedy's is 0, empty serves nothing
    assert _ranks(b1, "### Ranking by distance gap") == [("1", "test-greedy"), ("2", "test-empty")]
    dist = (out / "b-1-distance-ranking.csv").read_text().splitlines()
    assert dist[1].split(",")[:3] == ["1", "test-greedy", "0.0"] and dist[2].split(",")[-2:] == ["0", "2"]
    names = {p.name for p in out.iterdir()}
    assert {"b-1-distance-gap.png", "b-2-gap.png", "a-gap.png"} <= names and "b-1-gap.png" not in names
    for stem in ("a", "b-1", "b-2"):
        assert f"{stem}-quality-latency.png" in names and f"{stem}-quality-latency.pdf" in names
    q = list(csv.reader((out / "a-quality-latency.csv").open()))
    assert q[0][-1] == "Pareto front" and {r[0] for r in q[1:]} == {"test-fake-exact", "test-empty"}
    # the conditions block: what the sweeps recorded about this machine
    cond = dict(list(csv.reader((out / "conditions.csv").open()))[1:])
    assert cond["CPU model"] == str(conditions.cpu_model()) and cond["executor, workers"] == "inline, 1 workers"
    assert cond["seeds per job, a"] == "2 (test-empty, test-fake-exact)"
    assert cond["time limit per solve or round (s), b"] == "1 (test-empty, test-greedy); 2 (test-greedy)"
    page = (out / "index.html").read_text()
    assert "<nav>" in page and 'href="set-b-2.html"' in page and 'id="set-b-2"' not in page
    assert (
        'id="set-b-2"' in (out / "set-b-2.html").read_text()
        and 'href="index.html"' in (out / "set-b-2.html").read_text()
    )
    assert "Conditions" in page and "CPU model" in page
    _every_table_is_written_as_csv_and_latex(db, out)


def _every_table_is_written_as_csv_and_latex(db, out):
    from mrta_opt.bench.report import collect, headline_table, set_tables
    from mrta_opt.bench.sections import conditions_table, packages_table, reference_table
    from mrta_opt.bench.tables import Table, csv_head

    with Store(db, readonly=True) as st:
        data = collect(st, bounds=False)
    tables = [t for s in data.sets for t in set_tables(s, data)]
    for s in data.sets:
        by = {t.key: t for t in set_tables(s, data)}
        tables.append(headline_table(s, by[f"{s.slug}-ranking"], by[f"{s.slug}-quality-latency"]))
        refs = reference_table(data, s.instance_shas)
        tables.append(Table(f"{s.slug}-references", "", refs.head, refs.kinds, refs.rows))
    tables += [conditions_table(data), packages_table(data)]
    files = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(n for n in files if n.endswith((".csv", ".tex"))) == sorted(
        f"{t.key}.{e}" for t in tables for e in ("csv", "tex")
    )
    md = files["report.md"].decode()
    assert len(tables) >= 15
    for t in tables:
        rows = list(csv.reader(io.StringIO(files[f"{t.key}.csv"].decode())))
        assert rows[0] == csv_head(t) and len(rows) == len(t.rows) + 1
        assert all(len(r) == len(rows[0]) for r in rows)
        for k, col in zip(t.kinds, zip(*t.rows)):
            if k in ("num", "pct", "int"):
                assert all(v is None or isinstance(v, (int, float)) for v in col)
        for r in rows[1:]:  # numbers where the kind says so: float() parses every non-empty cell
            i = 0
            for k in t.kinds:
                for _ in range(2 if k == "ci" else 1):
                    if k != "str" and r[i]:
                        float(r[i])
                    i += 1
        tex = files[f"{t.key}.tex"].decode()
        assert tex.count("\\begin{tabular}") == 1 and tex.count("\\end{tabular}") == 1
        body = tex.split("\\midrule")[1].split("\\bottomrule")[0].strip().splitlines()
        assert len(body) == len(t.rows)
        assert all(len(re.findall(r"(?<!\\)&", line)) == len(t.head) - 1 for line in body)
        assert f"]({t.key}.csv)" in md and f"]({t.key}.tex)" in md  # linked beside its table


@pytest.mark.slow  # a real (small) comparison with pool and report; CI also runs `mrta demo` itself
def test_demo_runs_from_any_directory(tmp_path, monkeypatch, capsys):
    # no instances/ here: the demo falls back to the repository's instances/tiny
    monkeypatch.chdir(tmp_path)
    assert (
        main(["demo", "--solvers", "brute-force,greedy,no-such-solver", "--time-limit", "0.5", "--workers", "1"]) == 0
    )
    out = capsys.readouterr().out
    assert "skipping unavailable solvers: no-such-solver" in out
    assert "median gap" in out and "brute-force" in out and "greedy" in out
    assert (tmp_path / "mrta-demo" / "results.sqlite").is_file()
    assert (tmp_path / "mrta-demo" / "report" / "index.html").is_file()
    with Store(tmp_path / "mrta-demo" / "results.sqlite") as st:
        rows = st.runs()
    assert len(rows) == 2 * len({r["instance_sha256"] for r in rows}) >= 2
    assert all(r["status"] == "ok" and r["feasible"] for r in rows)


def test_figures_past_the_embedding_budget_link_their_png(tmp_path, monkeypatch):
    from mrta_opt.bench import report

    monkeypatch.setattr(report, "EMBED_BUDGET", 0)
    page = report._Page()
    page.figure("fig-a", "first", {"png": b"\x89PNG fake"})
    assert 'src="fig-a.png"' in page.body[-1] and "data:image" not in page.body[-1]
    monkeypatch.setattr(report, "EMBED_BUDGET", 10**6)
    page = report._Page()
    page.figure("fig-b", "second", {"png": b"\x89PNG fake"})
    assert 'src="data:image/png;base64,' in page.body[-1]
