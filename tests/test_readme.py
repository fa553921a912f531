"""The README's quick start: two commands, the second run verbatim by .ci/run."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def quick_start() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Quick start", 1)[1]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    return [line for line in block.splitlines() if line.strip()]


def test_two_commands_and_ci_runs_the_test_command():
    cmds = quick_start()
    assert len(cmds) == 2
    assert cmds[0].startswith("pip install . && trussmp plan --truss paper")
    assert "pytest" in cmds[1]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert cmds[1] in ci


def test_main_job_command_parses():
    from trussmp.cli import build_parser

    argv = quick_start()[0].split("&& ", 1)[1].split()[1:]
    args = build_parser().parse_args(argv)
    assert args.command == "plan" and (args.start, args.goal) == (9, 21)
