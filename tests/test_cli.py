"""The top-level ``nac-robot`` parser: every sub-command is listed, usage errors are one line."""

from __future__ import annotations

import pytest

from nac_robot.cli import COMMANDS, build_parser, main


def test_every_listed_command_is_available(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert name in out, f"sub-command {name!r} missing from nac-robot --help"


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["no-such-command"],
        ["learn-swing", "--no-such-option", "1"],
        ["swing"],
        ["learn-swing", "--batch-size", "not-a-number"],
    ],
)
def test_usage_errors_are_one_line_with_exit_code_2(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "error:" in err


def test_parser_builds_every_sub_command() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == set(COMMANDS)  # type: ignore[arg-type]
