"""The README starts with the two set-up commands, and CI runs the second one."""

from __future__ import annotations

import subprocess

from ..support import ROOT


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


def test_the_capture_format_ships_with_every_field_the_reader_reads():
    text = (ROOT / "docs" / "capture-format.md").read_text(encoding="utf-8")
    fields = [
        "format",
        "version",
        "skeleton.joint_names",
        "skeleton.parent_indices",
        "skeleton.neutral_local_transforms",
        "device",
        "started_at",
        "timestamp",
        "anchor_transform",
        "joint_model_transforms",
        "joint_local_transforms",
        "is_tracked",
        "joints_tracked",
        "estimated_scale_factor",
    ]
    source = "".join(
        path.read_text() for path in (ROOT / "plugins" / "motionconv_arkit").glob("*.py")
    )
    for field in fields:
        assert f"`{field}`" in text, field
        assert field.rsplit(".", 1)[-1] in source, field  # the reader really reads it
    assert "shared/spec" not in (ROOT / "docs" / "arkit.md").read_text()


def test_every_test_data_file_has_its_provenance():
    provenance = (ROOT / "tests" / "data" / "PROVENANCE.md").read_text(encoding="utf-8")
    for path in (ROOT / "tests" / "data" / "bvh").rglob("*.bvh"):
        rel = f"{path.parent.name}/{path.name}"
        assert rel in provenance or path.parent.name in provenance, rel
    assert "hostile/" in provenance and "fuzz/" in provenance
