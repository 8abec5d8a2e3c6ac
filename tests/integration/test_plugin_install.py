"""The example plugin installs with pip and its searcher shows up in --help and in SEARCHERS."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import PackageNotFoundError, distribution

import pytest
from conftest import REPO

pytestmark = pytest.mark.slow

PLUGIN = REPO / "plugins" / "contactplan_example"


@pytest.fixture(scope="module")
def installed() -> None:
    try:
        distribution("contactplan-example")
    except PackageNotFoundError:
        pip = [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation"]
        subprocess.run([*pip, "-e", str(PLUGIN)], check=True, timeout=300)


def test_help_lists_the_plugin_searcher(installed):
    proc = subprocess.run(
        [sys.executable, "-m", "contactplan", "--help"], cwd=REPO, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    searcher_line = next(line for line in proc.stdout.splitlines() if line.startswith("searcher:"))
    assert "random_shooting" in searcher_line


def test_plugin_is_registered_after_load_all(installed):
    code = (
        "from contactplan import plugins; from contactplan.registry import SEARCHERS; "
        "print(plugins.load_all()); print(SEARCHERS.names())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "'example'" in out.splitlines()[0]
    assert "random_shooting" in out.splitlines()[1]


def test_plugin_searcher_is_selectable_from_the_cli(installed):
    overrides = ["method=random_shooting", "method.searcher.budget=7", "--cfg", "job"]
    cmd = [sys.executable, "-m", "contactplan", *overrides]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "name: random_shooting" in proc.stdout and "budget: 7" in proc.stdout
