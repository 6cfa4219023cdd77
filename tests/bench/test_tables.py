import csv
import io
import re

import pytest

from mrta_opt.bench.tables import Table, csv_bytes, latex_bytes, markdown, text


def _table():
    return Table(
        "set-x-ranking",
        "Ranking on x_1: 100% sure",
        ("rank", "solver", "median gap", "spread", "time (s)"),
        ("int", "str", "pct", "ci", "num"),
        ((1, "ga (1 s)", 0.0123, (0.02, 0.005), 0.5), (2, "a&b_c", None, None, 12345.678)),
    )


def test_csv_holds_raw_numbers_and_splits_intervals():
    rows = list(csv.reader(io.StringIO(csv_bytes(_table()).decode())))
    assert rows[0] == ["rank", "solver", "median gap (%)", "spread (%)", "spread, 95% CI half-width (%)", "time (s)"]
    assert rows[1] == ["1", "ga (1 s)", "1.23", "2.0", "0.5", "0.5"]
    assert float(rows[1][2]) == pytest.approx(1.23)
    assert rows[2] == ["2", "a&b_c", "", "", "", "12345.678"]  # full precision, empty = no value


def test_latex_is_escaped_and_has_one_cell_per_column():
    tex = latex_bytes(_table()).decode()
    assert "\\begin{tabular}{lrrrr}" not in tex and "\\begin{tabular}{rlrrr}" in tex
    assert "\\caption{Ranking on x\\_1: 100\\% sure}" in tex and "\\label{tab:set-x-ranking}" in tex
    body = tex.split("\\midrule")[1].split("\\bottomrule")[0].strip().splitlines()
    assert len(body) == 2
    for line in body:
        assert line.endswith("\\\\")
        assert len(re.findall(r"(?<!\\)&", line)) == 4  # five columns, escaped & not counted
    assert "a\\&b\\_c" in body[1] and "1.23\\%" in body[0] and "$\\pm$" in body[0] and "--" in body[1]


def test_markdown_and_text_render_the_same_cells():
    md = markdown(_table())
    assert md.splitlines()[1] == "|---:|---|---:|---:|---:|"
    assert "| 1 | ga (1 s) | 1.23% | 2.00% ± 0.50 | 0.5 |" in md
    assert text(_table()).splitlines()[2].split() == ["1", "ga", "(1", "s)", "1.23%", "2.00%", "±", "0.50", "0.5"]


def test_a_row_of_the_wrong_width_is_refused():
    with pytest.raises(ValueError):
        Table("k", "t", ("a", "b"), ("str", "int"), (("x",),))
    with pytest.raises(ValueError):
        Table("k", "t", ("a",), ("float",), ())
