"""The command line: ``handdyn demo`` runs every section and reports its checks."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from handdyn import cli, demos

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("section", demos.SECTIONS)
def test_demo_section(section: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["demo", "--section", section]) == 0
    out = capsys.readouterr().out
    assert "all demo checks passed" in out
    assert demos.load(section).TITLE in out


def test_foundation_demo_reports_agreement(capsys: pytest.CaptureFixture[str]) -> None:
    cli.main(["demo", "--section", "foundation"])
    out = capsys.readouterr().out
    for finger in ("index", "middle", "ring", "thumb"):
        assert f"finger {finger}:" in out
    assert "agree to 1e-9" in out


def test_module_entry_point_and_bad_arguments() -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    r = subprocess.run([sys.executable, "-m", "handdyn", "demo", "--section", "nope"], capture_output=True,
                       text=True, env=env, cwd=ROOT)
    assert r.returncode == 2
    assert "invalid choice: 'nope'" in r.stderr
    r = subprocess.run([sys.executable, "-m", "handdyn", "--help"], capture_output=True, text=True, env=env, cwd=ROOT)
    assert r.returncode == 0 and "demo" in r.stdout
