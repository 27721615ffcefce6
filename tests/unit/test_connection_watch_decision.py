"""The connection watch's decision (hrc_tool.ros.connection_watch), on hand-made master states."""

from __future__ import annotations

from hrc_tool.ros.connection_watch import inbound_topics, stalled_topics

ME = "/robot_goal"
PUBS = [["/human/goal_belief", ["/human_goal_prediction"]], ["/robot/possible_goals", [ME]],
        ["/clock", ["/robot_sim"]], ["/robot/goal_done", []]]
SUBS = [["/human/goal_belief", [ME, "/robot_stop"]], ["/clock", [ME]], ["/robot/goal_done", [ME]],
        ["/robot/possible_goals", ["/robot_twist"]]]


def test_a_subscribed_topic_with_a_publisher_and_no_connection_is_due_at_the_second_check_only() -> None:
    misses: dict[str, int] = {}
    assert stalled_topics(ME, PUBS, SUBS, {"/clock"}, misses) == {}
    assert misses == {"/human/goal_belief": 1}
    assert stalled_topics(ME, PUBS, SUBS, {"/clock"}, misses) == {"/human/goal_belief": ["/human_goal_prediction"]}
    assert misses == {"/human/goal_belief": 0}      # counts again from zero: re-sent every CHECKS checks
    assert stalled_topics(ME, PUBS, SUBS, {"/clock"}, misses) == {}


def test_a_connection_between_two_misses_resets_the_count_and_unpublished_or_own_topics_never_count() -> None:
    misses: dict[str, int] = {}
    stalled_topics(ME, PUBS, SUBS, set(), misses)
    assert misses == {"/human/goal_belief": 1, "/clock": 1}   # goal_done has no publisher, possible_goals is ours
    stalled_topics(ME, PUBS, SUBS, {"/human/goal_belief", "/clock"}, misses)
    assert misses == {}
    assert stalled_topics(ME, PUBS, SUBS, set(), misses, checks=1) == {"/human/goal_belief": ["/human_goal_prediction"],
                                                                        "/clock": ["/robot_sim"]}


def test_a_topic_no_longer_subscribed_is_forgotten() -> None:
    misses = {"/old/topic": 1}
    stalled_topics(ME, PUBS, SUBS, {"/clock", "/human/goal_belief"}, misses)
    assert misses == {}


def test_inbound_topics_reads_only_inbound_connected_rows_of_getbusinfo() -> None:
    bus = [[1, "/robot_sim", "i", "TCPROS", "/clock", True, "info"],
           [2, "/robot_twist", "o", "TCPROS", "/robot/possible_goals", True, "info"],
           [3, "/human_goal_prediction", "i", "TCPROS", "/human/goal_belief", False, "info"],
           [4, "/x", "i"]]
    assert inbound_topics(bus) == {"/clock"}
