"""Report tables: raw values plus a kind per column, rendered as Markdown, HTML, aligned text,
CSV (numbers, not formatted strings: percentages in %, intervals as two columns) and LaTeX
(booktabs), so the figures in a paper come from the same numbers as the report.

Column kinds: ``str``, ``int``, ``num`` (3 significant digits), ``num6`` (6), ``pct`` (a
fraction shown as %), ``ci`` (a ``(mean, half-width)`` pair of fractions, shown ``m% ± h``).
"""

from __future__ import annotations

import csv
import html
import io
from dataclasses import dataclass
from typing import Any, Sequence

KINDS = ("str", "int", "num", "num6", "pct", "ci")
DASH = "–"
#: Characters Markdown would read as markup (or HTML) inside a line of text.
_MD_SPECIAL = set("\\`*_[]<>|&#~!$")


def clean(text: Any) -> str:
    """``text`` on one line with every control character (NUL, newline, tab, ...) shown as
    ``\\xNN`` / ``\\uNNNN``: names from instance files go into headings, tables and captions."""
    out = []
    for ch in str(text):
        o = ord(ch)
        if o < 32 or 0x7F <= o < 0xA0 or o in (0x2028, 0x2029):
            out.append(f"\\x{o:02x}" if o < 256 else f"\\u{o:04x}")
        else:
            out.append(ch)
    return "".join(out)


def md_escape(text: Any) -> str:
    """``text`` as literal Markdown: :func:`clean`, then every markup character backslash-escaped
    (so ``<script>``, ``**`` or a newline followed by ``#`` in a name stays text)."""
    return "".join("\\" + ch if ch in _MD_SPECIAL else ch for ch in clean(text))


@dataclass(frozen=True)
class Table:
    #: File stem of its CSV/LaTeX files (unique in a report).
    key: str
    title: str
    head: tuple[str, ...]
    kinds: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]

    def __post_init__(self) -> None:
        if len(self.head) != len(self.kinds) or any(k not in KINDS for k in self.kinds):
            raise ValueError(f"table {self.key}: kinds {self.kinds} do not match head {self.head}")
        for r in self.rows:
            if len(r) != len(self.head):
                raise ValueError(f"table {self.key}: row {r} has {len(r)} cells, head has {len(self.head)}")

    def formatted(self) -> list[list[str]]:
        return [[fmt(v, k) for v, k in zip(r, self.kinds)] for r in self.rows]


def fmt(value: Any, kind: str) -> str:
    if value is None:
        return DASH
    if kind == "pct":
        return f"{100 * value:.2f}%"
    if kind == "ci":
        mean, half = value
        return f"{100 * mean:.2f}% ± {100 * half:.2f}"
    if kind == "num":
        return f"{value:.3g}"
    if kind == "num6":
        return f"{value:.6g}"
    return str(value)


# ---------------------------------------------------------------- text renderings
def markdown(t: Table) -> str:
    lines = [
        "| " + " | ".join(md_escape(h) for h in t.head) + " |",
        "|" + "|".join("---" if k == "str" else "---:" for k in t.kinds) + "|",
    ]
    lines += ["| " + " | ".join(md_escape(c) for c in r) + " |" for r in t.formatted()]
    return "\n".join(lines)


def html_table(t: Table) -> str:
    """Text columns left-aligned (class ``l``), numbers right-aligned."""
    cls = [' class="l"' if k == "str" else "" for k in t.kinds]
    h = "".join(f"<th{c}>{html.escape(clean(x))}</th>" for c, x in zip(cls, t.head))
    b = "".join(
        "<tr>" + "".join(f"<td{c}>{html.escape(clean(x))}</td>" for c, x in zip(cls, r)) + "</tr>"
        for r in t.formatted()
    )
    return f"<table><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>"


def text(t: Table) -> str:
    """Aligned plain text for the terminal."""
    rows = t.formatted()
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(t.head)]
    line = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(t.head), line(["-" * w for w in widths])] + [line(r) for r in rows])


# ---------------------------------------------------------------- files
def csv_head(t: Table) -> list[str]:
    out = []
    for h, k in zip(t.head, t.kinds):
        if k == "pct":
            out.append(f"{h} (%)")
        elif k == "ci":
            base = h.replace(" (95% CI)", "")
            out += [f"{base} (%)", f"{base}, 95% CI half-width (%)"]
        else:
            out.append(h)
    return out


def _num(x: float) -> str:
    return repr(float(x)) if x == x else ""  # full precision; NaN -> empty


def csv_bytes(t: Table) -> bytes:
    """One header row, then the raw values (empty cell = no value)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(csv_head(t))
    for r in t.rows:
        cells: list[str] = []
        for v, k in zip(r, t.kinds):
            if k == "ci":
                cells += ["", ""] if v is None else [_num(100 * v[0]), _num(100 * v[1])]
            elif v is None:
                cells.append("")
            elif k == "pct":
                cells.append(_num(100 * v))
            elif k in ("num", "num6"):
                cells.append(_num(v))
            else:
                cells.append(str(v))
        w.writerow(cells)
    return buf.getvalue().encode()


_LATEX = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "–": "--",
    "—": "---",
    "±": r"$\pm$",
    "−": "$-$",
    "×": r"$\times$",
    "≥": r"$\geq$",
    "≤": r"$\leq$",
    "≈": r"$\approx$",
    "→": r"$\rightarrow$",
    "|": r"\textbar{}",
}


def latex_escape(s: str) -> str:
    return "".join(_LATEX.get(c, c) for c in clean(s))


def latex_bytes(t: Table, label_prefix: str = "tab:") -> bytes:
    """A booktabs ``table`` environment (``\\usepackage{booktabs}``) with the report's caption."""
    align = "".join("l" if k == "str" else "r" for k in t.kinds)
    lines = [
        "% generated by mrta report; needs \\usepackage{booktabs}",
        "\\begin{table}[tbp]",
        "\\centering",
        "\\small",
        f"\\caption{{{latex_escape(t.title)}}}",
        f"\\label{{{label_prefix}{t.key}}}",
        f"\\begin{{tabular}}{{{align}}}",
        "\\toprule",
        " & ".join(latex_escape(h) for h in t.head) + r" \\",
        "\\midrule",
    ]
    lines += [" & ".join(latex_escape(c) for c in r) + r" \\" for r in t.formatted()]
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}", ""]
    return "\n".join(lines).encode()


def files(t: Table) -> dict[str, bytes]:
    return {f"{t.key}.csv": csv_bytes(t), f"{t.key}.tex": latex_bytes(t)}


def write_tables(tables: Sequence[Table]) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    for t in tables:
        for name, data in files(t).items():
            if name in out:
                raise ValueError(f"two tables write {name}")
            out[name] = data
    return out
