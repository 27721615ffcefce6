"""Live sessions on a private ROS master: the one place that starts a master, roslaunch and helper nodes as
child processes, bounds them in wall time and stops them.

Every live run (the study's live trials, the fault campaign, the benchmarks, the recorders, the integration
tests' ``ros`` fixture) needs the same things: a free port on 127.0.0.1, a master on it (roslaunch's own,
``roscore`` or a bare ``rosmaster --core`` with ``rosout``), its own ROS_HOME so that logs of concurrent runs
do not mix, ``name:=value`` launch args, a wall-time budget derived from the session's sim-time length, a log
file per process, the session monitor's summary JSON, and a clean stop of each process group.

No rospy here: the children are processes, the master is asked over its XML-RPC API (``getPid``,
``getParam``: the ROS master API is plain XML-RPC), so this module sits in the experiment layer and the
study's live trials (hrc_tool.experiment.study_live) use it as the scripts and tests do.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import time
import xmlrpc.client
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Literal

HOST = "127.0.0.1"   # loopback only: the ROS 1 master and node APIs have no authentication
CALLER_ID = "/harness"

# roslaunch gives a node 15 s after SIGINT, then SIGTERM and 2 s more, then SIGKILL (roslaunch/nodeprocess.py);
# its nodes run in their own sessions, so a roslaunch killed before that leaves a slow node orphaned.
STOP_WAIT_S = 25.0

MasterKind = Literal["launch", "roscore", "rosmaster", "existing"]


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago (free only until someone binds it: see
    ``LiveSession.start_master``'s retries)."""
    with socket.socket() as s:
        s.bind((HOST, 0))
        port: int = s.getsockname()[1]
        return port


def master_uri(port: int) -> str:
    return f"http://{HOST}:{port}"


def port_of(uri: str) -> int:
    """The port of a master URI (``http://127.0.0.1:11311/`` -> 11311)."""
    return int(uri.rstrip("/").rsplit(":", 1)[1])


def launch_arg(name: str, value: object) -> str:
    """One roslaunch arg, ``name:=value``: booleans as ``true``/``false`` (roslaunch's spelling), paths and
    numbers as ``str`` gives them (a caller that wants ``%g`` passes the formatted string)."""
    if not name or ":=" in name or any(c.isspace() for c in name):
        raise ValueError(f"launch arg name {name!r}: one word, without ':='")
    text = ("true" if value else "false") if isinstance(value, bool) else str(value)
    return f"{name}:={text}"


def launch_args(args: Mapping[str, object] | None = None, extra: Iterable[str] = ()) -> list[str]:
    """``name:=value`` for each item of ``args`` (in order), then ``extra`` (already formatted) unchanged."""
    return [*(launch_arg(k, v) for k, v in (args or {}).items()), *extra]


@dataclass(frozen=True)
class WallBudget:
    """How long (wall s) a session of ``sim_s`` seconds of sim time may take before it is stopped:
    ``sim_s * slowdown / rtf + startup_s``, with the real-time factor ``rtf`` taken as at most 1 (a faster
    session may not be given less wall time than real time: a loaded machine does not deliver it), at least
    ``min_rtf``, and as ``fast_rtf`` when it is <= 0 (as fast as possible)."""

    slowdown: float = 3.0     # the machine may run the session this many times slower than asked
    startup_s: float = 90.0   # s wall, master, nodes and the tool's warm-up before sim time runs
    min_rtf: float = 0.0      # a slower setting counts as this (0: none)
    fast_rtf: float = 1.0     # what "as fast as possible" (rtf <= 0) counts as

    def seconds(self, sim_s: float, rtf: float = 1.0) -> float:
        r = self.fast_rtf if rtf <= 0 else min(rtf, 1.0)
        r = max(r, self.min_rtf)
        return sim_s * self.slowdown / r + self.startup_s


def session_env(port: int, ros_home: Path, log_dir: Path | None = None,
                base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of a session's processes: ``base`` (default os.environ) with the master on
    127.0.0.1:``port``, ROS_IP loopback (no ROS_HOSTNAME), ROS_HOME ``ros_home`` and ROS logs in ``log_dir``
    (default: ROS_HOME/log, i.e. no ROS_LOG_DIR)."""
    env = dict(os.environ if base is None else base)
    env.update(ROS_MASTER_URI=master_uri(port), ROS_IP=HOST, ROS_HOME=str(ros_home))
    env.pop("ROS_HOSTNAME", None)
    if log_dir is None:
        env.pop("ROS_LOG_DIR", None)
    else:
        env["ROS_LOG_DIR"] = str(log_dir)
    return env


def read_summary(path: Path) -> dict[str, Any] | None:
    """session_monitor's summary JSON, or None when the session ended without writing one."""
    if not path.exists():
        return None
    doc: dict[str, Any] = json.loads(path.read_text())
    return doc


def master_answers(uri: str, param: str | None = None) -> bool:
    """True if the master at ``uri`` answers (and, with ``param``, has that parameter set)."""
    try:
        proxy: Any = xmlrpc.client.ServerProxy(uri)
        if param is None:
            proxy.getPid(CALLER_ID)
            return True
        code, _, _ = proxy.getParam(CALLER_ID, param)
        return bool(code == 1)
    except (OSError, xmlrpc.client.Error):
        return False


def wait_for_master(uri: str, timeout_s: float, param: str | None = None, proc: subprocess.Popen[Any] | None = None,
                    poll_s: float = 0.2) -> bool:
    """Wait until the master answers (``master_answers``); False if ``proc`` (the master's process) exits or
    ``timeout_s`` (wall) passes first."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and (proc is None or proc.poll() is None):
        if master_answers(uri, param):
            return True
        time.sleep(poll_s)
    return False


def node_pid(api_uri: str, caller_id: str = CALLER_ID) -> int:
    """The PID of the process behind a ROS XML-RPC API (a node's, from the master's lookupNode, or the
    master's own URI)."""
    proxy: Any = xmlrpc.client.ServerProxy(api_uri)
    _, _, pid = proxy.getPid(caller_id)
    return int(pid)


def master_pid(uri: str, caller_id: str = CALLER_ID) -> int:
    """The PID of the master process at ``uri``."""
    return node_pid(uri, caller_id)


def stop_process(proc: subprocess.Popen[Any], wait_s: float = STOP_WAIT_S, sig: int = signal.SIGINT) -> None:
    """``sig`` (SIGINT: a clean rospy/roslaunch shutdown, which closes bags), then SIGKILL after ``wait_s``.
    A process started in its own session (``LiveSession.popen``) is signalled as a process group, so that
    whatever it started without a session of its own stops with it."""
    stop_processes([(proc, wait_s)], sig)


def stop_processes(procs: Sequence[tuple[subprocess.Popen[Any], float]], sig: int = signal.SIGINT) -> None:
    """``stop_process`` for several processes at once: ``sig`` to every one first (in the order given), then each
    is waited for until its own ``wait_s`` from that moment and SIGKILLed (then waited 5 s more) if still alive.
    Shutting down together costs the slowest one's time, not their sum (a launch and its master: ~1 s saved
    per session)."""
    signalled: list[tuple[subprocess.Popen[Any], float, bool]] = []
    start = time.monotonic()
    for proc, wait_s in procs:
        if proc.poll() is None:
            group = _own_group(proc)
            if _signal(proc, group, sig):
                signalled.append((proc, start + wait_s, group))
    for proc, deadline, group in signalled:
        try:
            proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            continue
        except subprocess.TimeoutExpired:
            pass
        if _signal(proc, group, signal.SIGKILL):
            try:
                proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                pass


def _signal(proc: subprocess.Popen[Any], group: bool, sig: int) -> bool:
    """Send ``sig`` to the process (its group, if it leads one) and to the process groups of its direct children
    that lead groups of their own; False if the process is gone. roslaunch starts every node in a session of
    its own and, on SIGINT, stops them one after the other (each up to 15 s); signalled at once, the nodes shut
    down together."""
    children = _child_groups(proc.pid)
    try:
        if group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
    except ProcessLookupError:
        return False
    for pgid in children:
        try:
            os.killpg(pgid, sig)
        except (ProcessLookupError, PermissionError):
            pass
    return True


def _child_groups(pid: int) -> list[int]:
    """Process groups led by direct children of ``pid`` (other than ``pid``'s own group), from /proc; [] where
    /proc is not readable."""
    groups: list[int] = []
    try:
        own = os.getpgid(pid)
        entries = os.listdir("/proc")
    except OSError:
        return groups
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat[stat.rfind(")") + 2:].split()   # after "pid (comm) ": state ppid pgrp ...
        if len(fields) > 2 and int(fields[1]) == pid and int(fields[2]) == int(entry) and int(entry) != own:
            groups.append(int(entry))
    return groups


def _own_group(proc: subprocess.Popen[Any]) -> bool:
    try:
        return os.getpgid(proc.pid) == proc.pid
    except ProcessLookupError:
        return False


@dataclass
class LiveSession:
    """Processes on one private ROS master. ``master``:

    * ``launch``: no master is started here; ``roslaunch`` (``-p PORT``) starts its own;
    * ``roscore``: ``roscore -p PORT`` (master, /run_id, rosout), waited for until /run_id is set;
    * ``rosmaster``: ``rosmaster --core -p PORT`` and ``rosout``, so that the caller may kill and restart the
      master (a fault campaign's "master restarted");
    * ``existing``: the master of ROS_MASTER_URI in ``base_env``, as it is (no ROS_HOME of its own).

    ``port`` 0 = a free one (retried if taken before the master binds it), else that port only.
    ``ros_home`` may name the port as ``{port}`` (``work/ros_{port}``: the directory of the port chosen).
    Use as a context manager (after ``start_master`` or not) or call ``start_master`` and ``stop``: every
    process started through it is stopped on exit, the latest first, and its log file closed."""

    ros_home: Path
    master: MasterKind = "launch"
    log_dir: Path | None = None
    base_env: Mapping[str, str] | None = None
    stop_wait_s: float = STOP_WAIT_S
    master_timeout_s: float = 30.0
    port: int = 0
    logs_dir: Path | None = None   # the master's (and rosout's) output files; default: ros_home's parent
    env: dict[str, str] = field(default_factory=dict)
    procs: list[subprocess.Popen[Any]] = field(default_factory=list)
    _logs: list[IO[Any]] = field(default_factory=list)
    _stop_waits: dict[int, float] = field(default_factory=dict)

    @property
    def uri(self) -> str:
        return self.env["ROS_MASTER_URI"]

    def __enter__(self) -> LiveSession:
        if not self.env:
            self.start_master()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start_master(self, attempts: int = 5) -> None:
        """Choose the port and start the master (``roscore``/``rosmaster``); a port taken between the probe and
        the bind is retried on a new one, ``attempts`` times."""
        if self.master == "existing":
            self.env = dict(os.environ if self.base_env is None else self.base_env)
            self.port = port_of(self.env["ROS_MASTER_URI"])
            return
        template = str(self.ros_home)
        last_log: Path | None = None
        fixed = self.port   # a port asked for: that one only
        for attempt in range(1 if fixed else attempts):
            self.port = fixed or free_port()
            self.ros_home = Path(template.replace("{port}", str(self.port)))
            self.ros_home.mkdir(parents=True, exist_ok=True)
            self.env = session_env(self.port, self.ros_home, self.log_dir, self.base_env)
            if self.master == "launch":
                return
            logs = self.logs_dir or self.ros_home.parent
            last_log = logs / f"{self.master}_{self.port}_{attempt}.log"
            if self.master == "roscore":
                core = self.popen(["roscore", "-p", str(self.port)], last_log)
                if wait_for_master(self.uri, self.master_timeout_s, "/run_id", core):
                    return
            else:
                core = self.popen(["rosmaster", "--core", "-p", str(self.port)], last_log)
                if wait_for_master(self.uri, self.master_timeout_s, None, core):
                    self.popen(["rosrun", "rosout", "rosout"], logs / f"rosout_{self.port}.log")
                    return
            self.stop()
        log = last_log.read_text(errors="replace") if last_log is not None and last_log.exists() else ""
        if fixed:
            raise RuntimeError(f"{self.master} on port {fixed} did not come up (port in use?); log: {log}")
        raise RuntimeError(f"{self.master} did not start after {attempts} ports; last log: {log}")

    def popen(self, cmd: Sequence[str], log: Path | int | None = None, *, own_group: bool = True,
              stop_wait_s: float | None = None, **kwargs: Any) -> subprocess.Popen[Any]:
        """Start ``cmd`` in the session's environment, stdout and stderr to the file ``log`` (or a
        subprocess constant such as ``subprocess.PIPE``/``DEVNULL``; None = inherit), in its own process group
        unless ``own_group`` is False; it is stopped (``stop_process``, ``stop_wait_s``) with the session."""
        if isinstance(log, Path):
            out: Any = open(log, "w")   # noqa: SIM115 - closed in stop()
            self._logs.append(out)
        else:
            out = log
        stderr = subprocess.STDOUT if out is not None else None
        env = kwargs.pop("env", self.env)
        proc: subprocess.Popen[Any] = subprocess.Popen(list(cmd), env=env, stdout=out, stderr=stderr,
                                                       start_new_session=own_group, **kwargs)
        self.procs.append(proc)
        if stop_wait_s is not None:
            self._stop_waits[proc.pid] = stop_wait_s
        return proc

    def roslaunch(self, package: str, launch_file: str, args: Sequence[str] = (), log: Path | int | None = None,
                  **kwargs: Any) -> subprocess.Popen[Any]:
        """``roslaunch PACKAGE FILE ARGS`` on the session's master (``-p PORT`` when roslaunch starts it)."""
        port = ["-p", str(self.port)] if self.master == "launch" else []
        return self.popen(["roslaunch", *port, package, launch_file, *args], log, **kwargs)

    def wait(self, proc: subprocess.Popen[Any], budget_s: float) -> bool:
        """Wait for ``proc`` to end; True if it did within ``budget_s`` (wall), else it is stopped and False."""
        try:
            proc.wait(timeout=budget_s)
            return True
        except subprocess.TimeoutExpired:
            self.stop_one(proc)
            return False

    def stop_one(self, proc: subprocess.Popen[Any], wait_s: float | None = None) -> None:
        stop_process(proc, self._stop_waits.get(proc.pid, self.stop_wait_s) if wait_s is None else wait_s)

    def stop(self) -> None:
        """Stop every process (signalled the latest first, then waited for together) and close the log files."""
        stop_processes([(proc, self._stop_waits.get(proc.pid, self.stop_wait_s)) for proc in reversed(self.procs)])
        self.procs.clear()
        for f in self._logs:
            f.close()
        self._logs.clear()


@dataclass
class LaunchRun:
    """What one ``run_launch`` left: whether the launch ended by itself within its budget, its exit status,
    the wall time, roslaunch's output file, the session monitor's summary (None without one) and ROS_HOME."""

    ended: bool
    returncode: int | None
    wall_s: float
    log: Path
    summary: dict[str, Any] | None
    ros_home: Path
    port: int


def run_launch(launch_file: str, args: Sequence[str], workdir: Path, budget_s: float, *, summary: bool = True,
               package: str = "hrc_tool", log_dir: Path | None = None, stop_wait_s: float = STOP_WAIT_S) -> LaunchRun:
    """``roslaunch PACKAGE LAUNCH_FILE ARGS`` on its own master (roslaunch's, on a free port; ROS_HOME
    ``workdir/ros_PORT``, output in ``workdir/launch_PORT.log``), with ``summary_file:=workdir/summary_PORT.json``
    appended when ``summary``; stopped if it has not ended after ``budget_s`` (wall)."""
    workdir.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    with LiveSession(workdir / "ros_{port}", master="launch", log_dir=log_dir, stop_wait_s=stop_wait_s) as session:
        summary_path = workdir / f"summary_{session.port}.json"
        log = workdir / f"launch_{session.port}.log"
        proc = session.roslaunch(package, launch_file, [*args, *([f"summary_file:={summary_path}"] if summary else [])], log)
        ended = session.wait(proc, budget_s)
    return LaunchRun(ended, proc.returncode, time.monotonic() - start, log, read_summary(summary_path) if summary else None,
                     session.ros_home, session.port)
