"""The top-level ``nac-robot`` parser: every sub-command is listed, usage errors are one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys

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


_CLEAN = ("MUJOCO_GL", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _python(code: str) -> str:
    env = {k: v for k, v in os.environ.items() if k not in _CLEAN}
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def test_importing_the_library_writes_no_environment_variable() -> None:
    code = "import os, nac_robot, nac_robot.cli; print(sorted(set(os.environ) & set(%r)))"
    assert _python(code % (_CLEAN,)) == "[]"


def test_the_command_line_runs_blas_on_one_thread_and_renders_nothing() -> None:
    """numpy's BLAS is loaded before ``main`` runs, so the environment variables alone would not
    reach it: every BLAS and OpenMP pool threadpoolctl sees must be down to one thread."""
    code = (
        "import json, os\n"
        "from threadpoolctl import threadpool_info\n"
        "from nac_robot.cli import configure_process\n"
        "configure_process()\n"
        "threads = [p['num_threads'] for p in threadpool_info()]\n"
        "print(json.dumps([os.environ['MUJOCO_GL'], threads]))"
    )
    gl, threads = json.loads(_python(code))
    assert gl == "disable"
    assert threads and all(n == 1 for n in threads), threads
