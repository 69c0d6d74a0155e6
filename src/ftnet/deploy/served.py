"""A loopback server of this package (``python -m ftnet.deploy.sim_robot``, ``python -m ftnet.deploy.impair``) run
in a process of its own, as the robot and the network are outside a deployment's process on a real Go1.

    with Served("ftnet.deploy.sim_robot") as robot, Served("ftnet.deploy.impair", "--to", str(robot.port),
                                                           "--delay_s", "0.005") as line:
        link = UdpLink("127.0.0.1", line.port)

Why a process and not a thread: in one Python process the simulated robot's physics, the proxy and the deployment's
threads share one interpreter lock, so the robot's clock and the network's delays then stall with the deployment's
own work. On 2 CPU cores a walk behind a 5 ms delay fell up to 9 of 12 times that way, and never (36 walks) with
the robot and the line in processes of their own (docs/deploy.md, "On a bad network", with the command).

Each server is started with ``--port 0`` (a free port, unless ``port`` is given) and prints ``listening on
127.0.0.1:PORT``; :attr:`port` is read from that line. :meth:`stop` (or leaving the ``with``) sends Ctrl-C and
returns everything it printed. It runs in a session of its own, so a Ctrl-C at the terminal reaches the deployment
alone (which damps, then stops the robot), and on Linux it ends when the process that started it dies (strictly,
the thread: start it from one that outlives it, as the main thread does).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

LISTENING = re.compile(r"listening on 127\.0\.0\.1:(\d+)")


def _ends_with_parent() -> None:
    """In the child, before it runs: on Linux, a SIGTERM when the parent dies (a killed deployment leaves no robot
    behind). Elsewhere nothing: :meth:`Served.stop` ends it."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


class Served:
    def __init__(self, module: str, *args: str, port: int = 0) -> None:
        env = dict(os.environ)
        src = str(Path(__file__).resolve().parents[2])  # this package's source, importable in the child
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        self.proc = subprocess.Popen([sys.executable, "-u", "-m", module, "--port", str(port), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     text=True, env=env, start_new_session=True, preexec_fn=_ends_with_parent)
        self.lines: list[str] = []
        self.port = None
        for line in self.proc.stdout:  # until it says where it listens, or ends
            self.lines.append(line.rstrip("\n"))
            m = LISTENING.search(line)
            if m:
                self.port = int(m.group(1))
                break
        if self.port is None:
            self.proc.wait()
            raise RuntimeError(f"{module} ended (exit {self.proc.returncode}) before it listened: "
                               + " | ".join(self.lines[-5:]))
        self._drain = threading.Thread(target=self._read, daemon=True)  # a full pipe would block the server
        self._drain.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def stop(self, timeout_s: float = 10.0) -> list[str]:
        """Ctrl-C, then (after ``timeout_s``) a kill; what it printed."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._drain.join(timeout=2.0)
        return self.lines

    def __enter__(self) -> "Served":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def until_stopped(seconds: float | None) -> None:
    """A server's main loop: returns after ``seconds`` (None: never) or at Ctrl-C (SIGINT, :meth:`Served.stop`'s
    signal), which it swallows so that the server's clean-up runs."""
    end = None if seconds is None else time.monotonic() + seconds
    try:
        while end is None or time.monotonic() < end:
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
