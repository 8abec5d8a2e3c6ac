"""Typed configs: make_config names the full key of a bad key, type or value; the run-config check refuses
overrides that the job does not read."""

from __future__ import annotations

import dataclasses

import pytest
from omegaconf import OmegaConf

from contactplan.checkers.physics import PhysicsCheckConfig
from contactplan.config import ConfigError, check_run_config, make_config, override_root_key
from contactplan.controllers.gait import JumpGait


def test_an_unknown_key_names_its_path_and_the_allowed_keys():
    with pytest.raises(ConfigError, match=r"^checker\.gait\.com_heigt is not a key here; allowed: period"):
        make_config(PhysicsCheckConfig, {"gait": {"com_heigt": 0.2}}, path="checker")


def test_a_wrong_type_names_its_path():
    with pytest.raises(ConfigError, match=r"^checker\.success_checks Value 'many'"):
        make_config(PhysicsCheckConfig, {"success_checks": "many"}, path="checker")


def test_a_nested_value_check_names_the_nested_path():
    with pytest.raises(ConfigError, match=r"^checker\.gait\.period "):
        make_config(PhysicsCheckConfig, {"gait": {"period": 0.33}}, path="checker")
    with pytest.raises(ConfigError, match=r"^job\.methods\.a\.checker\.gait\.mu must be"):
        make_config(PhysicsCheckConfig, {"gait": {"mu": -1.0}}, path="job.methods.a.checker")


def test_defaults_come_from_the_dataclass_and_nested_nodes_become_dataclasses():
    cfg = make_config(PhysicsCheckConfig, {"gait": {"com_height": 0.25}}, path="checker")
    assert isinstance(cfg.gait, JumpGait) and cfg.gait.com_height == 0.25
    assert cfg.gait.period == JumpGait().period and cfg.controller.swing_world is True
    assert dataclasses.is_dataclass(cfg) and cfg == make_config(PhysicsCheckConfig, cfg, path="x")


def _run(**job) -> OmegaConf:
    return OmegaConf.create(
        {
            "name": "t",
            "seed": 0,
            "job": {"name": "plan", **job},
            "problem": {"name": "cube"},
            "method": {"searcher": {"name": "mcts"}, "solver": {"name": "object_admm"}},
            "logger": {"name": "none"},
        }
    )


def test_the_run_check_refuses_an_override_the_job_does_not_read():
    from contactplan import plugins

    plugins.load_all()
    check_run_config(_run(), overrides=["seed=3", "method.searcher.budget=5", "~robot"])
    with pytest.raises(ConfigError, match=r"^trials is not read by job 'plan'"):
        check_run_config(_run(), overrides=["trials=3"])
    with pytest.raises(ConfigError, match=r"^job\.plott is not a key here"):
        check_run_config(_run(plott=True))
    bad = _run()
    bad.method.searcher.budget = 0
    with pytest.raises(ConfigError, match=r"^method\.searcher\.budget must be"):
        check_run_config(bad)


@pytest.mark.parametrize(
    ("override", "root"),
    [
        ("+job.methods.a.solver.rho=3", "job"),
        ("method/searcher=random_shooting", "method"),
        ("searcher@method.searcher=mcts", "method"),
        ("~problem", None),
        ("+experiment=table1", None),
        ("hydra.run.dir=/tmp/x", None),
        ("trials=3", "trials"),
    ],
)
def test_override_root_key(override, root):
    assert override_root_key(override) == root


def test_a_mapping_given_replaces_its_default():
    from contactplan.jobs.stones_benchmark import StonesBenchmarkJobConfig

    job = make_config(StonesBenchmarkJobConfig, {"settings": {"alpha0": {"alpha_xy": 0.0}}}, path="job")
    assert job.settings == {"alpha0": {"alpha_xy": 0.0}}  # the default "randomised" is not added back
    assert set(make_config(StonesBenchmarkJobConfig, {}, path="job").settings) == {"alpha0", "randomised"}


def test_collect_group_trials_are_checked_and_groups_outside_the_tasks_are_unused():
    from contactplan.config import make_config
    from contactplan.jobs.collect import CollectJobConfig

    cfg = make_config(CollectJobConfig, {"tasks": [["S"]], "group_trials": {"L+P": 3}}, path="job")
    assert cfg.group_trials == {"L+P": 3}
    with pytest.raises(ConfigError, match=r"^job\.group_trials\.L\+X"):
        make_config(CollectJobConfig, {"group_trials": {"L+X": 3}}, path="job")
    with pytest.raises(ConfigError, match=r"^job\.group_trials\.L\+P must be an integer >= 1"):
        make_config(CollectJobConfig, {"group_trials": {"L+P": 0}}, path="job")
