"""Plan files: save/load and the independent checker, rule by rule on mutated copies of the examples."""

from __future__ import annotations

import copy
import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from contactplan.plans import (
    MANIPULATION_SCHEMA,
    STEPPING_STONES_SCHEMA,
    PlanFormatError,
    check_manipulation_plan,
    check_plan,
    check_reported,
    check_stepping_stones_plan,
    is_feasible_plan,
    load_plan,
    manipulation_residuals,
    save_plan,
)
from contactplan.plans.__main__ import main

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / "tests" / "fixtures"
# The shared folder beside the repository (the layout CI checks out): the format pages and their examples.
SHARED_EXAMPLES = REPO.parent / "shared" / "schemas" / "examples"
MANIP_FILE = FIXTURES / "manipulation_plan_slide.json"
STONES_FILE = FIXTURES / "stepping_stones_plan_forward.json"
TOLS = {"force_tol": 0.005, "torque_tol": 0.0005}
# Mutations that change forces also change the residuals; these tolerances isolate the rule under test.
LOOSE = {"force_tol": 1e9, "torque_tol": 1e9}


def _tags(violations: list[str]) -> set[str]:
    return {tag for v in violations for tag in re.findall(r"\[([a-z][a-z _/-]*)\]", v)}


@pytest.fixture
def manip() -> dict:
    return load_plan(MANIP_FILE)


@pytest.fixture
def stones() -> dict:
    return load_plan(STONES_FILE)


def _free() -> dict:
    return {"surface": None, "point": None, "force": None}


# ---------------------------------------------------------------------------------------------------------
# The examples
# ---------------------------------------------------------------------------------------------------------


def test_fixtures_are_the_shared_examples():
    if not SHARED_EXAMPLES.is_dir():
        # On CI the shared folder is checked out beside the repository: its absence is a failure there.
        assert not os.environ.get("CI"), f"CI is set but {SHARED_EXAMPLES} (../shared) is missing"
        pytest.skip(f"{SHARED_EXAMPLES} not present (set CI=1 to make this a failure)")
    for name in (MANIP_FILE.name, STONES_FILE.name):
        assert json.loads((FIXTURES / name).read_text()) == json.loads((SHARED_EXAMPLES / name).read_text())


def test_a_missing_shared_folder_skips_locally_and_fails_on_ci(monkeypatch, tmp_path):
    import sys

    monkeypatch.setattr(sys.modules[__name__], "SHARED_EXAMPLES", tmp_path / "absent")
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception):
        test_fixtures_are_the_shared_examples()
    monkeypatch.setenv("CI", "1")
    with pytest.raises(AssertionError, match="CI is set"):
        test_fixtures_are_the_shared_examples()


def test_docs_examples_are_the_fixtures():
    for name in (MANIP_FILE.name, STONES_FILE.name):
        assert json.loads((REPO / "docs" / "examples" / name).read_text()) == json.loads(
            (FIXTURES / name).read_text()
        )


def test_manipulation_example_is_valid(manip):
    assert manip["schema"] == MANIPULATION_SCHEMA
    assert check_manipulation_plan(manip, **TOLS) == []
    assert is_feasible_plan(manip, **TOLS)
    e_f, e_t = manipulation_residuals(manip)
    assert e_f.shape == e_t.shape == (len(manip["trajectory"]["pose"]),)
    assert np.all(e_f < 1e-12) and np.all(e_t < 1e-12)
    assert check_reported(manip) == []


def test_stepping_stones_example_is_valid(stones):
    assert stones["schema"] == STEPPING_STONES_SCHEMA
    assert check_stepping_stones_plan(stones) == []
    assert check_plan(stones, **TOLS) == []
    assert check_reported(stones) == []


# ---------------------------------------------------------------------------------------------------------
# Writing and loading
# ---------------------------------------------------------------------------------------------------------


def test_round_trip_with_numpy_values(manip, tmp_path):
    plan = copy.deepcopy(manip)
    plan["trajectory"]["pose"] = np.asarray(plan["trajectory"]["pose"])
    plan["object"]["mass"] = np.float32(0.5)
    plan["task"]["contact_duration"] = np.int64(1)
    plan["reported"]["feasible"] = np.bool_(True)
    path = save_plan(plan, tmp_path / "new" / "sub" / "plan.json")
    assert path == tmp_path / "new" / "sub" / "plan.json"
    assert [p.name for p in path.parent.iterdir()] == ["plan.json"]  # no temporary file left behind
    back = load_plan(path)
    assert back == manip
    assert isinstance(back["task"]["contact_duration"], int)
    assert back["reported"]["feasible"] is True


def test_save_refuses_nan_naming_the_key_path(manip, tmp_path):
    manip["contacts"][2][0]["force"][1] = float("nan")
    with pytest.raises(ValueError, match=re.escape("contacts[2][0].force[1]")):
        save_plan(manip, tmp_path / "plan.json")
    assert list(tmp_path.iterdir()) == []
    manip["contacts"][2][0]["force"][1] = 0.0
    manip["trajectory"]["pose"] = np.full((2, 7), np.inf)
    with pytest.raises(ValueError, match=re.escape("trajectory.pose[0][0]")):
        save_plan(manip, tmp_path / "plan.json")


def test_save_overwrites_atomically(manip, tmp_path):
    path = save_plan(manip, tmp_path / "plan.json")
    manip["reported"]["planner"] = "other"
    save_plan(manip, path)
    assert load_plan(path)["reported"]["planner"] == "other"
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]


def test_wrong_schema_names_the_file(manip, tmp_path):
    manip["schema"] = "contactplan.manipulation_plan/2"
    path = save_plan(manip, tmp_path / "wrong.json")
    with pytest.raises(PlanFormatError, match=r"wrong\.json.*schema id"):
        load_plan(path)
    assert issubclass(PlanFormatError, ValueError)


def test_schema_argument_of_load(tmp_path, manip):
    path = save_plan(manip, tmp_path / "m.json")
    assert load_plan(path, schema=MANIPULATION_SCHEMA) == manip
    with pytest.raises(PlanFormatError, match="m.json"):
        load_plan(path, schema=STEPPING_STONES_SCHEMA)


def test_missing_schema_and_missing_key_are_named(manip, tmp_path):
    plan = copy.deepcopy(manip)
    del plan["schema"]
    with pytest.raises(PlanFormatError, match=r"a\.json.*'schema'"):
        load_plan(save_plan(plan, tmp_path / "a.json"))
    plan = copy.deepcopy(manip)
    del plan["task"]["initial_pose"]
    with pytest.raises(PlanFormatError, match=r"b\.json.*'task\.initial_pose'"):
        load_plan(save_plan(plan, tmp_path / "b.json"))
    plan = copy.deepcopy(manip)
    del plan["contacts"][3][1]["force"]
    with pytest.raises(PlanFormatError, match=re.escape("'contacts[3][1].force'")):
        load_plan(save_plan(plan, tmp_path / "c.json"))


def test_stepping_optional_sections(stones, tmp_path):
    plan = copy.deepcopy(stones)
    del plan["centroidal"], plan["execution"]
    assert load_plan(save_plan(plan, tmp_path / "a.json")) == plan
    del stones["centroidal"]["forces"]
    with pytest.raises(PlanFormatError, match="'centroidal.forces'"):
        load_plan(save_plan(stones, tmp_path / "b.json"))


def test_not_json_and_nan_in_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(PlanFormatError, match=r"bad\.json.*not a JSON"):
        load_plan(bad)
    nan = tmp_path / "nan.json"
    nan.write_text(MANIP_FILE.read_text().replace("5.024000000000001", "NaN", 1))
    with pytest.raises(PlanFormatError, match=r"nan\.json.*contacts\[0\]\[0\]\.force\[0\]"):
        load_plan(nan)
    with pytest.raises(PlanFormatError, match="missing.json"):
        load_plan(tmp_path / "missing.json")


# ---------------------------------------------------------------------------------------------------------
# Manipulation rules: each mutation breaks exactly one rule
# ---------------------------------------------------------------------------------------------------------


def _only(plan: dict, tag: str, tols: dict = LOOSE) -> list[str]:
    violations = check_manipulation_plan(plan, **tols)
    assert _tags(violations) == {tag}, violations
    assert not is_feasible_plan(plan, **tols)
    return violations


def test_cone_rejects_force_inside_pyramid(manip):
    fn = 5.024
    ft = 0.9 * manip["object"]["mu"] * fn  # each component within mu*fn, the norm is not
    manip["contacts"][3][0]["force"] = [fn, ft, ft]
    (msg,) = _only(manip, "coulomb cone")
    assert "step 3" in msg and "finger 0" in msg


def test_cone_rejects_pulling_force(manip):
    manip["contacts"][4][1]["force"] = [1.0, 0.0, 0.0]  # surface 0 has inward normal -x
    (msg,) = _only(manip, "coulomb cone")
    assert "step 4, finger 1" in msg


def test_cone_accepts_force_on_its_boundary(manip):
    fn = 5.024
    ft = manip["object"]["mu"] * fn / math.sqrt(2.0)
    manip["contacts"][3][0]["force"] = [fn, ft, ft]
    assert "coulomb cone" not in _tags(check_manipulation_plan(manip, **LOOSE))


def test_sticking_point_moved_two_mm(manip):
    manip["contacts"][5][0]["point"] = [-0.05, 0.002, 0.0]
    violations = _only(manip, "sticking")
    assert len(violations) == 2  # it moves in at step 5 and back at step 6
    assert "step 5, finger 0" in violations[0]


def test_sticking_point_moved_half_mm_is_accepted(manip):
    manip["contacts"][5][0]["point"] = [-0.05, 0.0005, 0.0]
    assert check_manipulation_plan(manip, **LOOSE) == []


def test_bottom_face(manip):
    manip["surfaces"].append(
        {
            "id": 5,
            "center": [0.0, 0.0, -0.05],
            "normal": [0.0, 0.0, 1.0],
            "tangents": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            "half_extents": [0.04, 0.04],
        }
    )
    assert check_manipulation_plan(manip, **TOLS) == []  # a bottom surface nobody touches is fine
    for step in manip["contacts"]:
        step[1] = {"surface": 5, "point": [0.0, 0.0, -0.05], "force": [0.0, 0.0, 1.0]}
    violations = _only(manip, "bottom face")
    assert len(violations) == len(manip["contacts"])


def test_bottom_face_follows_the_initial_pose(manip):
    # Rolled -90 degrees about x: the object's +y face is down, so surface 2 (on +y) is the bottom face.
    s = math.sqrt(0.5)
    q = [-s, 0.0, 0.0, s]
    manip["task"]["initial_pose"][3:] = q
    manip["task"]["key_poses"][0][3:] = q
    for step in manip["contacts"]:
        step[1] = {"surface": 2, "point": [0.0, 0.05, 0.0], "force": [0.0, -1.0, 0.0]}
    assert _tags(check_manipulation_plan(manip, **LOOSE)) == {"bottom face"}


def test_two_fingers_on_one_surface(manip):
    for step in manip["contacts"]:
        step[0] = {"surface": 1, "point": [-0.05, 0.0, 0.01], "force": [2.012, 0.0, 0.0]}
        step[1] = {"surface": 1, "point": [-0.05, 0.0, -0.01], "force": [2.012, 0.0, 0.0]}
    violations = _only(manip, "one finger per surface", TOLS)  # balanced: residuals still ~0
    assert "step 0, finger 1 (surface 1)" in violations[0]


def test_two_fingers_switching_in_one_step(manip):
    for t in range(5):
        manip["contacts"][t] = [_free(), _free()]
    (msg,) = _only(manip, "one change per step")
    assert "step 5" in msg


def test_make_contact_under_acceleration_is_allowed(manip):
    for t in range(5):
        manip["contacts"][t][1] = _free()
    assert check_manipulation_plan(manip, **LOOSE) == []


def test_break_under_acceleration(manip):
    for t in range(5, 10):
        manip["contacts"][t][1] = _free()
    (msg,) = _only(manip, "break under acceleration")
    assert "step 5, finger 1" in msg


def test_break_where_acceleration_is_zero_is_allowed(manip):
    for t in range(5, 10):
        manip["contacts"][t][1] = _free()
    manip["trajectory"]["linear_acceleration"][5] = [0.0, 0.0, 0.0]
    assert check_manipulation_plan(manip, **LOOSE) == []
    manip["trajectory"]["angular_acceleration"][5] = [0.0, 0.0, 1e-3]
    assert _tags(check_manipulation_plan(manip, **LOOSE)) == {"break under acceleration"}


def test_moving_to_another_surface_counts_as_a_break(manip):
    for t in range(5, 10):
        manip["contacts"][t][1] = {"surface": 2, "point": [0.0, 0.05, 0.0], "force": [0.0, -1.0, 0.0]}
    (msg,) = _only(manip, "break under acceleration")
    assert "step 5, finger 1 (surface 0)" in msg


def test_run_shorter_than_contact_duration(manip):
    manip["task"]["contact_duration"] = 3
    assert check_manipulation_plan(manip, **TOLS) == []
    for t in list(range(0, 4)) + list(range(6, 10)):
        manip["contacts"][t][1] = _free()
    manip["trajectory"]["linear_acceleration"][6] = [0.0, 0.0, 0.0]  # the break itself is allowed
    (msg,) = _only(manip, "contact duration")
    assert "steps 4-5, finger 1" in msg


def test_run_cut_by_the_end_of_the_horizon_must_still_last_d(manip):
    manip["task"]["contact_duration"] = 3
    for t in range(8):
        manip["contacts"][t][1] = _free()
    (msg,) = _only(manip, "contact duration")
    assert "steps 8-9, finger 1" in msg


def test_slide_force_off_the_boundary(manip):
    manip["environment_contacts"][2][3]["force"][0] *= 0.9
    (msg,) = _only(manip, "env slide")
    assert "step 2, environment contact 3" in msg


def test_slide_force_in_the_sliding_direction(manip):
    manip["environment_contacts"][2][0]["force"][0] *= -1.0
    _only(manip, "env slide")


def test_slide_force_within_one_percent_is_accepted(manip):
    manip["environment_contacts"][2][3]["force"][0] *= 0.995
    assert check_manipulation_plan(manip, **LOOSE) == []


def test_stick_force_outside_the_env_cone(manip):
    entry = manip["environment_contacts"][6][1]
    entry["mode"] = "stick"
    assert check_manipulation_plan(manip, **TOLS) == []  # on the boundary: inside the closed cone
    entry["force"][0] *= 1.2
    (msg,) = _only(manip, "env stick cone")
    assert "step 6, environment contact 1" in msg


def test_env_force_pulling_down(manip):
    manip["environment_contacts"][1][0]["force"] = [0.0, 0.0, -0.1]
    manip["environment_contacts"][1][0]["mode"] = "stick"
    _only(manip, "env force up")


def test_env_mode_must_be_stick_or_slide(manip):
    manip["environment_contacts"][1][0]["mode"] = "roll"
    _only(manip, "env mode", TOLS)


def test_env_point_not_a_corner(manip):
    manip["environment_contacts"][3][0]["point"] = [-0.05, -0.03, -0.05]
    (msg,) = _only(manip, "env corner")
    assert "step 3, environment contact 0" in msg


def test_env_point_off_the_ground(manip):
    manip["trajectory"]["pose"][4][2] += 0.005  # the object lifted by 5 mm at step 4
    violations = _only(manip, "env ground", TOLS)
    assert len(violations) == 4 and all("step 4" in v for v in violations)


def test_point_off_the_surface_in_plane(manip):
    for step in manip["contacts"]:
        step[0]["point"] = [-0.05, 0.045, 0.0]
    violations = _only(manip, "point on surface")
    assert len(violations) == len(manip["contacts"])


def test_point_off_the_surface_along_the_normal(manip):
    for step in manip["contacts"]:
        step[1]["point"] = [0.052, 0.0, 0.0]
    (first, *_) = _only(manip, "point on surface", TOLS)
    assert "along its normal" in first


def test_free_finger_with_a_force(manip):
    for t in range(10):
        manip["contacts"][t][1] = {"surface": None, "point": None, "force": [0.0, 0.0, 0.0]}
    assert "free finger" not in _tags(check_manipulation_plan(manip, **LOOSE))  # a zero force is accepted
    manip["contacts"][2][1]["force"] = [0.0, 0.1, 0.0]
    assert "free finger" in _tags(check_manipulation_plan(manip, **LOOSE))


def test_surface_geometry(manip):
    manip["surfaces"][4]["normal"] = [0.0, 0.0, 1.0]  # outward: not the face's inward normal
    _only(manip, "surface geometry", TOLS)
    manip["surfaces"][4]["normal"] = [0.0, 0.0, -1.0]
    manip["surfaces"][3]["tangents"] = [[1.0, 0.0, 0.0], [0.6, 0.0, 0.8]]
    _only(manip, "surface geometry", TOLS)
    manip["surfaces"][3]["tangents"] = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    manip["surfaces"][3]["center"] = [0.0, -0.04, 0.0]  # inside the box, not on a face
    _only(manip, "surface geometry", TOLS)


def test_lengths_and_finger_count(manip):
    plan = copy.deepcopy(manip)
    plan["contacts"].pop()
    assert _tags(check_manipulation_plan(plan, **TOLS)) == {"lengths"}
    plan = copy.deepcopy(manip)
    plan["trajectory"]["angular_velocity"].pop()
    assert _tags(check_manipulation_plan(plan, **TOLS)) == {"shape"}
    plan = copy.deepcopy(manip)
    plan["contacts"][7].append(_free())
    (msg,) = check_manipulation_plan(plan, **TOLS)
    assert "[finger count]" in msg and "step 7" in msg


def test_force_residual(manip):
    for step in manip["contacts"]:
        step[0]["force"] = [5.1, 0.0, 0.0]  # 0.076 N too much along x at every step
    (msg,) = _only(manip, "force residual", TOLS)
    assert "0.076" in msg
    assert check_manipulation_plan(manip, force_tol=0.08, torque_tol=TOLS["torque_tol"]) == []
    assert check_reported(manip) != []  # the file still reports a zero error


def test_torque_residual(manip):
    for step in manip["contacts"]:
        step[0]["point"] = [-0.05, 0.0, 0.01]
        step[1]["point"] = [0.05, 0.0, 0.01]
    _only(manip, "torque residual", TOLS)
    e_f, e_t = manipulation_residuals(manip)
    # (-0.05, 0, 0.01) x (5.024, 0, 0) + (0.05, 0, 0.01) x (-1, 0, 0) = (0, 0.01 * (5.024 - 1), 0)
    np.testing.assert_allclose(e_t, 0.01 * (5.024 - 1.0), rtol=1e-12)
    assert np.all(e_f < 1e-12)


# ---------------------------------------------------------------------------------------------------------
# Residuals on a hand-made single step
# ---------------------------------------------------------------------------------------------------------


def _single_step_plan() -> dict:
    s = math.sqrt(0.5)
    pose = [0.0, 0.0, 0.05, 0.0, 0.0, s, s]  # yaw +90 degrees: R (x, y, z) = (-y, x, z)
    return {
        "schema": MANIPULATION_SCHEMA,
        "task": {
            "primitives": ["S"],
            "seed": None,
            "dt": 0.1,
            "contact_duration": 1,
            "initial_pose": pose,
            "goal_pose": pose,
            "key_poses": [pose, pose],
        },
        "object": {
            "size": [0.1, 0.1, 0.1],
            "mass": 0.5,
            "inertia": [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]],
            "mu": 0.8,
            "mu_env": 0.8,
            "gravity": [0.0, 0.0, -9.81],
        },
        "surfaces": [
            {
                "id": 4,
                "center": [0.0, 0.0, 0.05],
                "normal": [0.0, 0.0, -1.0],
                "tangents": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                "half_extents": [0.04, 0.04],
            }
        ],
        "trajectory": {
            "pose": [pose],
            "linear_velocity": [[0.0, 0.0, 0.0]],
            "angular_velocity": [[1.0, 1.0, 0.0]],
            "linear_acceleration": [[1.0, 0.0, 0.0]],
            "angular_acceleration": [[1.0, 0.0, 0.0]],
        },
        "contacts": [
            [{"surface": 4, "point": [0.01, 0.0, 0.05], "force": [0.0, 0.0, -2.0]}, _free()],
        ],
        "environment_contacts": [[{"point": [0.05, 0.05, -0.05], "force": [0.0, 0.0, 1.0], "mode": "stick"}]],
        "reported": {
            "feasible": False,
            "force_error": 0.0,
            "torque_error": 0.0,
            "solve_time_s": 0.0,
            "planner": "x",
        },
    }


def test_residuals_by_hand():
    e_f, e_t = manipulation_residuals(_single_step_plan())
    # Forces: finger (0, 0, -2) + ground (0, 0, 1) + m g (0, 0, -4.905) - m a (0.5, 0, 0).
    assert e_f.shape == (1,)
    assert e_f[0] == pytest.approx(math.hypot(0.5, 5.905), rel=1e-12)
    # Moments about the centre of mass, world frame (R p = (-p_y, p_x, p_z)):
    #   finger (0, 0.01, 0.05) x (0, 0, -2) = (-0.02, 0, 0);
    #   ground (-0.05, 0.05, -0.05) x (0, 0, 1) = (0.05, 0.05, 0).
    # World inertia R diag(1, 2, 3) R^T = diag(2, 1, 3): I alpha = (2, 0, 0); I omega = (2, 1, 0);
    # omega x I omega = (1, 1, 0) x (2, 1, 0) = (0, 0, -1). Required: (2, 0, -1).
    expected = np.linalg.norm(np.array([-0.02 + 0.05, 0.05, 0.0]) - np.array([2.0, 0.0, -1.0]))
    assert e_t[0] == pytest.approx(expected, rel=1e-12)


def test_residuals_skip_free_fingers():
    plan = _single_step_plan()
    plan["contacts"][0][1] = {"surface": None, "point": None, "force": [0.0, 0.0, 0.0]}
    a = manipulation_residuals(plan)
    plan["contacts"][0][1] = _free()
    b = manipulation_residuals(plan)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])


def test_residuals_use_the_quaternion_xyzw():
    plan = _single_step_plan()
    plan["environment_contacts"] = [[]]
    plan["trajectory"]["angular_velocity"] = [[0.0, 0.0, 0.0]]
    plan["trajectory"]["angular_acceleration"] = [[0.0, 0.0, 0.0]]
    # Finger at (0.01, 0, 0.05) pushing -z: moment (-0.02, 0, 0) rotated by yaw +90, (0, 0.02, 0) without.
    _, e_t = manipulation_residuals(plan)
    assert e_t[0] == pytest.approx(0.02)
    plan["contacts"][0][0]["force"] = [0.0, 1.0, 0.0]
    # R p = (0, 0.01, 0.05); (0, 0.01, 0.05) x (0, 1, 0) = (-0.05, 0, 0).
    _, e_t = manipulation_residuals(plan)
    assert e_t[0] == pytest.approx(0.05)


# ---------------------------------------------------------------------------------------------------------
# Stepping-stone rules
# ---------------------------------------------------------------------------------------------------------


def _stances_only(plan: dict) -> dict:
    del plan["centroidal"], plan["execution"]
    return plan


def _only_stones(plan: dict, tag: str) -> list[str]:
    violations = check_stepping_stones_plan(plan)
    assert _tags(violations) == {tag}, violations
    return violations


def test_removed_stone_is_never_a_foothold(stones):
    plan = _stances_only(stones)
    plan["terrain"]["removed"].append(59)  # FL of stance 1, HL of the goal
    violations = _only_stones(plan, "removed stone")
    assert any("stance 1, foot FL" in v for v in violations)
    assert any("goal, foot HL" in v for v in violations)


def test_invalid_stone_id(stones):
    plan = _stances_only(stones)
    plan["jumps"][1][2] = 500
    _only_stones(plan, "stone id")


def test_jumps_start_and_end(stones):
    plan = _stances_only(copy.deepcopy(stones))
    plan["start"] = [51, 49, 33, 31]
    assert "start" in _tags(check_stepping_stones_plan(plan))
    plan = _stances_only(copy.deepcopy(stones))
    plan["goal"] = [68, 66, 50, 48]
    assert "goal" in _tags(check_stepping_stones_plan(plan))


def test_four_different_stones(stones):
    plan = _stances_only(stones)
    plan["jumps"][1][3] = plan["jumps"][1][2]
    assert "distinct stones" in _tags(check_stepping_stones_plan(plan))


def test_legs_cross(stones):
    plan = _stances_only(stones)
    crossed = [32, 48, 50, 30]  # FL and HL swapped: FL-FR crosses HL-HR
    plan["start"] = plan["goal"] = crossed
    plan["jumps"] = [crossed]
    (msg,) = _only_stones(plan, "legs cross")
    assert "stance 0" in msg


def test_step_too_long(stones):
    plan = _stances_only(stones)
    plan["jumps"] = [plan["start"], [68, 66, 50, 48]]  # two stone columns: 0.38 m
    plan["goal"] = plan["jumps"][-1]
    violations = _only_stones(plan, "step length")
    assert len(violations) == 4


def test_centroidal_force_outside_cone(stones):
    stones["centroidal"]["forces"][1][0] = [3.0, 3.0, 4.0]  # inside the pyramid (mu 0.8, |f_xy| 4.24 > 3.2)
    violations = check_stepping_stones_plan(stones)
    assert "friction cone" in _tags(violations)
    assert any("knot 1, foot FL" in v for v in violations)


def test_centroidal_dynamics(stones):
    stones["centroidal"]["com"][5][2] += 0.01
    violations = _only_stones(stones, "centroidal dynamics")
    assert any("knots 4-5" in v for v in violations)
    assert check_reported(stones) != []  # the file still reports a zero dynamics residual


def test_swing_force_and_foot_on_stone(stones):
    plan = copy.deepcopy(stones)
    plan["centroidal"]["forces"][5][2] = [0.0, 0.0, 1.0]
    assert "swing force" in _tags(check_stepping_stones_plan(plan))
    plan = copy.deepcopy(stones)
    for k in range(4):
        plan["centroidal"]["feet"][k][1][0] += 0.05  # FR off its stone for the whole first stance
    assert "foot on stone" in _tags(check_stepping_stones_plan(plan))
    plan = copy.deepcopy(stones)
    plan["centroidal"]["feet"][2][1][0] += 0.003  # still on the stone, but it slides in stance
    assert "foot still" in _tags(check_stepping_stones_plan(plan))


def test_execution(stones):
    plan = copy.deepcopy(stones)
    plan["execution"]["final_feet_stones"] = [77, 75, 59, None]
    assert _tags(check_stepping_stones_plan(plan)) == {"final stones"}
    plan = copy.deepcopy(stones)
    plan["execution"]["base"][-1][1] -= 0.2
    assert "final base" in _tags(check_stepping_stones_plan(plan))
    plan = copy.deepcopy(stones)
    del plan["execution"]["base"][10]
    assert _tags(check_stepping_stones_plan(plan)) == {"base rate"}
    plan["execution"]["success"] = False
    plan["execution"]["final_feet_stones"] = [None] * 4
    assert _tags(check_stepping_stones_plan(plan)) == {"base rate"}


# ---------------------------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------------------------


def test_cli(manip, tmp_path, capsys):
    assert main(["check", str(MANIP_FILE), str(STONES_FILE)]) == 0
    out = capsys.readouterr().out
    assert out.count(": OK") == 2
    manip["contacts"][5][0]["point"] = [-0.05, 0.002, 0.0]
    bad = save_plan(manip, tmp_path / "bad.json")
    assert main(["check", str(MANIP_FILE), str(bad), "--force-tol", "1", "--torque-tol", "1"]) == 1
    out = capsys.readouterr().out
    assert "bad.json: INVALID" in out and "[sticking]" in out
    (tmp_path / "x.json").write_text("[]")
    assert main(["check", str(tmp_path / "x.json")]) == 1
    assert "x.json: ERROR" in capsys.readouterr().out


def test_cli_uses_the_bounds_recorded_in_the_plan(manip, tmp_path, capsys):
    # A plan judged at lifted bounds (Table 1's MIQP: 1000 N, 1000 N·m): every rule holds, the residuals are
    # far above the default bounds. A heavier object than its forces hold: e_f = 0.5 kg * 9.81 m/s^2.
    manip["object"]["mass"] += 0.5
    e_f, e_t = manipulation_residuals(manip)
    assert e_f.mean() > 1.0
    manip["reported"].update(force_error=float(e_f.mean()), torque_error=float(e_t.mean()))
    unjudged = save_plan(manip, tmp_path / "unjudged.json")
    manip["reported"].update(force_tol=1000.0, torque_tol=1000.0)
    judged = save_plan(manip, tmp_path / "judged.json")

    assert main(["check", str(judged)]) == 0
    out = capsys.readouterr().out
    assert "judged.json: OK" in out
    assert "force_tol = 1000 N (plan)" in out and "torque_tol = 1000 N·m (plan)" in out
    # without a recorded bound: the default, and the output says so
    assert main(["check", str(unjudged)]) == 1
    out = capsys.readouterr().out
    assert "unjudged.json: INVALID" in out and "[force residual]" in out
    assert "force_tol = 0.005 N (default)" in out and "torque_tol = 0.0005 N·m (default)" in out
    # an option overrides the plan's bound, one bound at a time
    assert main(["check", str(judged), "--force-tol", "0.005"]) == 1
    out = capsys.readouterr().out
    assert "force_tol = 0.005 N (command line)" in out and "torque_tol = 1000 N·m (plan)" in out
    assert check_plan(manip) == [] and check_plan(manip, force_tol=0.005) != []


def test_cli_names_the_stepping_stone_bound_and_refuses_a_bad_recorded_one(stones, tmp_path, capsys):
    assert main(["check", str(STONES_FILE)]) == 0
    assert "dynamics_tol = 0.001 (default)" in capsys.readouterr().out
    stones["reported"]["dynamics_tol"] = 1e-4
    path = save_plan(stones, tmp_path / "tight.json")
    main(["check", str(path)])
    assert "dynamics_tol = 0.0001 (plan)" in capsys.readouterr().out
    stones["reported"]["dynamics_tol"] = -1.0
    path = save_plan(stones, tmp_path / "bad_tol.json")
    assert main(["check", str(path)]) == 1
    assert "bad_tol.json: ERROR reported.dynamics_tol must be a positive number" in capsys.readouterr().out


def test_old_entry_point_still_checks(tmp_path):
    import subprocess
    import sys

    run = subprocess.run(
        [sys.executable, "-m", "contactplan.plan", "check", str(MANIP_FILE)],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert "OK (bounds: force_tol = 0.005 N (default)" in run.stdout
    from contactplan import plan as old

    assert old.check_manipulation_plan is check_manipulation_plan and old.main is main


# ---------------------------------------------------------------------------------------------------------
# The writers
# ---------------------------------------------------------------------------------------------------------


def _manipulation_writer_args(plan: dict) -> dict:
    """The plain values of a manipulation plan, as its writer takes them."""
    task, obj, traj = plan["task"], plan["object"], plan["trajectory"]
    contacts = plan["contacts"]
    n_steps, n_fingers = len(contacts), len(contacts[0])
    surfaces = np.full((n_steps, n_fingers), -1)
    points, forces = np.zeros((n_steps, n_fingers, 3)), np.zeros((n_steps, n_fingers, 3))
    for t, step in enumerate(contacts):
        for i, c in enumerate(step):
            if c["surface"] is not None:
                surfaces[t, i], points[t, i], forces[t, i] = c["surface"], c["point"], c["force"]
    corners = [e["point"] for e in plan["environment_contacts"][0]]
    assert all([e["point"] for e in step] == corners for step in plan["environment_contacts"])
    return dict(
        primitives=task["primitives"],
        seed=task["seed"],
        dt=task["dt"],
        contact_duration=task["contact_duration"],
        key_poses=task["key_poses"],
        **{k: obj[k] for k in ("size", "mass", "inertia", "mu", "mu_env", "gravity")},
        surfaces=plan["surfaces"],
        **traj,
        finger_surfaces=surfaces,
        finger_points=points,
        finger_forces=forces,
        env_points=corners,
        env_forces=[[e["force"] for e in step] for step in plan["environment_contacts"]],
        env_active=np.ones((n_steps, len(corners)), dtype=bool),
        env_slide=[[e["mode"] == "slide" for e in step] for step in plan["environment_contacts"]],
        feasible=plan["reported"]["feasible"],
        force_residual=np.zeros(n_steps),
        torque_residual=np.zeros(n_steps),
        solve_time_s=plan["reported"]["solve_time_s"],
        planner=plan["reported"]["planner"],
    )


def test_manipulation_writer_reproduces_the_example(manip, tmp_path):
    from contactplan.plans import manipulation_plan

    plan = manipulation_plan(**_manipulation_writer_args(manip), force_tol=1000.0, torque_tol=1000.0)
    for key in manip:
        if key != "reported":
            assert plan[key] == manip[key], key
    assert plan["reported"] == {
        **manip["reported"],
        "force_error_max": 0.0,
        "torque_error_max": 0.0,
        "force_tol": 1000.0,
        "torque_tol": 1000.0,
    }
    assert load_plan(save_plan(plan, tmp_path / "p.json")) == plan
    with pytest.raises(ValueError, match="force_tol must be a positive number"):
        manipulation_plan(**_manipulation_writer_args(manip), force_tol=0.0)
    args = _manipulation_writer_args(manip)
    args["finger_points"] = np.zeros((3, 2, 3))
    with pytest.raises(ValueError, match="finger_points must have shape 10x2x3"):
        manipulation_plan(**args)


def test_stepping_stones_writer_reproduces_the_example_and_lays_out_the_last_knot(stones):
    from contactplan.plans import stepping_stones_plan

    common = dict(
        terrain=stones["terrain"],
        start=stones["start"],
        goal=stones["goal"],
        jumps=stones["jumps"],
        robot_name=stones["robot"]["name"],
        robot_mass=stones["robot"]["mass"],
        gait=stones["gait"],
        reported=stones["reported"],
        execution=stones["execution"],
    )
    cen = stones["centroidal"]
    assert stepping_stones_plan(**common, centroidal=cen) == stones
    # transitions (K - 1) instead of knots: the writer adds the last knot, same contact and feet, no force
    per_transition = {k: v[:-1] if k in ("contact", "feet", "forces") else v for k, v in cen.items()}
    del per_transition["time"]  # knot_dt apart from 0
    plan = stepping_stones_plan(**common, centroidal=per_transition, dynamics_tol=1e-3)
    out = plan["centroidal"]
    assert out["contact"][-1] == cen["contact"][-2] and out["feet"][-1] == cen["feet"][-2]
    assert np.all(np.asarray(out["forces"][-1]) == 0.0)
    assert np.allclose(out["time"], cen["time"], atol=1e-12)
    assert plan["reported"]["dynamics_tol"] == 1e-3
    with pytest.raises(ValueError, match="gait.mu"):
        stepping_stones_plan(**{**common, "gait": {k: v for k, v in stones["gait"].items() if k != "mu"}})
    with pytest.raises(ValueError, match=r"jumps\[1\] must be 4 stone ids"):
        stepping_stones_plan(**{**common, "jumps": [stones["start"], [1, 2, 3]]})
