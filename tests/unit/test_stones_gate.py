"""The gate in front of the dynamic check: the whole-plan centroidal ADMM and the legs' reach."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from contactplan.checkers.centroidal import CentroidalCheck
from contactplan.controllers.gait import JumpGait
from contactplan.jobs.locomotion import CHECK_COUNT_COLUMNS, _check_counts
from contactplan.jobs.stones_benchmark import _gate_summary
from contactplan.problems.stepping_stones.problem import SteppingStonesProblem
from contactplan.problems.stepping_stones.terrain import generate_terrain
from contactplan.solvers.centroidal_admm import CentroidalADMM

START = (50, 48, 32, 30)


@dataclasses.dataclass
class Verdict:
    feasible: bool
    score: float = 0.0
    time_s: float = 0.0
    reason: str = ""


class Physics:
    """Stands in for the physics check: a gait (the gate plans with it) and a fixed verdict; records calls."""

    def __init__(self, feasible: bool = True) -> None:
        self.gait, self.feasible, self.calls = JumpGait(), feasible, []

    def check(self, terrain, jumps, solver):
        self.calls.append(list(jumps))
        return Verdict(self.feasible, reason="success" if self.feasible else "fell")


NEAR = tuple(s + 9 for s in START)  # one row ahead


def _map(goal=NEAR, raise_goal=0.0):
    """An alpha = 0 map, the goal stones raised by ``raise_goal`` m."""
    ter = generate_terrain(rng=np.random.default_rng(0), n_removed=0)
    stones = ter.stones.copy()
    stones[list(goal), 2] += raise_goal
    return dataclasses.replace(ter, goal=goal, stones=stones, heights=stones[:, 2])


def test_the_centroidal_check_rejects_a_jump_too_high_for_the_forces():
    check = CentroidalCheck(mass=2.5)
    high = check.check(_map(raise_goal=0.8), [START, START, NEAR], CentroidalADMM())
    assert not high.feasible and high.reason.startswith("centroidal ADMM: dynamics violation")
    near = check.check(_map(), [START, START, NEAR], CentroidalADMM())
    assert near.feasible and near.reason == "" and 0.15 < near.stats["leg_reach_m"] < 0.3


def test_the_leg_reach_limit_rejects_a_plan_the_admm_solves():
    ter = _map()
    plan = [START, START, NEAR]
    loose = CentroidalCheck(mass=2.5, leg_reach=0.30).check(ter, plan, CentroidalADMM())
    assert loose.feasible
    tight = CentroidalCheck(mass=2.5, leg_reach=0.10).check(ter, plan, CentroidalADMM())
    assert not tight.feasible and tight.reason.startswith("leg reach: ") and "> 0.1 m" in tight.reason
    assert tight.stats["dynamics_violation"] < 1e-3  # the ADMM itself converged


def test_a_plan_the_gate_rejects_never_reaches_the_checker():
    physics = Physics(feasible=True)
    task = SteppingStonesProblem(checker=physics, gate="enforce").task(_map(raise_goal=0.8))
    ev = task.evaluate((START, NEAR), CentroidalADMM())
    assert not ev.feasible and ev.reward == -1.0 and ev.checked and physics.calls == []
    assert task.check_log[0]["gate"] is False and task.check_log[0]["feasible"] is None
    assert task.timing["gate_s"] > 0 and "checker_s" not in task.timing
    # a plan the gate passes goes on to the checker, which decides
    task = SteppingStonesProblem(checker=Physics(feasible=False), gate="enforce").task(_map())
    ev = task.evaluate((START, NEAR), CentroidalADMM())
    assert not ev.feasible and len(task.checker.calls) == 1
    assert (task.check_log[0]["gate"], task.check_log[0]["feasible"]) == (True, False)


def test_audit_runs_both_and_the_checker_decides():
    physics = Physics(feasible=True)
    task = SteppingStonesProblem(checker=physics, gate="audit").task(_map(raise_goal=0.8))
    ev = task.evaluate((START, NEAR), CentroidalADMM())
    assert ev.feasible and len(physics.calls) == 1
    assert (task.check_log[0]["gate"], task.check_log[0]["feasible"]) == (False, True)
    counts = _check_counts(task)
    assert counts["gate_fail_check_pass"] == 1 and counts["physics_checks"] == 1
    off = SteppingStonesProblem(checker=Physics(), gate="off").task(_map(raise_goal=0.8))
    assert off.gate_checker is None and off.evaluate((START, NEAR), CentroidalADMM()).feasible


def test_no_gate_in_front_of_the_centroidal_check_itself():
    check = CentroidalCheck(mass=2.5)
    assert SteppingStonesProblem(checker=check, gate="enforce").gate_checker is None


def test_the_confusion_matrix_adds_up_over_maps():
    rows = [
        {"gate_pass_check_pass": 3, "gate_pass_check_fail": 1, "gate_fail_check_fail": 2},
        {"gate_pass_check_pass": 1, "gate_fail_check_pass": 1, "gate_fail_check_not_run": 4},
    ]
    out = _gate_summary("alpha0", rows)
    assert [out[k] for k in CHECK_COUNT_COLUMNS] == [4, 1, 1, 2, 4]
    assert out["gate_agreement"] == pytest.approx(6 / 8) and out["gate_precision"] == pytest.approx(4 / 5)
    assert np.isnan(_gate_summary("x", [{}])["gate_agreement"])


def test_leg_clearance_finds_a_knee_over_a_stone():
    """FL stretched one row ahead of its hip: the knee (pointing back) drops towards the FL start stone."""
    check = CentroidalCheck(mass=2.5, leg_clearance=0.0)
    ter = _map()
    com = np.array([[0.0, 0.0, 0.33]])  # over the start centre, 0.23 m above the stones
    contact = np.ones((1, 4), dtype=bool)
    stand = ter.stones[list(START)][None]
    clear, *_ = check.leg_clearance(ter, com, stand, contact)
    assert clear > 0.02  # standing: every leg clear of the neighbouring stones
    stretched = ter.stones[[59, 48, 32, 30]][None]
    low, k, n, stone = check.leg_clearance(ter, com, stretched, contact)
    assert (k, n, stone) == (0, 0, 50) and low < clear
    stones = ter.stones.copy()
    stones[50, 2] += 0.15  # the stone under the knee 15 cm higher
    tall = dataclasses.replace(ter, stones=stones, heights=stones[:, 2])
    hit, _, n, stone = check.leg_clearance(tall, com, stretched, contact)
    assert hit < 0 and (n, stone) == (0, 50)
    # the gate turns it into a verdict on a whole plan
    gate = CentroidalCheck(mass=2.5, leg_clearance=0.5)
    out = gate.check(ter, [START, START, NEAR], CentroidalADMM())
    assert (
        not out.feasible and out.reason.startswith("leg clearance: ") and out.stats["leg_clearance_m"] < 0.5
    )


def test_the_static_leg_check_of_stances_at_rest():
    """Stances held at rest: the start and the row ahead pass; a stance with a foot a stone too far out fails
    the reach; a stone raised beside a leg fails the clearance; with neither limit set everything passes."""
    ter = _map()
    check = CentroidalCheck(mass=2.5, leg_reach=0.30, leg_clearance=0.03)
    assert check.stance_legs_ok(ter, [START, NEAR])
    wide = (START[0] + 2, *START[1:])  # FL two columns out: 0.2 m from its place
    assert not CentroidalCheck(mass=2.5, leg_reach=0.30).stance_legs_ok(ter, [START, wide])
    stones = ter.stones.copy()
    stones[41, 2] += 0.2  # the stone behind the FL foot, 20 cm higher: beside its knee (pointing back)
    tall = dataclasses.replace(ter, stones=stones, heights=stones[:, 2])
    clearance = CentroidalCheck(mass=2.5, leg_clearance=0.05)
    assert clearance.stance_legs_ok(ter, [START]) and not clearance.stance_legs_ok(tall, [START])
    assert CentroidalCheck(mass=2.5).stance_legs_ok(tall, [START, wide])


def test_the_first_gate_budget_rejections_are_free():
    task = SteppingStonesProblem(checker=Physics(), gate="enforce", gate_budget=1).task(_map(raise_goal=0.8))
    first = task.evaluate((START, NEAR), CentroidalADMM())
    second = task.evaluate((START, (49, 47, 31, 29), NEAR), CentroidalADMM())  # another plan, same goal
    assert not first.feasible and not first.checked  # within the gate budget
    assert not second.feasible and second.checked and task.gate_rejections == 2


def test_after_gate_fallback_rejections_physics_decides():
    physics = Physics(feasible=True)
    task = SteppingStonesProblem(checker=physics, gate="enforce", gate_fallback=1).task(_map(raise_goal=0.8))
    first = task.evaluate((START, NEAR), CentroidalADMM())
    assert not first.feasible and physics.calls == [] and task.gate_rejections == 1
    second = task.evaluate((START, (49, 47, 31, 29), NEAR), CentroidalADMM())  # the gate rejects it too
    assert second.feasible and len(physics.calls) == 1 and task.gate_rejections == 1
    assert (task.check_log[1]["gate"], task.check_log[1]["feasible"]) == (False, True)
    assert _check_counts(task)["gate_fail_check_pass"] == 1
    with pytest.raises(ValueError, match="^gate_fallback "):
        SteppingStonesProblem(gate_fallback=-1)
