"""The README starts with the two set-up commands, and CI runs the second one."""

from __future__ import annotations

import subprocess

from ..conftest import ROOT


def setup_commands() -> list[str]:
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    first_block = []
    for line in lines[1:]:
        if line.startswith("    "):
            first_block.append(line.strip())
        elif first_block:
            break
    return first_block


def test_readme_starts_with_exactly_two_commands():
    main_job, tests = setup_commands()
    assert "arkit2bvh examples/walk_turn.jsonl" in main_job
    assert (ROOT / "examples" / "walk_turn.jsonl").is_file()
    assert tests.endswith("python -m pytest")


def test_ci_runs_the_readme_test_command():
    out = subprocess.run(
        ["bash", str(ROOT / ".ci" / "readme-test-command")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert out.stdout.strip() == setup_commands()[1]
    assert "bash .ci/readme-test-command" in (ROOT / ".ci" / "run").read_text()
