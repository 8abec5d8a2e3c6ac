"""Bad keys and values on the command line and in config files: each run stops at start, exits non-zero and
names the full key; none is silently ignored."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import run_contactplan

pytestmark = pytest.mark.slow

# (overrides, the full key the error names). Refused by contactplan's check of the composed config, before
# anything runs: the message is one line, "contactplan: error: ConfigError: <key> ...".
AT_START = [
    (["+job.trialz=3"], "job.trialz"),  # Hydra's own hint for job.trialz=3; a + adds past the schema
    (["problem.primitives=[SC,X]"], "problem.primitives"),
    (["seed=-1"], "seed"),
    (["trials=3"], "trials"),  # the plan job runs one task: trials is not read
    (["method.solver.rho=-1"], "method.solver.rho"),
    (["+method.solver.rhoo=1"], "method.solver.rhoo"),
    (["+logger.foo=1"], "logger.foo"),
    (["+foo=1"], "foo"),
    (["+experiment=table1", "+solver.rho=3"], "solver"),
    (["+experiment=table1", "job.methods.mcts_u.solver.rho=0"], "job.methods.mcts_u.solver.rho"),
    (["+experiment=table1", "+job.methods.mcts_u.solver.rhoo=1"], "job.methods.mcts_u.solver.rhoo"),
    (["+experiment=table1", "+job.methods.mcts_u.budget=3"], "job.methods.mcts_u.budget"),
    (["job=gather", "problem.mass=2"], "problem.mass"),  # gather reads no problem
    (["+experiment=stones_plan", "+checker.gait.com_heigt=0.2"], "checker.gait.com_heigt"),
    (["+experiment=stones_plan", "checker.gait.period=0.33"], "checker.gait.period"),
]

# Refused by Hydra while it composes (the schemas are in its ConfigStore): Hydra's message names the key.
AT_COMPOSE = [
    (["job.trialz=3"], "job.trialz"),
    (["seed=abc"], "seed"),
    (["+experiment=table1", "solver.rho=3"], "solver"),
    (["+experiment=table1", "method.solver.rho=3"], "method.solver"),  # table1 has no top-level method
    (["method.solver.max_iters=many"], "method.solver.max_iters"),
    (["problem.primitives=SC"], "problem.primitives"),  # a string, not split into letters
]


@pytest.mark.parametrize(("overrides", "key"), AT_START, ids=[" ".join(o) for o, _ in AT_START])
def test_a_bad_key_or_value_is_one_line_naming_the_full_key(tmp_path: Path, overrides, key):
    run = run_contactplan(*overrides, run_dir=tmp_path / "r", check=False)
    assert run.returncode != 0
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("contactplan: error: ")]
    assert len(errors) == 1, run.stderr
    assert f" {key} " in errors[0] or errors[0].split("ConfigError: ", 1)[-1].startswith(f"{key} "), errors[0]
    assert "Traceback" not in run.stderr
    assert not (tmp_path / "r" / "metrics.json").exists()


@pytest.mark.parametrize(("overrides", "key"), AT_COMPOSE, ids=[" ".join(o) for o, _ in AT_COMPOSE])
def test_hydra_refuses_a_key_outside_the_schema_while_composing(tmp_path: Path, overrides, key):
    run = run_contactplan(*overrides, run_dir=tmp_path / "r", check=False)
    assert run.returncode != 0
    assert key in run.stderr and "Traceback" not in run.stderr, run.stderr
    assert not (tmp_path / "r").exists()  # nothing ran


def test_a_typo_in_an_experiment_file_is_refused(tmp_path: Path):
    """Keys inside an experiment's job: block and a method block are checked like the command line."""
    conf = tmp_path / "conf" / "experiment"
    conf.mkdir(parents=True)
    (conf / "typo_job.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /job: benchmark\njob:\n  taskz: [[S]]\n"
    )
    (conf / "typo_method.yaml").write_text("# @package _global_\nmethod:\n  searcher:\n    budgt: 3\n")
    search = f"hydra.searchpath=[file://{tmp_path / 'conf'}]"
    for name, key in (("typo_job", "job.taskz"), ("typo_method", "method.searcher.budgt")):
        run = run_contactplan(search, f"+experiment={name}", run_dir=tmp_path / name, check=False)
        assert run.returncode != 0 and key in run.stderr, run.stderr
        assert not (tmp_path / name / "metrics.json").exists()
