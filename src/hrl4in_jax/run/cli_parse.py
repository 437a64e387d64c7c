"""tyro parsing whose usage errors (unknown flag, bad type, invalid choice) come back as a
one-line `ValueError`, like every other bad input, instead of tyro's multi-line box."""

from __future__ import annotations

import contextlib
import io
import re
import sys
from collections.abc import Sequence
from typing import Any, TypeVar

import tyro

T = TypeVar("T")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_BORDER = "╭╮╰╯│─ "


def parse_cli(cls: type[T], args: Sequence[str], **kwargs: Any) -> T:
    """`tyro.cli(cls, args=args, **kwargs)`; `--help` still prints and exits, and anything else
    tyro writes to stderr (a warning) is passed on."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            result = tyro.cli(cls, args=list(args), **kwargs)
    except SystemExit as e:
        if e.code == 2:
            raise ValueError(one_line(captured.getvalue())) from None
        sys.stderr.write(captured.getvalue())
        raise
    sys.stderr.write(captured.getvalue())
    return result


def one_line(box: str) -> str:
    """tyro's error box → `title: what went wrong (the argument's help)` on one line."""
    lines = [_ANSI.sub("", line).strip() for line in box.splitlines() if line.strip()]
    if not lines:
        return "usage error"
    title, sections, current = lines[0].strip(_BORDER), [], []
    for line in lines[1:]:
        inner = line.strip("│╰╯").strip()
        if inner and set(inner) <= set("─"):  # a rule between sections, or the box's bottom
            sections.append(current)
            current = []
        elif inner:
            current.append(inner)
    sections = [s for s in [*sections, current] if s and not s[0].startswith("For full helptext")]
    if not sections:
        return title
    text = " ".join(sections[0])
    if not text.startswith(title):
        text = f"{title}: {text}"
    help_lines = [" ".join(s[1:]) for s in sections[1:] if s[0] == "Argument helptext:"]
    return text + "".join(f" ({h})" for h in help_lines if h)
