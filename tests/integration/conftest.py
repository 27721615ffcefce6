"""A private roscore per test (own port, own log dir) and helpers to launch and drive nodes."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class RosEnv:
    env: dict[str, str]
    tmp: Path
    procs: list[subprocess.Popen] = field(default_factory=list)

    def launch(self, *args: str) -> subprocess.Popen:
        log = open(self.tmp / f"roslaunch_{len(self.procs)}.log", "w")
        proc = subprocess.Popen(["roslaunch", *args], env=self.env, stdout=log, stderr=subprocess.STDOUT)
        self.procs.append(proc)
        return proc

    def drive(self, scenario: str, timeout_s: float = 120.0, script: str = "drivers.py", **kwargs) -> dict:
        """Run tests/integration/SCRIPT SCENARIO as its own ROS node; returns its JSON."""
        out = self.tmp / f"{scenario}.json"
        cmd = [sys.executable, str(HERE / script), scenario, str(out), json.dumps(kwargs)]
        done = subprocess.run(cmd, env=self.env, capture_output=True, text=True, timeout=timeout_s)
        if done.returncode != 0:
            raise AssertionError(f"driver {scenario} failed:\n{done.stdout}\n{done.stderr}")
        return json.loads(out.read_text())


# roslaunch gives a node 15 s after SIGINT, then SIGTERM and 2 s more, then SIGKILL (roslaunch/nodeprocess.py);
# its nodes run in their own sessions, so a roslaunch killed before that leaves a slow node orphaned (the likely
# origin of the idle robot_sim processes found alive after suite runs while this waited 15 s).
STOP_WAIT_S = 25.0


def stop_process(proc: subprocess.Popen) -> None:
    """SIGINT (a clean rospy/roslaunch shutdown), then kill after STOP_WAIT_S."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=STOP_WAIT_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _wait_for_master(env: dict[str, str], core: subprocess.Popen, timeout_s: float) -> bool:
    """True once the master on env's ROS_MASTER_URI answers; False if roscore exits or time runs out."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and core.poll() is None:
        if subprocess.run(["rosparam", "get", "/run_id"], env=env, capture_output=True).returncode == 0:
            return True
        time.sleep(0.2)
    return False


@pytest.fixture
def ros(tmp_path: Path):
    if shutil.which("roscore") is None or shutil.which("roslaunch") is None:
        pytest.skip("ROS 1 is not installed: run scripts/setup.sh")
    # A free port is only free until someone binds it: if roscore cannot take it (another test or
    # process got it between the probe and the bind), try again on a new one.
    for attempt in range(5):
        port = _free_port()
        env = dict(os.environ)
        env.update(
            ROS_MASTER_URI=f"http://127.0.0.1:{port}",
            ROS_IP="127.0.0.1",
            ROS_LOG_DIR=str(tmp_path / "log"),
            ROS_HOME=str(tmp_path / "home"),
        )
        env.pop("ROS_HOSTNAME", None)
        core_log_path = tmp_path / f"roscore_{attempt}.log"
        core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=open(core_log_path, "w"), stderr=subprocess.STDOUT)
        if _wait_for_master(env, core, 20.0):
            break
        stop_process(core)
    else:
        raise RuntimeError(f"roscore did not start after 5 ports; last log: {core_log_path.read_text()}")
    ros_env = RosEnv(env, tmp_path)
    try:
        yield ros_env
    finally:
        for proc in reversed(ros_env.procs):
            stop_process(proc)
        stop_process(core)
