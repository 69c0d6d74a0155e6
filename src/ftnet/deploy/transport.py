"""How a deployment talks to a robot: LowCmd out, the latest LowState in, over the Go1's low-level UDP protocol.

Two links with one interface (``send(cmd)``, ``recv() -> LowState | None``, ``close()``):

* :class:`UdpLink`: this package's own codec (:mod:`ftnet.deploy.codec`) on a UDP socket (``--robot sim``);
* :class:`SdkLink`: Unitree's Go1 SDK binding (``unitree_legged_sdk.robot_interface``, low level ``UDP(0xff, ...)``;
  ``--robot go1``).

Neither has a default robot address: the caller gives one. Where the environment variable ``FTNET_LOOPBACK_ONLY``
is set (the test suite sets it) both refuse any address but 127.0.0.1.
"""

from __future__ import annotations

import ipaddress
import os
import select
import socket
import time

import numpy as np

from ftnet.deploy.codec import (KD_MAX, KP_MAX, LOW_STATE_SIZE, NUM_MOTORS, TAU_MAX, BadPacket, LowCmd, LowState,
                                decode_low_state, encode_low_cmd)

LOOPBACK_ONLY_ENV = "FTNET_LOOPBACK_ONLY"


def free_udp_port() -> int:
    """A UDP port of 127.0.0.1 that is free now (the simulated robot's and the rehearsals' ports)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def check_address(host: str) -> str:
    """``host`` as an IPv4 address string; under FTNET_LOOPBACK_ONLY only 127.0.0.1 passes (ValueError)."""
    try:
        addr = str(ipaddress.IPv4Address(socket.gethostbyname(host)))
    except (OSError, ValueError) as e:
        raise ValueError(f"not an IPv4 address: {host!r} ({e})") from None
    if os.environ.get(LOOPBACK_ONLY_ENV) and addr != "127.0.0.1":
        raise ValueError(f"{LOOPBACK_ONLY_ENV} is set: only 127.0.0.1 may be used, not {addr}")
    return addr


class UdpLink:
    """The robot at ``host:port`` through this package's codec. Binds ``local_host:local_port`` (default: the
    loopback when the robot is there, else every interface, as the SDK does); non-blocking: ``recv`` returns the
    newest valid LowState that arrived since the last call, or None. Datagrams that fail the CRC are counted in
    ``bad_packets`` and dropped."""

    def __init__(self, host: str, port: int, local_port: int = 0, local_host: str | None = None) -> None:
        self.target = (check_address(host), int(port))
        if local_host is None:
            local_host = "127.0.0.1" if self.target[0] == "127.0.0.1" else "0.0.0.0"
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((local_host, int(local_port)))
        self.sock.setblocking(False)
        self.bad_packets = 0

    @property
    def local_port(self) -> int:
        return self.sock.getsockname()[1]

    def send(self, cmd: LowCmd) -> None:
        self.sock.sendto(encode_low_cmd(cmd), self.target)

    def recv(self) -> LowState | None:
        newest = None
        while True:
            try:
                data, addr = self.sock.recvfrom(2 * LOW_STATE_SIZE)
            except (BlockingIOError, InterruptedError):
                return newest
            if addr[0] != self.target[0]:
                continue  # only the robot's own datagrams
            try:
                newest = decode_low_state(data)
            except BadPacket:
                self.bad_packets += 1

    def wait(self, timeout: float) -> LowState | None:
        """Block up to ``timeout`` s for a LowState (lockstep: the simulated robot answers every command)."""
        newest = self.recv()
        if newest is not None:
            return newest
        ready, _, _ = select.select([self.sock], [], [], timeout)
        return self.recv() if ready else None

    def close(self) -> None:
        self.sock.close()


class SdkLink:
    """The robot at ``host:port`` through Unitree's SDK binding (PyPI ``unitree-legged-sdk`` 3.8.20231105, installed
    with ``--no-deps``): ``UDP(0xff, local_port, host, port)``. The SDK binds every interface on ``local_port`` and
    sends only to ``host``. ``recv`` returns the state the SDK holds after a successful ``Recv()`` (0), None when
    nothing new came (-1) or the datagram failed its CRC (-3, counted in ``bad_packets``)."""

    def __init__(self, host: str, port: int, local_port: int = 8080) -> None:
        try:
            from unitree_legged_sdk import robot_interface
        except ImportError as e:
            raise ImportError("--robot go1 needs Unitree's SDK: pip install --no-deps unitree-legged-sdk==3.8.20231105 "
                              f"(wheels for CPython 3.6-3.12, x86_64 and aarch64): {e}") from e
        self.ri = robot_interface
        self.target = (check_address(host), int(port))
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:  # the SDK only prints "[Error] Bind ... failed" and goes on deaf: refuse before it starts
            probe.bind(("0.0.0.0", int(local_port)))
        except OSError as e:
            raise ValueError(f"the local UDP port {local_port} is in use ({e.strerror}): another deploy.py or SDK "
                             "program? Stop it, or pass --local_port") from e
        finally:
            probe.close()
        self.udp = robot_interface.UDP(0xFF, int(local_port), self.target[0], self.target[1])
        self.cmd = robot_interface.LowCmd()
        self.state = robot_interface.LowState()
        self.udp.InitCmdData(self.cmd)
        self.bad_packets = 0

    def send(self, cmd: LowCmd) -> None:
        tau = np.clip(cmd.tau, -TAU_MAX, TAU_MAX)  # the SDK's fixed-point fields wrap too: saturate first
        kp, kd = np.clip(cmd.kp, 0.0, KP_MAX), np.clip(cmd.kd, 0.0, KD_MAX)
        for j in range(NUM_MOTORS):
            m = self.cmd.motorCmd[j]
            m.mode, m.q, m.dq = int(cmd.mode[j]), float(cmd.q[j]), float(cmd.dq[j])
            m.tau, m.Kp, m.Kd = float(tau[j]), float(kp[j]), float(kd[j])
        self.udp.SetSend(self.cmd)
        self.udp.Send()

    def recv(self) -> LowState | None:
        got = self.udp.Recv()
        if got == -3:
            self.bad_packets += 1
        if got != 0:
            return None
        self.udp.GetRecv(self.state)
        s, imu = self.state, self.state.imu
        ms = [s.motorState[j] for j in range(NUM_MOTORS)]
        return LowState(quaternion=np.array(imu.quaternion, dtype=np.float64),
                        gyroscope=np.array(imu.gyroscope, dtype=np.float64),
                        accelerometer=np.array(imu.accelerometer, dtype=np.float64),
                        rpy=np.array(imu.rpy, dtype=np.float64),
                        mode=np.array([m.mode for m in ms], dtype=np.uint8),
                        q=np.array([m.q for m in ms]), dq=np.array([m.dq for m in ms]),
                        tau_est=np.array([m.tauEst for m in ms]),
                        foot_force=np.array(s.footForce, dtype=np.float64), tick=int(s.tick),
                        temperature=np.array([m.temperature for m in ms], dtype=np.float64),
                        soc=float(s.bms.SOC),
                        remote=bytes(s.wirelessRemote))

    def wait(self, timeout: float) -> LowState | None:
        end = time.monotonic() + timeout
        while True:
            st = self.recv()
            if st is not None or time.monotonic() >= end:
                return st
            time.sleep(0.0002)

    def close(self) -> None:
        del self.udp
