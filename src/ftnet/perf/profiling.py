"""Where a training iteration's GPU time goes, from a profiler trace: which kernels, which phase, and how long the
card sat idle (``python -m ftnet.perf.bench --profile_iterations N``; issue #44).

The throughput figures of :mod:`ftnet.perf.bench` say how fast; this says why. ``N`` training iterations of the bench's
runner (the same path as its training rows) run under ``torch.profiler`` with CUDA activity, the PPO update and the
adaptor regression each inside a labelled range with a synchronisation at both ends, so that on the GPU timeline
every kernel falls in the phase that launched it. From the trace (its ``kernel`` events, which include the nodes of
replayed CUDA graphs) it reports per phase:

* ``wall_s``: the phase's time between synchronisations, per iteration;
* ``busy_s``: the union of its kernels' intervals (time the card computed), and ``idle_share`` = 1 - busy / wall,
  the bubbles a launch-bound phase leaves (what one graph per rollout step would remove);
* ``by_kind``: kernel time per kind: ``physics`` (warp kernels: mujoco_warp's step), ``matmul`` (GEMMs), ``torch``
  (every other kernel: the env's torch part, sampling, losses, Adam);

and over the whole run the kernels that took the most time, warp's grouped by kernel name (the mujoco_warp function
that defines it, its hash stripped: the breakdown of the physics into collision, constraint and solver kernels that
a cheaper scene starts from). Measured, not asserted; on the CPU there are no kernel events and only the phases'
wall times are filled.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import time
from collections import defaultdict

import torch

PHASES = ("collect", "update", "adaptor")

_WARP_KERNEL = re.compile(r"^(?P<name>.+?)_[0-9a-f]{7,}_cuda_kernel_(forward|backward)$")
_MATMUL = re.compile(r"gemm|xmma|cutlass|cublas|sm\d+_.*(?:gemm|mma)|splitk", re.IGNORECASE)


def kernel_kind(name: str) -> tuple[str, str]:
    """(kind, group) of a CUDA kernel's name: warp kernels ("physics", their function name without the module
    hash), GEMMs ("matmul"), the rest ("torch", the name cut at its template arguments)."""
    m = _WARP_KERNEL.match(name)
    if m:
        return "physics", m.group("name")
    if _MATMUL.search(name):
        return "matmul", name.split("<")[0][:80]
    return "torch", name.split("<")[0].split("(")[0][:80]


def _union(intervals: list[tuple[float, float]]) -> float:
    total, end = 0.0, float("-inf")
    for a, b in sorted(intervals):
        if b <= end:
            continue
        total += b - max(a, end)
        end = b
    return total


def summarize_trace(trace: dict, iterations: int, top: int = 25) -> dict:
    """The per-phase and per-kernel figures (module doc) of a chrome trace with ``ftnet/<phase>`` ranges."""
    events = trace["traceEvents"] if isinstance(trace, dict) else trace
    ranges = {p: [] for p in PHASES}
    kernels = []
    for e in events:
        if e.get("ph") != "X":
            continue
        name, cat = e.get("name", ""), e.get("cat", "")
        if cat == "user_annotation" and name.startswith("ftnet/"):
            phase = name.split("/", 1)[1]
            if phase in ranges:
                ranges[phase].append((float(e["ts"]), float(e["ts"]) + float(e["dur"])))
        elif cat == "kernel":
            kernels.append((float(e["ts"]), float(e["ts"]) + float(e["dur"]), name))
    learn = ranges["collect"]  # the whole of each iteration: collection is what is left after update and adaptor
    phases = {}
    inner = ranges["update"] + ranges["adaptor"]
    for phase in PHASES:
        windows = ranges[phase]
        wall = sum(b - a for a, b in windows)
        if phase == "collect":
            wall -= sum(b - a for a, b in inner)
        mine = [k for k in kernels if _phase_of(k[0], ranges) == phase]
        by_kind = defaultdict(float)
        for a, b, name in mine:
            by_kind[kernel_kind(name)[0]] += b - a
        busy = _union([(a, b) for a, b, _ in mine])
        phases[phase] = {"wall_s": wall / 1e6 / iterations,
                         "busy_s": busy / 1e6 / iterations if kernels else None,
                         "idle_share": (1.0 - busy / wall) if kernels and wall > 0 else None,
                         "kernels_per_iteration": len(mine) / iterations,
                         "by_kind_s": {k: v / 1e6 / iterations for k, v in sorted(by_kind.items())}}
    groups = defaultdict(lambda: [0.0, 0])
    for a, b, name in kernels:
        kind, group = kernel_kind(name)
        g = groups[(kind, group)]
        g[0] += b - a
        g[1] += 1
    ranked = sorted(groups.items(), key=lambda kv: -kv[1][0])
    total = sum(v[0] for v in groups.values()) or 1.0

    def rows(kind: str | None) -> list[dict]:
        return [{"kind": k, "name": n, "ms_per_iteration": t / 1e3 / iterations, "share": t / total,
                 "launches_per_iteration": c / iterations}
                for (k, n), (t, c) in ranked if kind is None or k == kind][:top]

    return {"iterations": iterations, "kernels": len(kernels), "phases": phases,
            "iteration_wall_s": sum(b - a for a, b in learn) / 1e6 / iterations if learn else None,
            "top_kernels": rows(None), "top_physics_kernels": rows("physics")}


def _phase_of(t: float, ranges: dict) -> str | None:
    """The innermost phase range holding time ``t`` (update and adaptor lie inside an iteration's collect range)."""
    for phase in ("update", "adaptor", "collect"):
        if any(a <= t <= b for a, b in ranges[phase]):
            return phase
    return None


def _labelled(fn, phase: str, device: str):
    def run(*args, **kwargs):
        if device.startswith("cuda"):
            torch.cuda.synchronize()
        with torch.profiler.record_function(f"ftnet/{phase}"):
            out = fn(*args, **kwargs)
            if device.startswith("cuda"):
                torch.cuda.synchronize()
        return out

    return run


def profile_runner(runner, device: str, iterations: int, trace_path: str | None = None) -> dict:
    """``iterations`` of ``runner.learn`` (already warmed up: graphs recorded) under the profiler; the summary.
    Each iteration is one ``ftnet/collect`` range (the whole iteration) holding its ``ftnet/update`` and, for FT-Net,
    ``ftnet/adaptor``."""
    from torch.profiler import ProfilerActivity, profile

    alg = runner.alg
    patched = []
    for name, phase in (("update", "update"), ("update_adaptor", "adaptor")):
        if hasattr(alg, name):
            patched.append(name)
            setattr(alg, name, _labelled(getattr(alg, name), phase, device))
    activities = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if device.startswith("cuda") else [])
    t0 = time.perf_counter()
    try:
        with profile(activities=activities) as prof:
            for _ in range(iterations):
                if device.startswith("cuda"):
                    torch.cuda.synchronize()
                with torch.profiler.record_function("ftnet/collect"):
                    runner.learn(1)
                    if device.startswith("cuda"):
                        torch.cuda.synchronize()
    finally:
        for name in patched:
            alg.__dict__.pop(name, None)
    wall = time.perf_counter() - t0
    keep = trace_path is not None
    path = trace_path or os.path.join(tempfile.mkdtemp(prefix="ftnet_trace_"), "trace.json")
    prof.export_chrome_trace(path)
    with open(path) as f:
        trace = json.load(f)
    if not keep:
        os.remove(path)
    out = summarize_trace(trace, iterations)
    out["profiled_wall_s"] = wall
    return out
