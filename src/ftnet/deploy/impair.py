"""A bad network between a deployment and its robot, on loopback: a UDP proxy that delays, jitters, drops and
reorders datagrams, corrupts bursts of them, or cuts the line for a while.

    proxy = ImpairedProxy(robot_port, Impairment(delay_s=0.005, jitter_s=0.002, loss=0.05)).start()
    link = UdpLink("127.0.0.1", proxy.port)      # the deployment talks to the proxy as to the robot

or, in a process of its own (as a real line is outside the deployment's process; Ctrl-C ends it and prints what it
forwarded, dropped and corrupted as one JSON line):

    python -m ftnet.deploy.impair --to 8007 --port 8008 --delay_s 0.005 [--jitter_s ..] [--loss ..] [--crc_burst ..]

Each datagram from the client goes on to the robot, and each answer back to the client, after ``delay_s`` plus a
uniform jitter in [0, ``jitter_s``] (a jitter longer than the send period reorders them), unless dropped (``loss``)
or inside an outage (``outage_s`` long, from ``outage_at_s`` after the first datagram). Every ``crc_burst_every_s``
the next ``crc_burst`` answers from the robot arrive with a byte flipped (their CRC then fails). Kernel-side
impairment (``tc netem``) needs a module that not every machine has; this needs nothing. Only 127.0.0.1.
"""

from __future__ import annotations

import argparse
import dataclasses
import heapq
import json
import random
import socket
import threading
import time
from dataclasses import dataclass

from ftnet.deploy.served import until_stopped


@dataclass(frozen=True)
class Impairment:
    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0
    """The share of datagrams dropped, each direction."""
    crc_burst: int = 0
    crc_burst_every_s: float = 1.0
    outage_at_s: float | None = None
    outage_s: float = 0.0
    seed: int = 0


class ImpairedProxy:
    """The proxy: ``port`` (on 127.0.0.1) is where the client sends; answers go back to whoever sent last."""

    def __init__(self, robot_port: int, impairment: Impairment = Impairment(), port: int = 0) -> None:
        self.robot = ("127.0.0.1", int(robot_port))
        self.imp = impairment
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", int(port)))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        for s in (self.front, self.back):
            s.settimeout(0.02)
        self.port = self.front.getsockname()[1]
        self.client = None
        self.rng = random.Random(impairment.seed)
        self.queue: list = []
        self.cv = threading.Condition()
        self.stop_event = threading.Event()
        self.t0 = None
        self.counts = {"forwarded": 0, "dropped": 0, "corrupted": 0, "outage_dropped": 0}
        self._next_burst, self._burst_left, self._seq = None, 0, 0
        self.threads: list[threading.Thread] = []

    def start(self) -> "ImpairedProxy":
        self.threads = [threading.Thread(target=self._receive, args=(self.front, True), daemon=True),
                        threading.Thread(target=self._receive, args=(self.back, False), daemon=True),
                        threading.Thread(target=self._deliver, daemon=True)]
        for t in self.threads:
            t.start()
        return self

    def _receive(self, sock: socket.socket, from_client: bool) -> None:
        imp = self.imp
        while not self.stop_event.is_set():
            try:
                data, addr = sock.recvfrom(4096)
            except (TimeoutError, socket.timeout):
                continue
            except OSError:
                return
            now = time.monotonic()
            if self.t0 is None:
                self.t0, self._next_burst = now, now + imp.crc_burst_every_s
            if from_client:
                self.client = addr
            elif self.client is None:
                continue
            with self.cv:
                if imp.outage_at_s is not None and 0.0 <= now - self.t0 - imp.outage_at_s < imp.outage_s:
                    self.counts["outage_dropped"] += 1
                    continue
                if self.rng.random() < imp.loss:
                    self.counts["dropped"] += 1
                    continue
                if not from_client and imp.crc_burst:
                    if now >= self._next_burst:
                        self._burst_left, self._next_burst = imp.crc_burst, now + imp.crc_burst_every_s
                    if self._burst_left > 0:
                        self._burst_left -= 1
                        k = min(100, len(data) - 1)  # a payload byte (a joint angle): only the CRC tells
                        data = data[:k] + bytes([data[k] ^ 0xFF]) + data[k + 1:]
                        self.counts["corrupted"] += 1
                due = now + imp.delay_s + self.rng.uniform(0.0, imp.jitter_s)
                self._seq += 1
                out, dest = (self.back, self.robot) if from_client else (self.front, self.client)
                heapq.heappush(self.queue, (due, self._seq, out, data, dest))
                self.cv.notify()

    def _deliver(self) -> None:
        while not self.stop_event.is_set():
            with self.cv:
                if not self.queue:
                    self.cv.wait(0.02)
                    continue
                due = self.queue[0][0]
                wait = due - time.monotonic()
                if wait > 0:
                    self.cv.wait(wait)
                    continue
                _, _, sock, data, dest = heapq.heappop(self.queue)
            try:
                sock.sendto(data, dest)
                self.counts["forwarded"] += 1
            except OSError:
                pass

    def stop(self) -> None:
        self.stop_event.set()
        with self.cv:
            self.cv.notify_all()
        for t in self.threads:
            t.join(timeout=1.0)
        self.front.close()
        self.back.close()


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--to", type=int, required=True, help="the robot's UDP port on 127.0.0.1")
    p.add_argument("--port", type=int, default=0, help="where the deployment sends, on 127.0.0.1 (0: a free port)")
    for f in dataclasses.fields(Impairment):
        p.add_argument(f"--{f.name}", type=type(f.default) if f.default is not None else float, default=f.default,
                       help="(default: %(default)s)")
    p.add_argument("--seconds", type=float, default=None, help="stop after this many seconds (default: Ctrl-C)")
    a = p.parse_args(argv)
    imp = Impairment(**{f.name: getattr(a, f.name) for f in dataclasses.fields(Impairment)})
    try:
        proxy = ImpairedProxy(a.to, imp, a.port).start()
    except OSError as e:
        p.exit(2, f"cannot listen on 127.0.0.1:{a.port}: {e.strerror or e}\n")
    print(f"[ftnet] impaired line ({imp}) listening on 127.0.0.1:{proxy.port}, to 127.0.0.1:{a.to}", flush=True)
    try:
        until_stopped(a.seconds)
    finally:
        proxy.stop()
        print(json.dumps({"proxy": proxy.counts}), flush=True)


if __name__ == "__main__":
    main()
