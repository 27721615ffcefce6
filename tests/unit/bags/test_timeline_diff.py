"""The end-of-bag cut of bag_replay's timeline comparison (hand-made timelines)."""

from __future__ import annotations

from hrc_tool.experiment.bag_replay import _timeline_diff


def test_a_change_split_by_the_cut_is_not_a_different_sequence() -> None:
    # The row6 reference bag: stop True at 114.61 s recorded, 114.59 s recomputed, the cut at 114.60 s. The pair
    # is 20 ms apart (within the 35 ms event tolerance); only the cut separates it.
    rec = [(0.0, True), (1.06, False), (114.61, True)]
    new = [(0.0, True), (1.04, False), (114.59, True)]
    same, shift, bad, na, nb = _timeline_diff(rec, new, 0.0, until=114.60, slack=0.035)
    assert same and bad is None and (na, nb) == (2, 2)
    assert abs(shift - 0.02) < 1e-9
    # Both sides in: compared, within the tolerance.
    same, shift, _, na, nb = _timeline_diff(rec, new, 0.0, until=115.0, slack=0.035)
    assert same and (na, nb) == (3, 3) and abs(shift - 0.02) < 1e-9


def test_an_extra_recomputed_change_before_the_slack_is_still_a_difference() -> None:
    rec = [(0.0, True), (1.06, False)]
    new = [(0.0, True), (1.04, False), (50.0, True)]   # a stop the live tool never made, far from the cut
    same, _, bad, na, nb = _timeline_diff(rec, new, 0.0, until=114.60, slack=0.035)
    assert not same and bad == 50.0 and (na, nb) == (2, 3)
    # ... and so is one the recording has and the replay has not, even close to the cut.
    same, _, bad, _, _ = _timeline_diff([*rec, (114.58, True)], rec, 0.0, until=114.60, slack=0.035)
    assert not same and bad == 114.58
