"""Several "hosts" on one Linux machine: a network namespace per host, each with its own address on one link,
to run a ROS graph across hosts as a lab's computers would (tracker + perception on one, tool + robot on
another), on one machine, as root.

The hosts' link goes through a switch namespace of its own, never through this machine's own namespace: each
host namespace has ``lo`` and ``eth0`` (a veth whose peer sits in the switch namespace), an address in
198.18.0.0/15 (RFC 2544's benchmarking block, not a private range) and no route but its own /24, so traffic
flows only between the hosts and on their loopbacks. The switch is a kernel bridge, or, with an ``Impairment``,
``hub``: a process in the switch namespace that passes every frame from one port to the others after a delay,
with jitter and loss, as ``tc netem`` would on a kernel that has it (many container kernels have no
``sch_netem``). ``set_link(host, up=False)`` takes a host off the link (its cable pulled: its eth0 loses carrier);
``set_cut(True)`` has the hub drop every frame while the hosts' links stay up (a break beyond them, which their
kernels do not see). ``link_cmd`` and ``cut_cmd`` are the same as command lines, for a process inside a host to
run at a time of its own clock.

``Lab`` is a context manager: everything it made (namespaces, links, the hub) is removed on exit, also after an
error, and ``teardown`` is safe to call twice. No ROS here: ``ros_env`` only builds a host's environment
(ROS_MASTER_URI on the master's address, ROS_IP its own) and ``exec_cmd`` a command line run inside a host.
"""

from __future__ import annotations

import argparse
import array
import fcntl
import heapq
import ipaddress
import os
import random
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

NET = ipaddress.ip_network("198.18.0.0/15")   # RFC 2544 benchmarking addresses
PREFIX_LEN = 24
ETH_P_ALL = 0x0003
MTU = 1500


@dataclass(frozen=True)
class Impairment:
    """What the link does to each frame: a delay (s), a uniform jitter (+- s, never below zero, frames kept in
    order per port as netem does without reordering) and a loss probability per frame."""

    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0

    def __post_init__(self) -> None:
        if self.delay_s < 0 or self.jitter_s < 0 or not 0.0 <= self.loss < 1.0:
            raise ValueError(f"impairment {self}: delay_s, jitter_s >= 0 and 0 <= loss < 1")


def unavailable() -> str | None:
    """Why network namespaces cannot be made here (None if they can): not Linux, no ``ip``, not root, or the
    kernel refuses (no CAP_NET_ADMIN, e.g. an unprivileged container)."""
    if sys.platform != "linux":
        return "network namespaces are Linux only"
    if shutil.which("ip") is None:
        return "no 'ip' command (Debian package iproute2)"
    if os.geteuid() != 0:
        return "network namespaces need root (CAP_NET_ADMIN)"
    probe = f"hrcprobe{os.getpid()}"
    made = subprocess.run(["ip", "netns", "add", probe], capture_output=True, text=True)
    if made.returncode != 0:
        return f"'ip netns add' refused: {made.stderr.strip()}"
    try:
        veth = subprocess.run(["ip", "-n", probe, "link", "add", "p0", "type", "veth", "peer", "name", "p1"],
                              capture_output=True, text=True)
        if veth.returncode != 0:
            return f"no veth links: {veth.stderr.strip()}"
    finally:
        subprocess.run(["ip", "netns", "del", probe], capture_output=True)
    return None


def _run_checked(cmd: Sequence[str]) -> None:
    done = subprocess.run(list(cmd), capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {done.stderr.strip()}")


def no_offload(dev: str) -> None:
    """Turn off checksum offload (tx and rx) on ``dev`` in this namespace: the legacy ethtool ioctls, as
    ``ethtool -K DEV tx off rx off`` does (no ethtool needed)."""
    siocethtool = 0x8946
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for cmd in (0x17, 0x15):   # ETHTOOL_STXCSUM, ETHTOOL_SRXCSUM
            value = array.array("I", [cmd, 0])
            addr, _ = value.buffer_info()
            ifreq = struct.pack("16sP", dev.encode(), addr)
            fcntl.ioctl(s.fileno(), siocethtool, ifreq)


def _ip(*args: str) -> None:
    done = subprocess.run(["ip", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {done.stderr.strip()}")


@dataclass
class Lab:
    """Hosts (name -> address in 198.18.0.0/15, one /24) on one link; ``prefix`` names the namespaces
    (``PREFIX-NAME``, ``PREFIX-switch``), so that concurrent labs do not meet."""

    hosts: Mapping[str, str]
    prefix: str = "hrc"
    impairment: Impairment | None = None
    hub_log: str | None = None
    _made: list[str] = field(default_factory=list)
    _hub: subprocess.Popen[bytes] | None = None

    def __post_init__(self) -> None:
        nets = set()
        for name, addr in self.hosts.items():
            ip = ipaddress.ip_address(addr)
            if ip not in NET:
                raise ValueError(f"host {name}: {addr} is not in {NET} (the benchmarking block)")
            nets.add(ipaddress.ip_interface(f"{addr}/{PREFIX_LEN}").network)
            if not name.isalnum() or len(self.ns(name)) > 30:
                raise ValueError(f"host name {name!r}: letters and digits, short")
        if len(nets) != 1:
            raise ValueError(f"hosts {dict(self.hosts)}: one /{PREFIX_LEN}, no router between them")

    def ns(self, host: str) -> str:
        return f"{self.prefix}-{host}"

    @property
    def switch(self) -> str:
        return f"{self.prefix}-switch"

    def port(self, host: str) -> str:
        """The switch-side end of ``host``'s link (in the switch namespace)."""
        return f"sw-{host}"[:15]

    def __enter__(self) -> Lab:
        self.setup()
        return self

    def __exit__(self, *exc: object) -> None:
        self.teardown()

    def setup(self) -> None:
        try:
            self._setup()
        except BaseException:
            self.teardown()
            raise

    def _setup(self) -> None:
        for ns in (self.switch, *(self.ns(h) for h in self.hosts)):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)   # left over from a killed run
            _ip("netns", "add", ns)
            self._made.append(ns)
            _ip("-n", ns, "link", "set", "lo", "up")
        if self.impairment is None:
            _ip("-n", self.switch, "link", "add", "br0", "type", "bridge")
            _ip("-n", self.switch, "link", "set", "br0", "up")
        for host, addr in self.hosts.items():
            ns, port = self.ns(host), self.port(host)
            _ip("-n", self.switch, "link", "add", port, "type", "veth", "peer", "name", "eth0", "netns", ns)
            if self.impairment is None:
                _ip("-n", self.switch, "link", "set", port, "master", "br0")
            else:
                # The hub forwards frames one by one: no segmentation offload, every frame at most the MTU.
                # A veth leaves TCP checksums to the receiver's kernel (checksum offload); a frame re-sent from user
                # space would arrive with a wrong one, so the hosts compute their own (which also ends TSO).
                for dev, where in ((port, self.switch), ("eth0", ns)):
                    _ip("-n", where, "link", "set", dev, "gso_max_size", str(MTU), "gso_max_segs", "1")
                    _run_checked([*self.exec_cmd_ns(where), sys.executable, "-m", "hrc_tool.experiment.netns",
                                  "no-offload", dev])
            _ip("-n", self.switch, "link", "set", port, "up")
            _ip("-n", ns, "addr", "add", f"{addr}/{PREFIX_LEN}", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
        if self.impairment is not None:
            imp = self.impairment
            cmd = [*self.exec_cmd_ns(self.switch), sys.executable, "-m", "hrc_tool.experiment.netns", "hub",
                   "--delay-s", repr(imp.delay_s), "--jitter-s", repr(imp.jitter_s), "--loss", repr(imp.loss),
                   *(self.port(h) for h in self.hosts)]
            if self.hub_log:
                with open(self.hub_log, "wb") as out:
                    self._hub = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
            else:
                self._hub = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, start_new_session=True)
            time.sleep(0.3)
            if self._hub.poll() is not None:
                raise RuntimeError(f"the link's hub exited at start ({self._hub.returncode}); see {self.hub_log}")

    def exec_cmd_ns(self, ns: str) -> list[str]:
        return ["ip", "netns", "exec", ns]

    def exec_cmd(self, host: str, cmd: Sequence[str]) -> list[str]:
        """``cmd`` run inside ``host`` (``ip netns exec``: the same process, in the host's network namespace)."""
        if host not in self.hosts:
            raise KeyError(f"no host {host!r} (hosts: {', '.join(self.hosts)})")
        return [*self.exec_cmd_ns(self.ns(host)), *cmd]

    def link_cmd(self, host: str, up: bool) -> list[str]:
        """The command line that plugs ``host``'s cable in or pulls it, runnable from any namespace as root (a
        process inside a host pulls another host's cable at a time of its own clock)."""
        if host not in self.hosts:
            raise KeyError(f"no host {host!r} (hosts: {', '.join(self.hosts)})")
        return ["ip", "-n", self.switch, "link", "set", self.port(host), "up" if up else "down"]

    def cut_cmd(self, cut: bool) -> list[str]:
        """The command line that cuts the hub's path between the hosts (every frame dropped, the hosts' links stay
        up: a break beyond them, e.g. in a switch, which their kernels do not see) or mends it; a Lab with an
        impairment only (the hub)."""
        if self._hub is None or self._hub.poll() is not None:
            raise RuntimeError("no hub running: a cut needs a Lab with an impairment (Impairment() for none)")
        return ["kill", "-USR1" if cut else "-USR2", str(self._hub.pid)]

    def set_cut(self, cut: bool) -> None:
        _run_checked(self.cut_cmd(cut))

    def set_link(self, host: str, up: bool) -> None:
        """Plug ``host``'s cable in or pull it (its switch-side port up or down; the host's eth0 sees carrier go)."""
        _run_checked(self.link_cmd(host, up))

    def ros_env(self, host: str, master_host: str, port: int, base: Mapping[str, str] | None = None,
                ros_ip: str | None = None) -> dict[str, str]:
        """The environment of a ROS process on ``host``: the master at ``master_host``'s address and ``port``,
        ROS_IP = ``host``'s address (or ``ros_ip``: a wrong one, to see what breaks), no ROS_HOSTNAME."""
        env = dict(os.environ if base is None else base)
        env.update(ROS_MASTER_URI=f"http://{self.hosts[master_host]}:{port}", ROS_IP=ros_ip or self.hosts[host])
        env.pop("ROS_HOSTNAME", None)
        return env

    def wait_for_param(self, host: str, env: Mapping[str, str], name: str, value: str, timeout_s: float = 90.0) -> None:
        """Wait until ``rosparam get name`` run inside ``host`` (with ``env``, e.g. ``ros_env``'s) prints ``value``:
        a node on another host that reads a parameter at init (``/use_sim_time``) starts only once its owner set it.
        Raises TimeoutError naming the host and the parameter."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            probe = subprocess.run(self.exec_cmd(host, ["rosparam", "get", name]), env=dict(env), capture_output=True,
                                   text=True)
            if probe.returncode == 0 and probe.stdout.strip() == value:
                return
            time.sleep(1.0)
        raise TimeoutError(f"host {host!r} never saw {name} = {value} at its master within {timeout_s:g} s")

    def pids(self, ns: str) -> list[int]:
        done = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True)
        return [int(p) for p in done.stdout.split()] if done.returncode == 0 else []

    def teardown(self) -> None:
        """Stop the hub and whatever still runs in the hosts, then delete every namespace made (their links
        go with them)."""
        if self._hub is not None and self._hub.poll() is None:
            os.killpg(self._hub.pid, 15)
            try:
                self._hub.wait(5.0)
            except subprocess.TimeoutExpired:
                os.killpg(self._hub.pid, 9)
        self._hub = None
        for ns in reversed(self._made):
            for pid in self.pids(ns):   # processes left in a host would keep its namespace (and link) alive
                try:
                    os.kill(pid, 9)
                except ProcessLookupError:
                    pass
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        self._made.clear()


def hub(ports: Sequence[str], imp: Impairment, rng: random.Random | None = None) -> None:
    """Pass every frame arriving on one of ``ports`` (interfaces of this namespace) to all the others, each after
    ``imp``'s delay and jitter unless lost; runs until killed. Frames leave in arrival order per output port."""
    rng = rng or random.Random(0)
    cut = [False]   # SIGUSR1 cuts the path (every frame dropped, also those already due), SIGUSR2 mends it

    def on_signal(signum: int, _frame: object) -> None:
        cut[0] = signum == signal.SIGUSR1

    signal.signal(signal.SIGUSR1, on_signal)
    signal.signal(signal.SIGUSR2, on_signal)
    try:   # a link's timing should not depend on the machine's load: real-time priority where allowed (root)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except (AttributeError, PermissionError, OSError):
        pass
    socks = {}
    for p in ports:
        s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
        s.bind((p, 0))
        s.setblocking(False)
        socks[s.fileno()] = (p, s)
    due: list[tuple[float, int, socket.socket, bytes]] = []   # (release time, sequence, out socket, frame)
    last_out: dict[int, float] = {}
    seq = 0
    while True:
        now = time.monotonic()
        while due and due[0][0] <= now:
            _, _, out, frame = heapq.heappop(due)
            if cut[0]:
                continue
            try:
                out.send(frame)
            except OSError:   # the port is down (link pulled): the frame is lost, as on a cable
                pass
        timeout = max(0.0, due[0][0] - now) if due else 0.5
        ready, _, _ = select.select(list(socks), [], [], timeout)
        for fd in ready:
            name, s = socks[fd]
            while True:
                try:
                    frame, addr = s.recvfrom(65536)
                except BlockingIOError:
                    break
                except OSError:   # the port went down (link pulled): nothing more from it for now
                    break
                if addr[2] == socket.PACKET_OUTGOING or cut[0]:   # our own send on this port, or the path cut
                    continue
                now = time.monotonic()
                for ofd, (_, out) in socks.items():
                    if ofd == fd or rng.random() < imp.loss:
                        continue
                    t = now + max(0.0, imp.delay_s + rng.uniform(-imp.jitter_s, imp.jitter_s))
                    t = max(t, last_out.get(ofd, 0.0))   # no reordering
                    last_out[ofd] = t
                    seq += 1
                    heapq.heappush(due, (t, seq, out, frame))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="the link's hub (run inside a Lab's switch namespace)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    h = sub.add_parser("hub")
    h.add_argument("ports", nargs="+")
    h.add_argument("--delay-s", type=float, default=0.0)
    h.add_argument("--jitter-s", type=float, default=0.0)
    h.add_argument("--loss", type=float, default=0.0)
    n = sub.add_parser("no-offload")
    n.add_argument("dev")
    args = ap.parse_args(argv)
    if args.cmd == "no-offload":
        no_offload(args.dev)
        return 0
    hub(args.ports, Impairment(args.delay_s, args.jitter_s, args.loss))
    return 0


if __name__ == "__main__":
    sys.exit(main())
