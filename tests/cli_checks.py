"""Shared check for the CLI tests: bad input gives exit 2 and exactly one stderr line."""

from __future__ import annotations

from mrta_opt.cli import main


def expect_bad_input(capsys, *args, words=()) -> None:
    """In-process: ``main`` returns (or argparse exits with) 2 and prints one stderr line
    starting ``mrta: error:`` that contains every one of ``words``."""
    capsys.readouterr()
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mrta: error: "), err
    for w in words:
        assert w in lines[0], lines[0]
