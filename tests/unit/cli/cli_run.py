"""Running the command line in-process for the CLI tests: ``run(capsys, *argv)``."""

from __future__ import annotations

import json
from typing import Any, NamedTuple

import pytest

from uv_casadi.cli import main

HEADER = "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,f1,f2,f3,f4"
"""The trajectory CSV's first 17 columns, as docs/cli.md fixes them."""


class Ran(NamedTuple):
    """What one run of the command line gave."""

    code: int
    out: str
    err: str

    def json(self) -> Any:
        """The one JSON object printed on stdout."""
        return json.loads(self.out)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> Ran:
    """:func:`uv_casadi.cli.main` on ``argv``: exit code, stdout and stderr."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return Ran(code, out, err)


def assert_bad_input(ran: Ran, flag: str) -> None:
    """Exit 2, one line on stderr naming ``flag``, no traceback."""
    assert ran.code == 2, ran
    assert len(ran.err.strip().splitlines()) == 1, ran.err
    assert flag in ran.err and "Traceback" not in ran.err


def assert_json_error(ran: Ran, flag: str | None, exit_code: int = 2) -> dict[str, Any]:
    """With ``--json``: one object ``{"status": "error", "argument": flag, ...}``; returned."""
    report: dict[str, Any] = ran.json()
    assert report["status"] == "error" and report["argument"] == flag
    assert report["exit_code"] == exit_code == ran.code
    assert report["message"] in ran.err
    return report
