"""Heal rospy's lost subscriptions: a subscriber whose topic has a publisher at the master but no connection.

rospy's registration thread keeps only the newest publisher list per topic. When a node subscribes just as the
publisher registers, the master's ``publisherUpdate`` (with the publisher) can be queued before the node's own
``registerSubscriber`` reply (without it); the reply, taken as the newer list, wins, and the subscriber never
connects: e.g. robot_goal would never get ``/human/goal_belief`` and would hold Algorithm I for the whole session.
It happens on a loaded machine and to a node restarted by respawn on a real station.

The watch (a wall-time daemon thread, so a held sim clock does not stop it) asks the master every ``period_s``
which of this node's subscribed topics have publishers, and this node's own slave API (``getBusInfo``) which of
them it is connected to. A topic unconnected at CHECKS checks in a row gets the publishers' URIs re-sent to the
node's own ``publisherUpdate`` (the call the master makes), with one warning per outage. Only the public master
(rosgraph.Master) and slave XML-RPC APIs are used. The decision is ``stalled_topics``, a pure function.
"""

from __future__ import annotations

import threading
import time
import xmlrpc.client
from collections.abc import Iterable, Sequence
from typing import Any

import rosgraph
import rospy

PERIOD_S = 1.0       # wall s between checks
CHECKS = 2           # a topic must be unconnected at this many checks in a row


def stalled_topics(own_name: str, publishers: Iterable[Sequence[Any]], subscribers: Iterable[Sequence[Any]],
                   connected: set[str], misses: dict[str, int], checks: int = CHECKS) -> dict[str, list[str]]:
    """Topics to heal now, with their publisher node names; updates ``misses`` (topic -> checks in a row).

    ``publishers`` / ``subscribers``: the master's getSystemState lists, [topic, [node, ...]]. ``connected``: the
    topics this node has an inbound connection on. A topic counts when this node subscribes to it, another node
    publishes it and no connection exists; it is due at ``checks`` misses in a row, then counts again from zero."""
    pubs = {topic: [n for n in nodes if n != own_name] for topic, nodes in publishers}
    mine = sorted(topic for topic, nodes in subscribers if own_name in nodes)
    due: dict[str, list[str]] = {}
    counts: dict[str, int] = {}
    for topic in mine:
        if pubs.get(topic) and topic not in connected:
            counts[topic] = misses.get(topic, 0) + 1
            if counts[topic] >= checks:
                due[topic] = pubs[topic]
                counts[topic] = 0
    misses.clear()          # connected, unpublished and no longer subscribed topics start again from zero
    misses.update(counts)
    return due


def inbound_topics(bus_info: Iterable[Sequence[Any]]) -> set[str]:
    """Topics with an inbound, connected link in a slave's getBusInfo list
    ([connectionId, destination, direction, transport, topic, connected, ...])."""
    out = set()
    for row in bus_info:
        if len(row) >= 5 and row[2] == "i" and (len(row) < 6 or bool(row[5])):
            out.add(str(row[4]))
    return out


class ConnectionWatch:
    def __init__(self, period_s: float = PERIOD_S) -> None:
        self.period_s = period_s
        self.misses: dict[str, int] = {}
        self._warned: set[str] = set()

    def start(self) -> None:
        threading.Thread(target=self._run, name="connection_watch", daemon=True).start()

    def _run(self) -> None:
        name = rospy.get_name()
        master = rosgraph.Master(name)   # the master this node uses (ROS_MASTER_URI or a __master remap)
        own = xmlrpc.client.ServerProxy(rospy.get_node_uri())   # this node's slave API
        failures = 0
        while not rospy.core.is_shutdown_requested():
            time.sleep(self.period_s)
            try:
                self.check(master, own, name)
                failures = 0
            except (OSError, xmlrpc.client.Error, rosgraph.MasterException) as exc:   # master away: next check
                failures += 1
                if failures == 30:
                    rospy.logwarn(f"{name}: connection watch: no answer for {failures} checks: {exc}")

    def check(self, master: Any, own: Any, name: str) -> None:
        """One check; ``master`` is a rosgraph.Master, ``own`` an XML-RPC proxy of this node, ``name`` its name."""
        publishers, subscribers, _ = master.getSystemState()
        code, _, bus = own.getBusInfo(name)
        if code != 1:
            return
        connected = inbound_topics(bus)
        for topic in list(self._warned):
            if topic in connected:
                self._warned.discard(topic)
                rospy.loginfo(f"{name}: {topic}: connected again")
        for topic, nodes in stalled_topics(name, publishers, subscribers, connected, self.misses).items():
            uris = []
            for node in nodes:
                try:
                    uris.append(master.lookupNode(node))
                except rosgraph.MasterError:   # gone since the state was read
                    continue
            if not uris:
                continue
            if topic not in self._warned:
                rospy.logwarn(f"{name}: subscribed to {topic}, published by {', '.join(nodes)}, but not connected for "
                              f"{CHECKS * self.period_s:.0f} s: asking for the connection again (rospy registration race)")
                self._warned.add(topic)
            own.publisherUpdate("/master", topic, uris)


def start(period_s: float = PERIOD_S) -> ConnectionWatch:
    """Start the watch for this (initialised) rospy node."""
    watch = ConnectionWatch(period_s)
    watch.start()
    return watch
