"""The ROS graph across hosts: Linux network namespaces as the lab's computers (hrc_tool.experiment.netns.Lab),
each with its own 198.18.0.x address, ROS_MASTER_URI on the master's host and ROS_IP its own.

* a station session split as the paper's was: the tracker (the simulated participant) and perception on one
  host, the master, the simulator, the camera, the tool, the safety layer and the session monitor on the other;
  it completes with zero violations;
* a wrong ROS_IP: the node that has it says so at start-up, and the subscriber that cannot reach it names the
  publisher, instead of a topic that silently never connects;
* the hub's link: delayed as asked, cut and mended, a cable pulled.

(The safety layer when a host fails: test_multihost_failsafe.py.)

Skipped where namespaces cannot be made (not root, no CAP_NET_ADMIN, no ``ip``). Everything is torn down at the end.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from multihost_hosts import start_tracker_participant

from hrc_tool.experiment.harness import LiveSession, free_port
from hrc_tool.experiment.netns import Impairment, Lab, unavailable

HERE = Path(__file__).resolve().parent
SCENES = HERE.parents[1] / "catkin_ws/src/hrc_tool/config/scenes"
HOSTS = {"tracker": "198.18.0.1", "robot": "198.18.0.2"}

REASON = unavailable()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"no network namespaces here: {REASON}")


def _prefix() -> str:
    return f"hrc{os.getpid() % 100000}"   # namespaces of concurrent test workers never meet


def _log_with(path: Path, text: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while True:
        log = path.read_text(errors="replace") if path.exists() else ""
        if text in log or time.monotonic() > deadline:
            return log
        time.sleep(0.5)


def _start_master(lab: Lab, session: LiveSession, tmp: Path, host: str = "robot") -> int:
    port = free_port()
    env = lab.ros_env(host, host, port, session.env)
    env["ROS_HOME"] = str(tmp / "home_master")
    session.popen(lab.exec_cmd(host, ["roscore", "-p", str(port)]), tmp / "roscore.log", env=env)
    uri = f"http://{HOSTS[host]}:{port}"
    # The master is asked from inside its host (this process is outside every namespace).
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        probe = subprocess.run(lab.exec_cmd(host, [sys.executable, "-c", f"import sys; from hrc_tool.experiment.harness "
                                                   f"import master_answers; sys.exit(0 if master_answers({uri!r}, '/run_id') else 1)"]),
                               env=env, capture_output=True)
        if probe.returncode == 0:
            return port
        time.sleep(0.5)
    raise AssertionError(f"roscore on {host} did not come up: {(tmp / 'roscore.log').read_text()[-2000:]}")


@pytest.fixture
def lab_session(tmp_path: Path):
    session = LiveSession(tmp_path / "home", master="existing", base_env={**os.environ, "ROS_MASTER_URI": "http://127.0.0.1:1"})
    session.start_master()   # "existing": only the environment; the master runs inside a host
    with Lab(HOSTS, prefix=_prefix()) as lab:
        try:
            yield lab, session
        finally:
            session.stop()


def _driver(lab: Lab, session: LiveSession, tmp: Path, host: str, role: str, port: int, duration_s: float,
            ros_ip: str | None = None) -> subprocess.Popen:
    env = lab.ros_env(host, "robot", port, session.env, ros_ip=ros_ip)
    env["ROS_HOME"] = str(tmp / f"home_{role}")
    return session.popen(lab.exec_cmd(host, [sys.executable, str(HERE / "multihost_driver.py"), role, str(duration_s),
                                             str(tmp / f"{role}.json")]), tmp / f"{role}.log", env=env)


@pytest.mark.timeout(150)
def test_a_wrong_ros_ip_is_named_by_the_node_that_has_it_and_by_the_subscriber_that_cannot_reach_it(lab_session,
                                                                                                    tmp_path: Path) -> None:
    lab, session = lab_session
    port = _start_master(lab, session, tmp_path)

    # The tracker host advertises an address that is not its own: the master hands it to the listener.
    talker = _driver(lab, session, tmp_path, "tracker", "talker", port, 12.0, ros_ip="198.18.0.9")
    listener = _driver(lab, session, tmp_path, "robot", "listener", port, 10.0)
    assert session.wait(listener, 60.0) and session.wait(talker, 60.0)
    talker_log = (tmp_path / "talker.log").read_text()
    listener_log = (tmp_path / "listener.log").read_text()
    assert "ROS_IP / ROS_HOSTNAME: '198.18.0.9' (198.18.0.9) is not an address of this host" in talker_log, talker_log
    assert "cannot reach /talker at http://198.18.0.9:" in listener_log, listener_log
    assert "the publisher of /multihost/chatter" in listener_log
    assert json.loads((tmp_path / "listener.json").read_text())["received"] == 0

    # Loopback on a host whose master is elsewhere: named at start-up too.
    talker = _driver(lab, session, tmp_path, "tracker", "talker", port, 6.0, ros_ip="127.0.0.1")
    assert session.wait(talker, 60.0)
    assert "'127.0.0.1' is loopback but the master is at 198.18.0.2" in (tmp_path / "talker.log").read_text()

    # Its own address: no error, the messages arrive.
    talker = _driver(lab, session, tmp_path, "tracker", "talker", port, 12.0)
    listener = _driver(lab, session, tmp_path, "robot", "listener", port, 8.0)
    assert session.wait(listener, 60.0) and session.wait(talker, 60.0)
    assert json.loads((tmp_path / "listener.json").read_text())["received"] > 10
    assert "ROS_IP / ROS_HOSTNAME" not in (tmp_path / "talker.log").read_text()
    assert "cannot reach" not in (tmp_path / "listener.log").read_text()


@pytest.mark.xdist_group("station_sessions")   # a whole station session: one at a time with the others
@pytest.mark.timeout(720)
def test_a_station_session_split_over_a_tracker_host_and_a_robot_host_completes_without_violations(lab_session,
                                                                                                  tmp_path: Path) -> None:
    lab, session = lab_session
    port = _start_master(lab, session, tmp_path)
    summary = tmp_path / "summary.json"
    scene = SCENES / "table1.yaml"

    robot_env = lab.ros_env("robot", "robot", port, session.env)
    robot_env["ROS_HOME"] = str(tmp_path / "home_robot")
    # The robot host: simulator, camera, tool, safety layer, session monitor; no tracker and no perception here.
    session.popen(lab.exec_cmd("robot", ["roslaunch", "hrc_tool", "station.launch", f"scene:={scene}",
                                         "workpieces_source:=none", "human:=none", "ssm:=true", "wait_for_tool:=true",
                                         "real_time_factor:=1.5", "camera_rate:=2", "camera_width:=1280",
                                         "camera_height:=720", f"summary_file:={summary}"]),
                  tmp_path / "robot_host.log", env=robot_env)
    # The tracker host's nodes start once station.launch has set /use_sim_time (they read it at init).
    tracker_env = start_tracker_participant(lab, session, port, tmp_path, scene)
    session.popen(lab.exec_cmd("tracker", ["roslaunch", "hrc_tool", "perception.launch", f"scene:={scene}"]),
                  tmp_path / "tracker_perception.log", env=tracker_env)

    # ~106 s of sim time at 1.5x real time; a loaded machine runs it up to ~4x slower than asked.
    log = _log_with(tmp_path / "robot_host.log", "session complete", 600.0)
    assert "session complete" in log, log[-3000:]
    deadline = time.monotonic() + 30.0
    while not summary.exists() and time.monotonic() < deadline:
        time.sleep(0.5)
    doc = json.loads(summary.read_text())
    assert doc["complete"] is True
    assert doc["precedence_violations"] == 0 and doc["simultaneous_work"] == 0
    names = [w["name"] for w in doc["workpieces"]]
    for name in names:
        assert log.count(f"robot finished 'take WP photo' on {name}\n") == 1, name
    # The hand, the skeleton and the WP poses all crossed the link: the tool saw the participant through it.
    assert "cannot reach" not in log and "is not an address of this host" not in log


def test_the_hub_delays_every_frame_and_a_pulled_link_drops_them(tmp_path: Path) -> None:
    """The impaired link (the hub in place of the bridge): a TCP round trip takes at least twice the delay, a cut
    in the hub stops it with the hosts' links up and mending it lets it through again, and a pulled cable stops it."""
    probe = tmp_path / "echo.py"
    probe.write_text(
        "import socket, sys, time\n"
        "if sys.argv[1] == 'serve':\n"
        "    s = socket.create_server(('0.0.0.0', 9999)); c, _ = s.accept()\n"
        "    while (d := c.recv(100)):\n"
        "        c.sendall(d)\n"
        "else:\n"
        "    c = socket.create_connection((sys.argv[2], 9999), timeout=5)\n"
        "    c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)\n"
        "    rtts = []\n"
        "    for _ in range(10):\n"
        "        t = time.monotonic(); c.sendall(b'x'); c.recv(1); rtts.append(time.monotonic() - t)\n"
        "    print(min(rtts))\n")
    with Lab(HOSTS, prefix=_prefix() + "h", impairment=Impairment(delay_s=0.02), hub_log=str(tmp_path / "hub.log")) as lab:
        server = subprocess.Popen(lab.exec_cmd("robot", [sys.executable, str(probe), "serve"]))
        try:
            rtt = None
            for _ in range(20):   # the server may take a moment to listen on a loaded machine
                done = subprocess.run(lab.exec_cmd("tracker", [sys.executable, str(probe), "client", HOSTS["robot"]]),
                                      capture_output=True, text=True, timeout=60)
                if done.returncode == 0:
                    rtt = float(done.stdout)
                    break
                time.sleep(0.5)
            assert rtt is not None, done.stderr
            assert 0.04 <= rtt < 0.5, rtt   # 20 ms each way
            # A cut in the hub (the hosts' links stay up): nothing crosses; mended: the echo works again.
            lab.set_cut(True)
            done = subprocess.run(lab.exec_cmd("tracker", [sys.executable, str(probe), "client", HOSTS["robot"]]),
                                  capture_output=True, text=True, timeout=60)
            assert done.returncode != 0 and "timed out" in done.stderr, done.stderr
            carrier = subprocess.run(lab.exec_cmd("tracker", ["ip", "-o", "link", "show", "eth0"]), capture_output=True, text=True)
            assert "NO-CARRIER" not in carrier.stdout and "LOWER_UP" in carrier.stdout, carrier.stdout
            lab.set_cut(False)
            server.kill()
            server.wait()
            server = subprocess.Popen(lab.exec_cmd("robot", [sys.executable, str(probe), "serve"]))
            for _ in range(20):
                done = subprocess.run(lab.exec_cmd("tracker", [sys.executable, str(probe), "client", HOSTS["robot"]]),
                                      capture_output=True, text=True, timeout=60)
                if done.returncode == 0:
                    break
                time.sleep(0.5)
            assert done.returncode == 0, done.stderr
            lab.set_link("robot", up=False)
            done = subprocess.run(lab.exec_cmd("tracker", [sys.executable, str(probe), "client", HOSTS["robot"]]),
                                  capture_output=True, text=True, timeout=60)
            assert done.returncode != 0
        finally:
            server.kill()
            server.wait()
    assert not any(lab.ns(h) in subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
                   for h in HOSTS), "the namespaces are gone after the lab"

