"""tyro's usage errors as one line."""

import dataclasses

import pytest

from hrl4in_jax.run.cli_parse import one_line, parse_cli


@dataclasses.dataclass(frozen=True)
class Args:
    count: int = 3
    """How many."""
    name: str = "a"


def test_parses_like_tyro():
    assert parse_cli(Args, ["--count", "5"]) == Args(count=5)


def test_a_bad_value_names_the_flag_and_its_type_on_one_line():
    with pytest.raises(ValueError) as info:
        parse_cli(Args, ["--count", "many"], prog="prog")
    message = str(info.value)
    assert "\n" not in message and "--count" in message and "'many'" in message
    assert "INT" in message and "prog --help" not in message


def test_help_still_prints_and_exits_0(capsys):
    with pytest.raises(SystemExit) as exit_:
        parse_cli(Args, ["--help"])
    assert exit_.value.code == 0 and "--count" in capsys.readouterr().out


BOX = """\
╭─ Value error ──────────────────────────────╮
│ Error parsing --count: invalid literal     │
│ for int() with base 10: 'x'                │
│ ────────────────────────────────────────── │
│ Argument helptext:                         │
│     --count INT                            │
│     (default: 3)                           │
│ ────────────────────────────────────────── │
│ For full helptext, see prog --help         │
╰────────────────────────────────────────────╯
"""


def test_one_line_joins_the_message_and_the_argument_help():
    assert one_line(BOX) == (
        "Value error: Error parsing --count: invalid literal for int() with base 10: 'x' "
        "(--count INT (default: 3))"
    )


def test_one_line_of_colored_or_empty_output():
    assert one_line("\x1b[31m╭─ Oops ─╮\x1b[0m\n│ bad │\n╰───────╯") == "Oops: bad"
    assert one_line("") == "usage error"
