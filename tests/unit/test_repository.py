"""What a new user of the repository reads and installs: the README's links, the licence, the citation,
the package metadata, and a .gitignore that ignores no tracked file."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import tomllib

REPO = Path(__file__).resolve().parents[2]


def test_every_relative_link_of_the_readme_is_a_file_of_the_repository():
    readme = (REPO / "README.md").read_text()
    links = [t for t in re.findall(r"\]\(([^)#\s]+)[^)]*\)", readme) if "://" not in t]
    assert links, "the README links to its docs"
    assert [t for t in links if not (REPO / t).exists()] == []
    assert "shared/" not in readme  # the team's working folder is not part of the repository


def test_licence_citation_and_package_metadata():
    assert (
        "BSD 3-Clause" in (REPO / "LICENSE").read_text()
        or "Redistribution and use" in (REPO / "LICENSE").read_text()
    )
    citation = (REPO / "CITATION.cff").read_text()
    assert "cff-version:" in citation and "title:" in citation
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license"] == "BSD-3-Clause" and project["license-files"] == ["LICENSE"]
    assert project["authors"] and project["urls"]["Homepage"].startswith("https://")


def test_no_tracked_file_is_ignored():
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--ignored", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert out == [], f"tracked but listed in .gitignore: {out}"
