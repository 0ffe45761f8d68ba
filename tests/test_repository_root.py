"""The repository root holds only the design card's top-level layout: a stray file (a tool's
dump such as TetGen's ``_skipped.face``, an empty ``before.txt``) fails here. Git-ignored
entries (.venv, runs/, build outputs) are not counted; untracked ones that are not ignored are."""

import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: Everything the root may hold (tracked or untracked-but-not-ignored). Adding an entry is a
#: decision about the layout: say why in the commit.
EXPECTED = {".ci", ".gitignore", "Makefile", "README.md", "benchmarks", "docs", "knee_drake", "notebooks",
            "pyproject.toml", "scenarios", "sdf", "sweeps", "tests", "tools"}


def _git(*args) -> list[str]:
    out = subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    return [line for line in out.stdout.split("\0") if line]


@pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(),
                    reason="not a git checkout")
def test_root_holds_only_the_expected_entries():
    tracked = {p.split("/")[0] for p in _git("ls-files", "-z")}
    untracked = {p.split("/")[0] for p in _git("ls-files", "-z", "--others", "--exclude-standard")}
    assert sorted((tracked | untracked) - EXPECTED) == []
    assert sorted(EXPECTED - tracked) == []  # and the layout is all there
