"""The package as users install it: the console script, a wheel that carries every config and runs from
any directory, the thread limits without OMP_NUM_THREADS, no PyBullet banner in a run's output."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import REPO

pytestmark = pytest.mark.slow


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "OMP_NUM_THREADS")}
    return {**env, "WANDB_MODE": "offline", **extra}


def test_the_console_script_runs_from_another_directory(tmp_path: Path):
    script = Path(sys.executable).parent / "contactplan"
    assert script.exists(), "the contactplan console script is not installed"
    help_ = subprocess.run([script, "--help"], cwd=tmp_path, env=_env(), capture_output=True, text=True)
    assert help_.returncode == 0, help_.stderr
    assert "Traceback" not in help_.stderr and "method:" in help_.stdout and "mcts_u" in help_.stdout
    run = subprocess.run(
        [script, "logger=none", "job.plot=false", f"hydra.run.dir={tmp_path / 'r'}"],
        cwd=tmp_path,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "r" / "metrics.json").exists()


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", out, REPO],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (path,) = out.glob("contactplan-*.whl")
    return path


def test_the_wheel_holds_every_config_and_module(wheel: Path):
    names = set(zipfile.ZipFile(wheel).namelist())
    yamls = sorted(p.relative_to(REPO / "conf").as_posix() for p in (REPO / "conf").rglob("*.yaml"))
    assert yamls and [y for y in yamls if f"contactplan/conf/{y}" not in names] == []
    modules = sorted(p.relative_to(REPO).as_posix() for p in (REPO / "contactplan").rglob("*.py"))
    modules = [m for m in modules if not m.startswith("contactplan/conf/")]
    assert [m for m in modules if m not in names] == []
    assert "hydra_plugins/contactplan_searchpath/searchpath.py" in names
    (meta,) = [n for n in names if n.endswith(".dist-info/METADATA")]
    text = zipfile.ZipFile(wheel).read(meta).decode()
    assert "License-Expression: BSD-3-Clause" in text and "\nAuthor" in text
    assert "Project-URL: Homepage" in text


def test_a_non_editable_install_finds_its_configs_from_any_directory(wheel: Path, tmp_path: Path):
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", target, wheel],
        check=True,
        capture_output=True,
        timeout=300,
    )
    work = tmp_path / "elsewhere"
    work.mkdir()
    code = "import contactplan, sys; print(contactplan.__file__); sys.argv[1:] = sys.argv[1:]"
    where = subprocess.run(
        [sys.executable, "-c", code],
        cwd=work,
        env=_env(PYTHONPATH=str(target)),
        capture_output=True,
        text=True,
    )
    assert where.stdout.startswith(str(target)), (
        where.stdout + where.stderr
    )  # the installed copy, not the repo
    run = subprocess.run(
        [sys.executable, "-m", "contactplan", "logger=none", "job.plot=false", f"hydra.run.dir={work / 'r'}"],
        cwd=work,
        env=_env(PYTHONPATH=str(target)),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert (work / "r" / "metrics.json").exists()


def test_a_run_caps_its_thread_pools_without_omp_num_threads(tmp_path: Path):
    """With OMP_NUM_THREADS unset (and so BLAS free to start one thread per core), the run's own
    ``threads`` key caps every native pool; a busy second process then no longer slows it many times."""
    code = (
        "import sys, threadpoolctl; from contactplan.threads import limit_threads; limit_threads(1); "
        "import numpy, scipy.linalg, pinocchio, proxsuite; "
        "print(sorted({p['num_threads'] for p in threadpoolctl.threadpool_info()}))"
    )
    out = subprocess.run([sys.executable, "-c", code], env=_env(), capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[1]", out.stdout + out.stderr
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "contactplan",
            "logger=none",
            "job.plot=false",
            f"hydra.run.dir={tmp_path / 'r'}",
        ],
        cwd=REPO,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert "threads: 1 per pool (openblas 1" in (tmp_path / "r" / "contactplan.log").read_text()


def test_a_pybullet_run_prints_no_build_banner(tmp_path: Path):
    from conftest import run_contactplan

    run = run_contactplan(
        "+experiment=stones_plan", "seed=1", "job.frames=false", "problem.n_removed=0", run_dir=tmp_path / "r"
    )
    out = run.stdout + run.stderr
    assert "pybullet build time" not in out and "argv[0]=" not in out
