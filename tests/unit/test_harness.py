"""The live-session harness's ROS-free parts: ports, launch args, wall budgets, the session environment,
and the process-group stop (on plain child processes, no ROS)."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hrc_tool.experiment.harness import (
    LiveSession,
    WallBudget,
    free_port,
    launch_arg,
    launch_args,
    master_answers,
    port_of,
    read_summary,
    run_launch,
    session_env,
    stop_process,
    stop_processes,
)


def test_free_port_is_bindable_on_loopback() -> None:
    port = free_port()
    assert 1024 <= port <= 65535
    with socket.socket() as s:
        s.bind(("127.0.0.1", port))   # raises if it were taken


def test_port_of_a_master_uri() -> None:
    assert port_of("http://127.0.0.1:11311") == 11311
    assert port_of("http://localhost:4711/") == 4711


def test_launch_args_are_formatted_as_roslaunch_reads_them() -> None:
    assert launch_arg("ssm", True) == "ssm:=true"
    assert launch_arg("record", False) == "record:=false"
    assert launch_arg("timeout", 160.0) == "timeout:=160.0"
    assert launch_arg("seed", 3) == "seed:=3"
    assert launch_arg("bag", Path("/tmp/a.bag")) == "bag:=/tmp/a.bag"
    assert launch_args({"seed": 2, "camera": False}, ["scene_name:=row6"]) == ["seed:=2", "camera:=false", "scene_name:=row6"]
    for bad in ("", "a:=b", "two words"):
        with pytest.raises(ValueError):
            launch_arg(bad, 1)


def test_wall_budget_arithmetic() -> None:
    study = WallBudget(slowdown=3.0, startup_s=90.0)
    assert study.seconds(100.0, 1.0) == pytest.approx(390.0)        # 100 * 3 / 1 + 90
    assert study.seconds(100.0, 0.0) == pytest.approx(390.0)        # as fast as possible counts as 1
    assert study.seconds(100.0, 2.0) == pytest.approx(390.0)        # faster than real time: no less than real time
    assert study.seconds(100.0, 0.5) == pytest.approx(690.0)        # 100 * 3 / 0.5 + 90
    campaign = WallBudget(slowdown=1.5, startup_s=90.0, min_rtf=0.25, fast_rtf=0.25)
    assert campaign.seconds(160.0, 1.5) == pytest.approx(330.0)     # 160 * 1.5 + 90
    assert campaign.seconds(160.0, 0.1) == pytest.approx(1050.0)    # 160 * 1.5 / 0.25 + 90
    assert campaign.seconds(160.0, 0.0) == pytest.approx(1050.0)


def test_session_env_is_loopback_with_its_own_home(tmp_path: Path) -> None:
    base = {"ROS_MASTER_URI": "http://robot:11311", "ROS_HOSTNAME": "robot", "ROS_LOG_DIR": "/var/log/ros", "PATH": "/bin"}
    env = session_env(4711, tmp_path / "home", base=base)
    assert env["ROS_MASTER_URI"] == "http://127.0.0.1:4711" and env["ROS_IP"] == "127.0.0.1"
    assert env["ROS_HOME"] == str(tmp_path / "home") and env["PATH"] == "/bin"
    assert "ROS_HOSTNAME" not in env and "ROS_LOG_DIR" not in env
    assert session_env(4711, tmp_path, tmp_path / "log", base=base)["ROS_LOG_DIR"] == str(tmp_path / "log")
    assert base["ROS_MASTER_URI"] == "http://robot:11311"   # the base is not changed


def test_read_summary(tmp_path: Path) -> None:
    assert read_summary(tmp_path / "none.json") is None
    (tmp_path / "s.json").write_text('{"complete": true, "total_s": 81.5}')
    assert read_summary(tmp_path / "s.json") == {"complete": True, "total_s": 81.5}


def test_no_master_answers_on_a_closed_port() -> None:
    assert not master_answers(f"http://127.0.0.1:{free_port()}")


CHILD = "import signal, subprocess, sys, time\n" \
        "signal.signal(signal.SIGINT, signal.SIG_IGN)\n" \
        "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'])\n" \
        "time.sleep(60)\n"


def test_a_session_stops_its_processes_and_their_group(tmp_path: Path) -> None:
    """A child that ignores SIGINT is killed after the wait; its own child (same group) goes with it."""
    session = LiveSession(tmp_path / "home", master="launch", stop_wait_s=0.5)
    session.start_master()
    proc = session.popen([sys.executable, "-c", CHILD], tmp_path / "child.log")
    time.sleep(0.5)
    t0 = time.monotonic()
    session.stop()
    assert proc.poll() == -signal.SIGKILL and time.monotonic() - t0 < 5.0
    deadline = time.monotonic() + 5.0   # the grandchild, killed with the group, is reaped by init
    while (left := subprocess.run(["pgrep", "-g", str(proc.pid)], capture_output=True, text=True).stdout.strip()) \
            and time.monotonic() < deadline:
        time.sleep(0.1)
    assert left == ""
    assert session.procs == []


def test_stop_process_sigint_ends_a_cooperative_child() -> None:
    # The child says when its handler is in place (a fixed sleep was not enough on a loaded machine: the signal came
    # before the interpreter had started, or while SIGINT was still ignored as the worker that spawned it had it).
    child = ("import signal, sys, time\nsignal.signal(signal.SIGINT, signal.default_int_handler)\ntry:\n"
             "    print('ready', flush=True)\n    time.sleep(60)\nexcept KeyboardInterrupt:\n    pass\n")
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    stop_process(proc, wait_s=5.0)
    assert proc.returncode == 0


def test_wait_stops_a_process_over_its_budget(tmp_path: Path) -> None:
    session = LiveSession(tmp_path, master="launch", stop_wait_s=0.2)
    session.start_master()
    quick = session.popen([sys.executable, "-c", "pass"], subprocess.DEVNULL)
    slow = session.popen([sys.executable, "-c", "import time; time.sleep(60)"], subprocess.DEVNULL)
    assert session.wait(quick, 10.0)
    assert not session.wait(slow, 0.2) and slow.poll() is not None
    session.stop()


def test_ros_home_named_by_the_port_and_a_fixed_port(tmp_path: Path) -> None:
    session = LiveSession(tmp_path / "ros_{port}", master="launch")
    session.start_master()
    assert session.ros_home == tmp_path / f"ros_{session.port}" and session.ros_home.is_dir()
    assert session.env["ROS_HOME"] == str(session.ros_home) and session.uri == f"http://127.0.0.1:{session.port}"
    port = free_port()
    fixed = LiveSession(tmp_path / "home", master="launch", port=port)
    fixed.start_master()
    assert fixed.port == port


def test_an_existing_master_is_used_as_it_is(tmp_path: Path) -> None:
    base = {"ROS_MASTER_URI": "http://127.0.0.1:4711", "ROS_HOME": "/elsewhere"}
    with LiveSession(tmp_path / "unused", master="existing", base_env=base) as session:
        assert session.port == 4711 and session.env == base
    assert not (tmp_path / "unused").exists()


FAKE_ROSLAUNCH = """#!{python}
import json, os, signal, sys, time
args = sys.argv[1:]
with open(os.environ["FAKE_LOG"], "w") as f:
    json.dump({{"args": args, "uri": os.environ["ROS_MASTER_URI"], "home": os.environ["ROS_HOME"]}}, f)
summary = [a.split(":=", 1)[1] for a in args if a.startswith("summary_file:=")]
if "hang:=true" in args:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    time.sleep(60)
if summary:
    with open(summary[0], "w") as f:
        json.dump({{"complete": True, "total_s": 12.5}}, f)
print("launched")
"""


def _fake_roslaunch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    exe = bin_dir / "roslaunch"
    exe.write_text(FAKE_ROSLAUNCH.format(python=sys.executable))
    exe.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    monkeypatch.setenv("FAKE_LOG", str(tmp_path / "fake.json"))
    return tmp_path / "fake.json"


def test_run_launch_passes_the_args_port_and_summary_and_reads_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seen = _fake_roslaunch(tmp_path, monkeypatch)
    run = run_launch("station.launch", ["seed:=3", "timeout:=20"], tmp_path / "work", budget_s=30.0)
    got = json.loads(seen.read_text())
    assert got["args"] == ["-p", str(run.port), "hrc_tool", "station.launch", "seed:=3", "timeout:=20",
                           f"summary_file:={tmp_path / 'work' / f'summary_{run.port}.json'}"]
    assert got["uri"] == f"http://127.0.0.1:{run.port}" and got["home"] == str(tmp_path / "work" / f"ros_{run.port}")
    assert run.ended and run.returncode == 0 and run.summary == {"complete": True, "total_s": 12.5}
    assert run.log.read_text().strip() == "launched"


def test_run_launch_stops_a_launch_over_its_budget(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _fake_roslaunch(tmp_path, monkeypatch)
    t0 = time.monotonic()
    run = run_launch("station.launch", ["hang:=true"], tmp_path / "work", budget_s=1.0, stop_wait_s=0.5)
    assert not run.ended and run.summary is None and run.returncode == -signal.SIGKILL
    assert time.monotonic() - t0 < 10.0


SLOW_TO_STOP = ("import signal, sys, time\n"
                "signal.signal(signal.SIGINT, lambda *_: (time.sleep({delay}), sys.exit(3)))\n"
                "print('ready', flush=True)\n"
                "time.sleep(60)\n")


def _slow_child(delay_s: float) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-c", SLOW_TO_STOP.format(delay=delay_s)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    return proc


def test_stop_processes_signals_every_process_first_and_waits_for_them_together() -> None:
    # Two children that each take 1.5 s to act on SIGINT: stopped together in ~1.5 s, one after the other in 3 s.
    procs = [_slow_child(1.5), _slow_child(1.5)]
    start = time.monotonic()
    stop_processes([(p, 10.0) for p in procs])
    took = time.monotonic() - start
    assert [p.returncode for p in procs] == [3, 3], "each ended by its own SIGINT handler, not killed"
    assert took < 2.9, took


def test_stop_processes_kills_a_process_past_its_own_wait() -> None:
    # A child that would need 30 s after SIGINT is SIGKILLed at its 0.5 s wait; a cooperative one beside it is not.
    stubborn, quick = _slow_child(30.0), _slow_child(0.0)
    start = time.monotonic()
    stop_processes([(stubborn, 0.5), (quick, 10.0)])
    assert stubborn.returncode == -signal.SIGKILL
    assert quick.returncode == 3
    assert time.monotonic() - start < 10.0


LAUNCHER = ("import signal, subprocess, sys\n"
            "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"   # like roslaunch, it ends when its child has ended
            "child = subprocess.Popen([sys.executable, '-c', {child!r}], start_new_session=True)\n"
            "print('ready', flush=True)\n"
            "sys.exit(child.wait())\n")
NODE = ("import signal, sys, time\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"   # not the launcher's inherited SIG_IGN
        "try:\n"
        "    time.sleep(60)\n"
        "except KeyboardInterrupt:\n"
        "    open({marker!r}, 'w').write('sigint')\n"
        "    sys.exit(0)\n")


def test_stop_processes_also_signals_the_process_groups_of_a_launchers_children(tmp_path: Path) -> None:
    # A launcher whose child runs in a session of its own (as roslaunch's nodes do): the child gets SIGINT
    # directly, ends, and the launcher with it — well before the 20 s wait, and without a SIGKILL.
    marker = tmp_path / "node_got_sigint"
    launcher = subprocess.Popen([sys.executable, "-c", LAUNCHER.format(child=NODE.format(marker=str(marker)))],
                                stdout=subprocess.PIPE, text=True, start_new_session=True)
    assert launcher.stdout is not None and launcher.stdout.readline().strip() == "ready"
    time.sleep(0.5)   # the node's interpreter is up and sleeping
    start = time.monotonic()
    stop_processes([(launcher, 20.0)])
    assert marker.read_text() == "sigint"
    assert launcher.returncode == 0
    assert time.monotonic() - start < 10.0
