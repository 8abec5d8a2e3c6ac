"""CLI runs of a throwaway job from a temporary plugin: metrics.json, exit codes, one-line errors."""

from __future__ import annotations

import json
import os
import textwrap
from pathlib import Path

import pytest
from conftest import run_contactplan

pytestmark = pytest.mark.slow

# The planning groups are deleted from the defaults so that these runs test __main__ alone.
ALONE = ["job=cp_tmp_echo", "~problem", "~robot", "~method"]


@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory) -> dict[str, str]:
    """A plugin found through a dist-info folder on PYTHONPATH: entry point, job and conf/job YAML."""
    site = tmp_path_factory.mktemp("site")
    pkg = site / "cp_tmp_plugin"
    (pkg / "conf" / "job").mkdir(parents=True)
    for group in ("problem", "robot", "method"):
        # Hydra reads `~group` as a deletion from the defaults only where the group exists somewhere.
        (pkg / "conf" / group).mkdir()
    (pkg / "__init__.py").write_text(
        textwrap.dedent(
            """
            from contactplan.registry import JOBS

            @JOBS.register("cp_tmp_echo")
            def cp_tmp_echo(cfg, *, run_dir, logger):
                if cfg.job.value < 0:
                    raise ValueError(f"job.value must be >= 0, got {cfg.job.value}")
                logger.log_metrics({"echo/progress": 0.5}, step=0)
                return {"echo/value": cfg.job.value, "echo/seed": cfg.seed}
            """
        )
    )
    (pkg / "conf" / "job" / "cp_tmp_echo.yaml").write_text("name: cp_tmp_echo\nvalue: 1.5\nobjective: null\n")
    dist = site / "cp_tmp_plugin-0.0.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: cp-tmp-plugin\nVersion: 0.0.0\n")
    (dist / "entry_points.txt").write_text("[contactplan.plugins]\ncp_tmp = cp_tmp_plugin\n")
    return {"PYTHONPATH": os.pathsep.join(filter(None, [str(site), os.environ.get("PYTHONPATH")]))}


def test_a_run_writes_metrics_json(tmp_path: Path, plugin_env):
    run = run_contactplan(*ALONE, "seed=4", "job.value=2.5", run_dir=tmp_path / "r", env=plugin_env)
    assert run.metrics == {"echo/seed": 4.0, "echo/value": 2.5}
    assert (tmp_path / "r" / "config.yaml").exists()
    assert (tmp_path / "r" / ".hydra" / "overrides.yaml").exists()
    assert (tmp_path / "r" / "contactplan.log").exists()


def test_a_bad_value_ends_with_one_clear_line(tmp_path: Path, plugin_env):
    run = run_contactplan(*ALONE, "job.value=-1", run_dir=tmp_path / "r", env=plugin_env, check=False)
    assert run.returncode != 0
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, run.stderr
    assert "ValueError: job.value must be >= 0, got -1" in lines[0]
    assert "Traceback" not in run.stderr and "Traceback" not in run.stdout
    assert "Traceback" in (tmp_path / "r" / "contactplan.log").read_text()  # the full story stays in the log


def test_an_unknown_logger_name_lists_the_registered_ones(tmp_path: Path, plugin_env):
    run = run_contactplan(*ALONE, "logger.name=nope", run_dir=tmp_path / "r", env=plugin_env, check=False)
    assert run.returncode != 0
    assert "unknown logger 'nope'" in run.stderr and "none" in run.stderr and "wandb" in run.stderr


def test_full_error_gives_the_traceback(tmp_path: Path, plugin_env):
    env = {**plugin_env}
    run = run_contactplan(*ALONE, "job.value=-1", run_dir=tmp_path / "r", env=env, check=False)
    assert "Traceback" not in run.stderr
    full = run_contactplan(
        *ALONE, "job.value=-1", run_dir=tmp_path / "r2", env={**env, "HYDRA_FULL_ERROR": "1"}, check=False
    )
    assert full.returncode != 0 and "Traceback" in full.stderr


def test_multirun_writes_one_folder_per_override_and_the_objective(tmp_path: Path, plugin_env):
    sweep = tmp_path / "sweep"
    run = run_contactplan(
        "--multirun",
        *ALONE,
        "logger=none",
        "job.objective=echo/value",
        "seed=0,1",
        f"hydra.sweep.dir={sweep}",
        run_dir=sweep,
        env=plugin_env,
    )
    assert run.returncode == 0
    subdirs = sorted(p.name for p in sweep.iterdir() if (p / "metrics.json").exists())
    assert len(subdirs) == 2 and all("seed=" in name for name in subdirs), subdirs
    seeds = sorted(json.loads((sweep / d / "metrics.json").read_text())["echo/seed"] for d in subdirs)
    assert seeds == [0.0, 1.0]


def test_wandb_logger_from_the_cli(tmp_path: Path, plugin_env):
    run = run_contactplan(*ALONE, "logger=wandb", run_dir=tmp_path / "r", env=plugin_env)
    assert run.metrics["echo/value"] == 1.5
    assert list((tmp_path / "r" / "wandb").glob("offline-run-*/run-*.wandb"))
