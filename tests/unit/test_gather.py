"""gather on synthetic multirun folders (shards, a missing sub-run, medians over seeds); compare rows."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from contactplan.jobs.gather import gather, parse_overrides

MASS, INERTIA = 0.5, 0.5 * 0.1**2 / 6
METHODS = [("miqp", "MIQP"), ("mcts_u", "MCTS^U")]
GROUPS = ["S", "SC+SC"]
TRIALS = 6


def _trial_rows(seed: int) -> list[dict]:
    """Every (method, group, trial) row of a compare run, with random outcomes (some failures, one error)."""
    rng = np.random.default_rng(seed)
    rows = []
    for g, group in enumerate(GROUPS):
        for t in range(TRIALS):
            for m, (method, label) in enumerate(METHODS):
                ok = bool(rng.random() < 0.7)
                status = "found" if ok else ("error" if (g, t, m) == (1, 3, 0) else "no_plan")
                fe, te = (float(rng.uniform(0, 1e-3)), float(rng.uniform(0, 1e-4))) if ok else (None, None)
                rows.append(
                    {
                        "method": method,
                        "label": label,
                        "method_index": m,
                        "group": group,
                        "group_index": g,
                        "trial": t,
                        "seed": int(rng.integers(1 << 31)),
                        "mass_kg": MASS,
                        "inertia_kgm2": INERTIA,
                        "force_tol": 5e-3,
                        "torque_tol": 5e-4,
                        "status": status,
                        "success": ok,
                        "valid": ok,
                        "time_s": float(rng.uniform(0.01, 5.0)),
                        "checks": int(rng.integers(1, 100)),
                        "force_error": fe,
                        "torque_error": te,
                        "force_error_max": None if fe is None else 2 * fe,
                        "torque_error_max": None if te is None else 2 * te,
                        "sequence": "",
                        "plan_file": "",
                        "error": "RuntimeError: boom" if status == "error" else "",
                    }
                )
    return rows


def _subrun(
    sweep: Path, overrides: list[str], *, metrics: dict | None, trials: list[dict] | None = None
) -> Path:
    path = sweep / ",".join(o.lstrip("+") for o in overrides)
    (path / ".hydra").mkdir(parents=True)
    (path / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    if metrics is not None:
        (path / "metrics.json").write_text(json.dumps(metrics))
    if trials is not None:
        (path / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in trials))
    return path


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path) as fh:
        return list(csv.DictReader(fh))


def _expected(rows: list[dict], method: str, group: str) -> dict[str, float]:
    """The table's numbers computed here from the rows: time over all trials, errors over successes."""
    sel = [r for r in rows if r["method"] == method and r["group"] == group]
    ok = [r for r in sel if r["success"]]
    fe = [r["force_error"] for r in ok]
    te = [r["torque_error"] for r in ok]
    return {
        "trials": len(sel),
        "success_rate": len(ok) / len(sel),
        "time_mean_s": sum(r["time_s"] for r in sel) / len(sel),
        "time_worst_s": max(r["time_s"] for r in sel),
        "force_err_mean_N": sum(fe) / len(fe),
        "force_err_worst_N": max(fe),
        "torque_err_mean_Nm": sum(te) / len(te),
        "torque_err_worst_radps2": max(te) / INERTIA,
        "force_err_mean_mps2": sum(fe) / len(fe) / MASS,
    }


def test_two_shards_merge_into_the_table_of_all_trials(tmp_path: Path):
    rows = _trial_rows(0)
    sweep = tmp_path / "multirun"
    base = ["+experiment=table1", "trials=6", "job.n_shards=2"]
    for shard in (0, 1):
        part = [r for r in rows if r["trial"] % 2 == shard]
        _subrun(sweep, [*base, f"job.shard={shard}"], metrics={"all/trials": len(part)}, trials=part)
    out = tmp_path / "gathered"
    metrics = gather(sweep, out)

    table = _csv(out / "table.csv")
    assert [(r["task"], r["method"]) for r in table] == [(g, m) for g in GROUPS for m, _ in METHODS]
    for line in table:
        for key, value in _expected(rows, line["method"], line["task"]).items():
            assert float(line[key]) == pytest.approx(value, rel=1e-12), (line["task"], line["method"], key)
            assert metrics[f"{line['method']}/{line['task']}/{key}"] == pytest.approx(value, rel=1e-12)
    assert metrics["gather/runs"] == 2 and metrics["gather/missing"] == 0
    assert metrics["gather/trials"] == len(rows) == metrics["all/trials"]
    merged = _csv(out / "trials.csv")
    assert len(merged) == len(rows)
    assert [(r["group"], int(r["trial"]), r["method"]) for r in merged] == sorted(
        ((r["group"], r["trial"], r["method"]) for r in rows),
        key=lambda k: (GROUPS.index(k[0]), k[1], [m for m, _ in METHODS].index(k[2])),
    )
    md = (out / "table.md").read_text()
    assert "MCTS^U" in md and "Incomplete" not in md
    assert "error mean [m/s², rad/s²]" in md
    assert (out / "missing.txt").read_text() == ""
    runs = _csv(out / "runs.csv")
    assert [r["job.shard"] for r in runs] == ["0", "1"] and all(r["status"] == "ok" for r in runs)


def test_a_sub_run_without_metrics_is_listed_as_missing_and_the_table_as_incomplete(tmp_path: Path):
    rows = _trial_rows(1)
    sweep = tmp_path / "multirun"
    base = ["+experiment=table1", "job.n_shards=3"]
    for shard in (0, 1, 2):
        part = [r for r in rows if r["trial"] % 3 == shard]
        if shard == 2:  # crashed after its first two trials
            _subrun(sweep, [*base, f"job.shard={shard}"], metrics=None, trials=part[:2])
        else:
            _subrun(sweep, [*base, f"job.shard={shard}"], metrics={"x/y": 1.0}, trials=part)
    out = tmp_path / "gathered"
    metrics = gather(sweep, out)
    missing = "experiment=table1,job.n_shards=3,job.shard=2"
    assert metrics["gather/missing"] == 1 and metrics["gather/runs"] == 3
    assert (out / "missing.txt").read_text() == missing + "\n"
    runs = {r["run"]: r["status"] for r in _csv(out / "runs.csv")}
    assert runs[missing] == "missing metrics.json"
    assert missing in (out / "runs.md").read_text().split("Missing (no metrics.json):")[1]
    md = (out / "table.md").read_text()
    assert "Incomplete" in md and missing in md
    kept = [r for r in rows if r["trial"] % 3 != 2] + [r for r in rows if r["trial"] % 3 == 2][:2]
    assert metrics["gather/trials"] == len(kept)


def test_an_ablation_reports_median_min_max_over_seeds(tmp_path: Path):
    sweep = tmp_path / "multirun"
    rng = np.random.default_rng(3)
    values: dict[tuple[str, str], list[float]] = {}
    for exploration in ("0.1", "2.0"):
        for seed in ("0", "1", "2"):
            if (exploration, seed) == ("2.0", "2"):
                _subrun(sweep, [f"searcher.exploration={exploration}", f"seed={seed}"], metrics=None)
                continue
            m = {"S/success_rate": float(rng.random()), "S/time_mean_s": float(rng.uniform(0, 3))}
            for k, v in m.items():
                values.setdefault((exploration, k), []).append(v)
            _subrun(sweep, [f"searcher.exploration={exploration}", f"seed={seed}"], metrics=m)
    out = tmp_path / "gathered"
    metrics = gather(sweep, out)
    assert metrics["gather/runs"] == 6 and metrics["gather/missing"] == 1
    abl = _csv(out / "ablation.csv")
    assert len(abl) == 4 and "seed" not in abl[0]
    for line in abl:
        v = values[(line["searcher.exploration"], line["metric"])]
        assert int(line["n"]) == len(v) == (3 if line["searcher.exploration"] == "0.1" else 2)
        assert float(line["median"]) == pytest.approx(float(np.median(v)), rel=1e-12)
        assert float(line["min"]) == pytest.approx(min(v), rel=1e-12)
        assert float(line["max"]) == pytest.approx(max(v), rel=1e-12)
    assert not (out / "table.md").exists()  # no compare trials: nothing to merge


def test_an_ablation_of_sharded_compare_runs_takes_each_seed_from_its_merged_shards(tmp_path: Path):
    sweep = tmp_path / "multirun"
    per_seed = {}
    for seed in (0, 1):
        rows = _trial_rows(10 + seed)
        per_seed[seed] = _expected(rows, "mcts_u", "S")["time_mean_s"]
        for shard in (0, 1):
            part = [r for r in rows if r["trial"] % 2 == shard]
            _subrun(sweep, [f"seed={seed}", "job.n_shards=2", f"job.shard={shard}"], metrics={}, trials=part)
    out = tmp_path / "gathered"
    gather(sweep, out)
    assert len(list((out / "tables").iterdir())) == 2 and (out / "tables.md").exists()
    line = next(r for r in _csv(out / "ablation.csv") if r["metric"] == "mcts_u/S/time_mean_s")
    assert int(line["n"]) == 2
    assert float(line["median"]) == pytest.approx(np.median(list(per_seed.values())), rel=1e-12)
    assert float(line["max"]) == pytest.approx(max(per_seed.values()), rel=1e-12)


def test_bad_input_names_the_parameter(tmp_path: Path):
    with pytest.raises(ValueError, match="job.sweep_dir"):
        gather(tmp_path / "nowhere", tmp_path / "out")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="job.sweep_dir"):
        gather(tmp_path / "empty", tmp_path / "out")
    with pytest.raises(ValueError, match="key=value"):
        parse_overrides(["seed"])


# ------------------------------------------------------------------ the compare rows that gather reads


class _Raising:
    def search(self, problem, solver, *, rng):
        raise RuntimeError("solver backend missing")


class _NoPlan:
    def search(self, problem, solver, *, rng):
        from contactplan.problems.base import SearchResult

        return SearchResult("no_plan", None, None, n_checks=4, n_iterations=9, time_s=1.5)


def _compare_cfg(**job):
    from omegaconf import OmegaConf

    job = {"time_limit_s": None, "force_tol": 5e-3, "torque_tol": 5e-4, **job}
    return OmegaConf.create({"seed": 0, "trials": 2, "job": job})


@pytest.mark.parametrize("searcher, status", [(_Raising(), "error"), (_NoPlan(), "no_plan")])
def test_a_failing_method_is_a_failed_row_with_its_time_not_a_crash(tmp_path: Path, searcher, status):
    from contactplan.jobs.compare import Method, run_trial, summarise_methods
    from contactplan.jobs.manipulation import Components
    from contactplan.problems.cube.problem import CubeProblem

    comp = Components(CubeProblem(), searcher, solver=None, planner="x+y")
    method = Method("m", "M", 0, None, force_tol=5e-3, torque_tol=5e-4)
    row = run_trial(method, comp, _compare_cfg(), 0, ["S"], 1, tmp_path)
    assert row["status"] == status and row["success"] is False and row["valid"] is False
    assert row["group"] == "S" and row["trial"] == 1 and row["method"] == "m" and row["plan_file"] == ""
    assert ("RuntimeError: solver backend missing" in row["error"]) == (status == "error")
    assert row["time_s"] >= 0 and (status == "error" or row["time_s"] == 1.5)
    assert not (tmp_path / "plans").exists()
    (s,) = summarise_methods([row])
    assert s["success_rate"] == 0.0 and s["time_worst_s"] == row["time_s"] and np.isnan(s["force_err_mean_N"])


def test_the_same_trial_draws_the_same_task_for_every_method(tmp_path: Path):
    from contactplan.jobs.compare import Method, run_trial
    from contactplan.jobs.manipulation import Components
    from contactplan.problems.cube.problem import CubeProblem

    seen = []

    class Recording(_NoPlan):
        def search(self, problem, solver, *, rng):
            seen.append((problem.trajectory.key_poses.copy(), rng.random()))
            return super().search(problem, solver, rng=rng)

    comp = Components(CubeProblem(), Recording(), solver=None, planner="x+y")
    for key in ("a", "b"):
        run_trial(Method(key, key, 0, None, 5e-3, 5e-4), comp, _compare_cfg(), 0, ["SC"], 1, tmp_path)
    run_trial(Method("a", "a", 0, None, 5e-3, 5e-4), comp, _compare_cfg(), 0, ["SC"], 0, tmp_path)
    assert np.array_equal(seen[0][0], seen[1][0]) and seen[0][1] == seen[1][1]
    assert not np.array_equal(seen[0][0], seen[2][0])


@pytest.mark.parametrize(
    "methods, key",
    [
        ({}, "job.methods"),
        ({"a b": {"searcher": {"name": "mcts"}, "solver": {"name": "object_admm"}}}, "job.methods.a b"),
        ({"a": {"searcher": {"name": "mcts"}}}, "job.methods.a.solver"),
        ({"a": {"searcher": {"name": "mcts"}, "solver": {"name": "x"}, "budget": 3}}, "job.methods.a.budget"),
        (
            {"a": {"searcher": {"name": "mcts"}, "solver": {"name": "x"}, "force_tol": 0}},
            "job.methods.a.force_tol",
        ),
    ],
)
def test_bad_methods_name_the_key(methods, key):
    from contactplan.jobs.compare import parse_methods

    with pytest.raises(ValueError, match=re.escape(key)):
        parse_methods(methods, force_tol=5e-3, torque_tol=5e-4)


@pytest.mark.parametrize(
    "shard, n_shards, key",
    [(2, 2, "job.shard"), (-1, 2, "job.shard"), (0, 0, "job.n_shards"), (0, 1.5, "job.n_shards")],
)
def test_bad_shards_name_the_key(shard, n_shards, key):
    from contactplan.config import make_config
    from contactplan.jobs.compare import CompareJobConfig

    methods = {"a": {"searcher": {"name": "mcts"}, "solver": {"name": "object_admm"}}}
    with pytest.raises(ValueError, match=f"^{re.escape(key)} "):
        make_config(CompareJobConfig, {"shard": shard, "n_shards": n_shards, "methods": methods}, path="job")
    ok = make_config(CompareJobConfig, {"shard": 1, "n_shards": 3, "methods": methods}, path="job")
    assert (ok.shard, ok.n_shards) == (1, 3)


def test_every_method_is_also_judged_at_the_common_bound(tmp_path: Path):
    """A method whose plans count at a lifted bound (the paper's MIQP reading) succeeds there, and the
    table shows beside it the success at the job's bound, which its plans' residuals do not meet."""
    from contactplan.jobs.compare import Method, paper_rows, run_trial, summarise_methods
    from contactplan.jobs.manipulation import Components
    from contactplan.problems.cube.problem import CubeProblem
    from contactplan.searchers.mcts import MCTS
    from contactplan.solvers.object_admm import ObjectADMM

    loose = ObjectADMM(force_tol=2.0, torque_tol=0.5, max_iters=5, stall_checks=100)
    comp = Components(CubeProblem(), MCTS(budget=3), loose, planner="mcts+object_admm")
    lifted = Method("lifted", "lifted", 0, None, force_tol=1000.0, torque_tol=1000.0)
    row = run_trial(lifted, comp, _compare_cfg(), 0, ["S"], 0, tmp_path)
    assert row["success"] and row["force_error"] > 5e-3  # a plan only the lifted bound accepts
    assert row["success_common"] is False
    (s,) = summarise_methods([row])
    assert s["success_rate"] == 1.0 and s["success_rate_common"] == 0.0
    (paper,) = paper_rows([s])
    assert paper["success"] == "100%" and paper["success at common bound [N, N·m]"] == "0% at 0.005, 0.0005"
