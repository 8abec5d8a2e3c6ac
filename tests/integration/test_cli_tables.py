"""CLI runs of the paper's tables: job compare on tiny tasks, shards in a joblib multirun, job gather."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO, run_contactplan

pytestmark = pytest.mark.slow


def _registered(kind: str, name: str) -> bool:
    from contactplan import plugins
    from contactplan.registry import ALL_REGISTRIES

    plugins.load_all()
    return name in ALL_REGISTRIES[kind]


HAVE_MIQP = _registered("solver", "miqp") and _registered("searcher", "direct")
# table1 on S and R, one trial; the random-shooting baseline as a third method (a plugin searcher, composed
# from the CLI); the MIQP where it exists, else its row is taken out
BASE = [
    "+experiment=table1",
    "trials=1",
    "job.tasks=[[S],[R]]",
    "job.progress=false",
    "+method@job.methods.rs=random_shooting",
    "job.methods.rs.searcher.budget=20",
    "job.methods.rs.label=RS",
    "job.methods.mcts_u.searcher.budget=50",
]
NO_MIQP = ["~method@job.methods.miqp", "~job.methods.miqp"]
if HAVE_MIQP:
    TINY = [*BASE, "job.methods.miqp.searcher.time_limit_s=30"]
    METHODS = ["miqp", "mcts_u", "learned_mcts", "rs"]  # learned_mcts: the guide shipped in checkpoints/
else:
    TINY = [*BASE, *NO_MIQP]
    METHODS = ["mcts_u", "learned_mcts", "rs"]
NO_LEARNED = ["~method@job.methods.learned_mcts", "~job.methods.learned_mcts"]
# what a trial's outcome is, leaving out its wall-clock times
OUTCOME = [
    "method",
    "group",
    "trial",
    "seed",
    "status",
    "valid",
    "checks",
    "sequence",
    "force_error",
    "torque_error",
]


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_table1_writes_the_table_metrics_plot_and_plans_that_pass_the_checker(tmp_path: Path):
    run = run_contactplan(*TINY, run_dir=tmp_path / "r")
    r = tmp_path / "r"
    table = _csv(r / "table.csv")
    assert [(row["task"], row["method"]) for row in table] == [(g, m) for g in ("S", "R") for m in METHODS]
    md = (r / "table.md").read_text()
    assert "| S | MCTS^U | 1 |" in md and "| R | RS | 1 |" in md and md in run.stdout
    for group in ("S", "R"):
        assert run.metrics[f"mcts_u/{group}/success_rate"] == 1.0
        assert run.metrics[f"learned_mcts/{group}/success_rate"] == 1.0
        assert run.metrics[f"mcts_u/{group}/force_err_mean_N"] <= 0.005
        assert run.metrics[f"rs/{group}/trials"] == 1.0
    assert run.metrics["all/trials"] == 2 * len(METHODS)
    assert (r / "time_per_method.png").stat().st_size > 10_000
    lines = [json.loads(line) for line in (r / "trials.jsonl").read_text().splitlines()]
    assert sorted((x["method"], x["group"]) for x in lines) == sorted(
        (m, g) for m in METHODS for g in ("S", "R")
    )
    plans = sorted((r / "plans").rglob("*.json"))
    written = {x["plan_file"] for x in lines if x["plan_file"].startswith("plans/")}
    assert {p.relative_to(r).as_posix() for p in plans} == written
    assert {"plans/mcts_u/S/trial_000.json", "plans/mcts_u/R/trial_000.json"} <= written
    for method in METHODS:  # each method's plans against its own bounds, which the plan files record
        mine = [x for x in lines if x["method"] == method and x["plan_file"].startswith("plans/")]
        if not mine:
            continue
        check = subprocess.run(
            [sys.executable, "-m", "contactplan.plans", "check", *(str(r / x["plan_file"]) for x in mine)],
            capture_output=True,
            text=True,
            cwd=REPO,
        )
        assert check.returncode == 0, check.stdout + check.stderr
        bounds = f"force_tol = {float(mine[0]['force_tol']):g} N (plan), torque_tol = "
        bounds += f"{float(mine[0]['torque_tol']):g} N·m (plan)"
        assert check.stdout.count(f": OK (bounds: {bounds})") == len(mine), check.stdout


def test_two_shards_in_a_joblib_multirun_and_gather_reproduce_a_single_run(tmp_path: Path):
    args = [*BASE, *NO_MIQP, *NO_LEARNED, "trials=3"]  # the MIQP's and the learned plans are covered above
    single = run_contactplan(*args, run_dir=tmp_path / "single")
    sweep = tmp_path / "multirun"
    run_contactplan(
        "--multirun",
        "logger=none",
        *args,
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
        "job.n_shards=2",
        "job.shard=0,1",
        f"hydra.sweep.dir={sweep}",
        "hydra.sweep.subdir=${hydra.job.num}",  # named by overrides, the folders' names grow too long
        run_dir=sweep,
    )
    shards = sorted(p.parent.parent for p in sweep.rglob(".hydra/overrides.yaml"))
    assert len(shards) == 2
    # shard 0 ran trials 0 and 2, shard 1 trial 1, of 2 groups and 2 methods
    assert [len(_csv(p / "trials.csv")) for p in shards] == [2 * 2 * 2, 1 * 2 * 2]
    gathered = run_contactplan("job=gather", f"job.sweep_dir={sweep}", run_dir=tmp_path / "gather")
    rows = [{k: row[k] for k in OUTCOME} for row in _csv(tmp_path / "gather" / "trials.csv")]
    expected = [{k: row[k] for k in OUTCOME} for row in _csv(tmp_path / "single" / "trials.csv")]
    assert len(expected) == 3 * 2 * 2 and rows == expected
    assert gathered.metrics["gather/runs"] == 2 and gathered.metrics["gather/missing"] == 0
    for key in ("mcts_u/S/success_rate", "rs/R/success_rate", "mcts_u/R/force_err_mean_N", "all/trials"):
        assert gathered.metrics[key] == pytest.approx(single.metrics[key], rel=1e-12), key
    merged = _csv(tmp_path / "gather" / "table.csv")
    assert [(x["task"], x["method"], x["trials"]) for x in merged] == [
        (x["task"], x["method"], x["trials"]) for x in _csv(tmp_path / "single" / "table.csv")
    ]


@pytest.mark.parametrize(
    "overrides, key",
    [
        (["job.n_shards=2", "job.shard=2"], "job.shard"),
        (["job.n_shards=0"], "job.n_shards"),
        (["+job.methods.mcts_u.budget=3"], "job.methods.mcts_u.budget"),
        (["job.methods.mcts_u.searcher.budget=0"], "job.methods.mcts_u.searcher.budget"),
    ],
)
def test_bad_input_is_refused_at_start_naming_the_key(tmp_path: Path, overrides, key):
    run = run_contactplan(*TINY, *overrides, run_dir=tmp_path / "r", check=False)
    assert run.returncode != 0
    assert key in run.stderr, run.stderr
    assert not (tmp_path / "r" / "metrics.json").exists()


def test_gather_without_a_sweep_dir_names_the_key(tmp_path: Path):
    run = run_contactplan("job=gather", run_dir=tmp_path / "r", check=False)
    assert run.returncode != 0 and "job.sweep_dir" in run.stderr
