"""A private roscore per test (own port, own log dir) and helpers to launch and drive nodes."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from hrc_tool.experiment.harness import STOP_WAIT_S, LiveSession, stop_process

__all__ = ["STOP_WAIT_S", "RosEnv", "stop_process"]

HERE = Path(__file__).resolve().parent


@dataclass
class RosEnv:
    """The test's private master (hrc_tool.experiment.harness.LiveSession) and its environment; every
    process in ``procs`` (the master included) is stopped when the test ends, the latest first."""

    session: LiveSession
    tmp: Path

    @property
    def env(self) -> dict[str, str]:
        return self.session.env

    @property
    def procs(self) -> list[subprocess.Popen]:
        return self.session.procs

    def launch(self, *args: str) -> subprocess.Popen:
        return self.session.popen(["roslaunch", *args], self.tmp / f"roslaunch_{len(self.procs) - 1}.log")

    def drive(self, scenario: str, timeout_s: float = 120.0, script: str = "drivers.py", **kwargs) -> dict:
        """Run tests/integration/SCRIPT SCENARIO as its own ROS node; returns its JSON."""
        out = self.tmp / f"{scenario}.json"
        cmd = [sys.executable, str(HERE / script), scenario, str(out), json.dumps(kwargs)]
        done = subprocess.run(cmd, env=self.env, capture_output=True, text=True, timeout=timeout_s)
        if done.returncode != 0:
            raise AssertionError(f"driver {scenario} failed:\n{done.stdout}\n{done.stderr}")
        return json.loads(out.read_text())


@pytest.fixture
def ros(tmp_path: Path):
    """A private roscore per test: a free port on 127.0.0.1 (retried if taken before roscore binds it),
    ROS_HOME and ROS_LOG_DIR under the test's tmp_path."""
    if shutil.which("roscore") is None or shutil.which("roslaunch") is None:
        pytest.skip("ROS 1 is not installed: run scripts/setup.sh")
    session = LiveSession(tmp_path / "home", master="roscore", log_dir=tmp_path / "log", master_timeout_s=20.0)
    session.start_master()
    try:
        yield RosEnv(session, tmp_path)
    finally:
        session.stop()
