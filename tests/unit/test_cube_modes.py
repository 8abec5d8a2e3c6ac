"""The 31 contact modes of two fingers on five surfaces and their transition rules (Appendix A)."""

from contactplan.problems.cube.modes import FREE, all_modes, successors, transition_allowed


def test_there_are_31_modes_and_no_shared_surface():
    modes = all_modes(2, 5)
    assert len(modes) == 31 == 1 + 2 * 5 + 2 * 10
    assert all(m[0] != m[1] or m[0] == FREE for m in modes)


def test_one_finger_changes_at_a_time():
    assert not transition_allowed((FREE, FREE), (0, 1), can_break=True)
    assert transition_allowed((FREE, FREE), (0, FREE), can_break=False)


def test_a_finger_in_contact_stays_or_breaks_only_without_acceleration():
    assert not transition_allowed((0, FREE), (2, FREE), can_break=True)  # no jump between faces
    assert transition_allowed((0, FREE), (FREE, FREE), can_break=True)
    assert not transition_allowed((0, FREE), (FREE, FREE), can_break=False)
    assert set(successors((0, 1), False)) == {(0, 1)}
    assert set(successors((0, FREE), False)) == {(0, FREE), (0, 1), (0, 2), (0, 3), (0, 4)}
