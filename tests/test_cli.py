"""The top-level ``nac-robot`` parser: every sub-command is listed, usage errors are one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass, field

import pytest

from nac_robot.cli import COMMANDS, build_parser, main, options


def test_every_listed_command_is_available(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert name in out, f"sub-command {name!r} missing from nac-robot --help"


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_has_help(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([name, "--help"]) == 0
    assert f"usage: nac-robot {name}" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        ([], "required: COMMAND"),
        (["no-such-command"], "invalid choice"),
        (["learn-swing", "--no-such-option", "1"], "--no-such-option"),
        (["swing"], "TRAJ.npz"),
        (["learn-swing", "--batch-size", "not-a-number"], "--batch-size"),
        (["learn-swing", "--batch-size", "1"], "batch_size must be >= 2"),
        (["learn-swing", "--reward.miss", "-1"], "reward weight miss=-1.0"),
        (["replay", "--episode", "1", "--final"], "not allowed together"),
        (["replay", "--web-port", "70000"], "--web-port must be a port number"),
        (["compare", "--set", "enac_step"], "LEARNER.NAME=VALUE"),
        (["imitate", "--demo", "x.csv", "--duration-s", "1"], "only apply to the generated"),
    ],
)
def test_usage_errors_are_one_line_with_exit_code_2(
    argv: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "error:" in err and match in err, err


@pytest.mark.parametrize(
    "alias",
    ["--out", "--run", "--threads", "--jobs", "--imitation", "--first-seed", "--reward-miss"],
)
def test_only_the_field_names_are_options(alias: str) -> None:
    assert main(["learn-swing", alias, "1"]) == 2


@dataclass(frozen=True)
class Inner:
    batch_size: int = 10
    """Rollouts per update."""


@dataclass(frozen=True)
class Weights:
    miss: float = 5.0
    """Penalty of a miss."""


@dataclass(frozen=True)
class Outer:
    seed: int = 0
    """The seed."""
    learner: Inner = field(default_factory=Inner)
    """The learner's settings."""
    reward: Weights = field(default_factory=Weights)
    """The weights."""


def test_nested_settings_are_options_with_and_without_a_prefix() -> None:
    """A dataclass field gives its fields as options without a prefix unless the sub-command
    keeps the field's name as theirs."""

    argv = ["--batch-size", "3", "--reward.miss", "2", "--seed", "4"]
    parsed = options.parse(Outer, argv, prog="toy", prefixed=("reward",))
    assert parsed == Outer(seed=4, learner=Inner(batch_size=3), reward=Weights(miss=2.0))
    assert type(parsed) is Outer
    with pytest.raises(options.UsageError, match="--learner.batch-size"):
        options.parse(Outer, ["--learner.batch-size", "3"], prog="toy", prefixed=("reward",))
    with pytest.raises(TypeError, match="no dataclass fields"):
        options.parse(Outer, [], prog="toy", prefixed=("seed",))


def test_help_needs_no_simulator() -> None:
    heavy = ("mujoco", "dm_control", "rerun", "mink")
    code = (
        "import sys\nfrom nac_robot.cli import main\nmain(['--help'])\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {heavy!r}))"
    )
    assert _python(code).splitlines()[-1] == "[]"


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


def test_tyro_errors_in_either_drawing_become_one_line() -> None:
    boxed = (
        "╭─ Value error ─────────────────────────────╮\n"
        "│ Error parsing --batch-size: invalid       │\n"
        "│ literal for int() with base 10: 'ten'     │\n"
        "│ ───────────────────────────────────────── │\n"
        "│ Argument helptext:                        │\n"
        "│ ───────────────────────────────────────── │\n"
        "│ For full helptext, see prog --help        │\n"
        "╰───────────────────────────────────────────╯\n"
    )
    plain = (
        " Value error            \n"
        " ---------------------- \n"
        "  --web-port must be a port number, got 70000\n"
        "  ---------------------- \n"
        "  For full helptext, see prog --help\n"
        "                        \n"
    )
    assert options.one_line(boxed) == (
        "Error parsing --batch-size: invalid literal for int() with base 10: 'ten'"
    )
    assert options.one_line(plain) == "--web-port must be a port number, got 70000"
    root = "╭─ Value error ─╮\n│ Error parsing LearnSwingConfig: seed must be >= 0 │\n╰─╯\n"
    assert options.one_line(root) == "seed must be >= 0"
