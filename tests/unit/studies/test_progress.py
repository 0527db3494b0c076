"""The text progress bar: redrawn in place on a terminal, a line a tenth in a log."""

from __future__ import annotations

import io

from uv_casadi.studies import TextProgress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_log_gets_a_line_at_each_tenth() -> None:
    out = io.StringIO()
    bar = TextProgress(out, width=10)
    for done in range(0, 101):
        bar(done, 100)
    lines = out.getvalue().splitlines()
    assert len(lines) == 11 and "\r" not in out.getvalue()
    assert lines[0].startswith("[..........] 0/100 cases")
    assert lines[5].startswith("[#####.....] 50/100 cases") and "50%" in lines[5]
    assert lines[-1].startswith("[##########] 100/100 cases 100%")


def test_a_terminal_gets_one_line_redrawn() -> None:
    out = Terminal()
    bar = TextProgress(out, width=4)
    for done in (0, 1, 2, 3, 4):
        bar(done, 4)
    text = out.getvalue()
    assert text.count("\r") == 5 and text.count("\n") == 1 and text.endswith("\n")
    assert text.split("\r")[-1].startswith("[####] 4/4 cases 100%")
