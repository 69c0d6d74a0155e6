"""Throughput benchmark: raw physics, ``env.step()`` and (optionally) full training iterations.

    python -m ftnet.bench --tasks go1_flat go1_ft --num_envs 1024 4096 8192 --json bench.json

Per task and world count it measures, on one device, in env steps per second at the policy rate (50 Hz):

* ``physics_steps_per_s``: the captured graph of ``decimation`` physics steps alone, joint targets written in place
  (the ceiling for that task's scene: same terrain, per-world gains where the task has faults);
* ``env_steps_per_s``: ``env.step()`` with random actions (physics plus the env's post-processing);
* ``train_steps_per_s`` (with ``--train_iterations``): rsl-rl iterations of collection and PPO update, and where
  their time goes: ``train_collect_s_per_iter`` (physics, env post-processing, act and storage),
  ``train_update_s_per_iter`` (PPO) and ``train_adaptor_s_per_iter`` (E_phi's regression);
* ``ppo_only_ms_per_iter`` (with ``--ppo_only_iterations``): rsl-rl's loop with a trivial env (no physics);

On CUDA the bench times train.py's default path (both graphs below, each checked first; ``--no_cuda_graph`` for the
eager path alone); each row says which in ``"path"``: ``"default"`` (both graphs), ``"eager"``, or ``"partial"``
(one of them, where a check failed). With ``--capture_env_step`` (the default on CUDA) also ``env_captured_steps_per_s`` (the same env replaying its recorded torch part,
:mod:`ftnet.capture`), a check of it against the eager step, and training rows that use it;
with ``--cuda_graph_ppo`` (the default on CUDA) the training rows and the PPO loop use :class:`ftnet.ppo.GraphPPO` (the mini-batch step
as a CUDA graph), and ``ppo_only_stock_ms_per_iter`` and ``train_stock_*`` time rsl-rl's own update in the same
process (the training rows on the same env);

with ``--concurrent 1 2 3 4`` also ``concurrent``: for each count k, k ``train.py`` processes of the first task
and world count started together, ``--concurrent_iterations`` each, as a study runs them side by side
(``scripts/screen.py``): ``{runs, aggregate_steps_per_s, per_run_steps_per_s, ...}``, the aggregate being all runs'
env steps over the slowest run's learning time (the compile before learning left out);

plus the GPU memory in use and the first-step compile time. Nothing here is asserted: it prints and writes JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import glob
import json
import os
import subprocess
import sys
import tempfile
import time
from datetime import date

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")

import torch

from ftnet.capture import DIFF_TOL, failure_text  # DIFF_TOL: shared with the recorded rollout's check
from ftnet.cli import card_name, write_json


def _sync(device: str) -> None:
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def _gpu_mem_gb(device: str) -> float | None:
    if not device.startswith("cuda"):
        return None
    free, total = torch.cuda.mem_get_info()
    return (total - free) / 1e9


def _rate(fn, n: int, num_envs: int, device: str) -> float:
    _sync(device)
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    _sync(device)
    return n * num_envs / (time.perf_counter() - t0)


class TrivialEnv:
    """A VecEnv with no physics (random observations, rewards and rare dones) for timing rsl-rl's PPO loop alone."""

    def __init__(self, num_envs: int, device: str) -> None:
        from ftnet.observations import CRITIC_DIM, POLICY_DIM

        self.num_envs, self.num_actions, self.device = num_envs, 12, device
        self.max_episode_length = 1200
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.cfg = {}
        self._dims = {"policy": POLICY_DIM, "critic": CRITIC_DIM}

    def get_observations(self):
        from tensordict import TensorDict

        return TensorDict({k: torch.randn(self.num_envs, d, device=self.device) for k, d in self._dims.items()},
                          batch_size=[self.num_envs], device=self.device)

    def step(self, actions):
        dones = torch.rand(self.num_envs, device=self.device) < 1.0 / 1200
        extras = {"time_outs": torch.zeros_like(dones), "log": {}}
        return self.get_observations(), torch.randn(self.num_envs, device=self.device), dones, extras


def bench_ppo_only(num_envs: int, device: str, iterations: int, cuda_graph_ppo: bool = False,
                   capture_mode: str = "global") -> float:
    """ms per rsl-rl iteration (24 steps of act/store, 5 epochs x 4 mini-batches) with the trivial env."""
    from rsl_rl.runners import OnPolicyRunner

    from ftnet.registry import load_task

    train = dataclasses.replace(load_task("go1_flat").train, cuda_graph_ppo=cuda_graph_ppo,
                                cuda_graph_capture_mode=capture_mode)
    runner = OnPolicyRunner(TrivialEnv(num_envs, device), train.to_rsl_rl(), log_dir=None, device=device)
    runner.learn(2)
    _sync(device)
    t0 = time.perf_counter()
    runner.learn(iterations)
    _sync(device)
    return 1000.0 * (time.perf_counter() - t0) / iterations


def ppo_on_fixed_rollout(cuda_graph_ppo: bool, device: str, num_envs: int, num_steps: int | None = None,
                         desired_kl: float | None = None, capture_mode: str = "global"):
    """go1_flat's PPO (rsl-rl's, or GraphPPO) holding one rollout of the trivial env, from fixed seeds: two calls
    with the same arguments give the same network and the same rollout, whichever PPO."""
    from rsl_rl.algorithms import PPO

    from ftnet.registry import load_task

    cfg = dataclasses.replace(load_task("go1_flat").train, cuda_graph_ppo=cuda_graph_ppo,
                              cuda_graph_capture_mode=capture_mode).to_rsl_rl()
    cfg["multi_gpu"] = None
    if num_steps is not None:
        cfg["num_steps_per_env"] = num_steps
    if desired_kl is not None:
        cfg["algorithm"]["desired_kl"] = desired_kl
    torch.manual_seed(0)
    env = TrivialEnv(num_envs, device)
    alg = PPO.construct_algorithm(env.get_observations(), env, cfg, device)
    torch.manual_seed(1)
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(cfg["num_steps_per_env"]):
            obs, rewards, dones, extras = env.step(alg.act(obs))
            alg.process_env_step(obs, rewards, dones, extras)
        alg.compute_returns(obs)
    return alg


def _parameters(alg) -> torch.Tensor:
    """The actor's and the critic's parameters of a PPO, as one flat vector."""
    return torch.cat([p.detach().flatten() for p in (*alg.actor.parameters(), *alg.critic.parameters())])


def _max_rel_loss_diff(reference: dict, other: dict) -> float:
    """The largest relative difference between two updates' losses (each loss against the reference's)."""
    return max(abs(other[k] - reference[k]) / max(abs(reference[k]), 1e-8) for k in reference)


def compare_graph_ppo(device: str, updates: int = 3, num_envs: int = 4096, capture_mode: str = "global") -> dict:
    """GraphPPO against rsl-rl's PPO on the same rollout of the trivial env, ``updates`` updates with the same
    permutations: the largest relative difference of the losses and the largest parameter difference (a check that
    the recorded graph computes what rsl-rl computes; asserted on the CPU in tests/test_ppo.py). A failed capture
    returns ``captured: False`` and the error with what it arose from."""
    algs = [ppo_on_fixed_rollout(graph, device, num_envs, capture_mode=capture_mode) for graph in (False, True)]
    rel = 0.0
    for _ in range(updates):
        losses = []
        for alg in algs:
            torch.manual_seed(2)
            try:
                losses.append(alg.update())
            except RuntimeError as e:
                return {"capture_mode": capture_mode, "captured": False, "error": failure_text(e)}
        rel = max(rel, _max_rel_loss_diff(*losses))
    params = [_parameters(a) for a in algs]
    return {"max_rel_loss_diff": rel, "max_param_diff": float((params[1] - params[0]).abs().max()),
            "captured": bool(algs[1].use_cuda_graph and algs[1]._graph is not None), "capture_mode": capture_mode}


def compare_matmul_precision(device: str, precision: str = "high", updates: int = 3, num_envs: int = 4096) -> dict:
    """GraphPPO on the same rollout of the trivial env at float32 matmuls ("highest") and at ``precision`` (TF32 on
    CUDA with "high"), ``updates`` updates with the same permutations: the largest relative loss difference and the
    largest parameter difference (what TF32 changes in PPO's arithmetic; measured, not asserted)."""
    kept = torch.get_float32_matmul_precision()
    losses, params = [], []
    try:
        for prec in ("highest", precision):
            torch.set_float32_matmul_precision(prec)
            alg = ppo_on_fixed_rollout(True, device, num_envs)
            out = []
            for _ in range(updates):
                torch.manual_seed(2)
                out.append(alg.update())
            losses.append(out)
            params.append(_parameters(alg))
    finally:
        torch.set_float32_matmul_precision(kept)
    rel = max(_max_rel_loss_diff(a, b) for a, b in zip(*losses))
    return {"precision": precision, "updates": updates, "num_envs": num_envs, "max_rel_loss_diff": rel,
            "max_param_diff": float((params[1] - params[0]).abs().max())}


GRAPH_PPO_CAPTURE_MODES = ("thread_local", "relaxed")
"""The capture modes :func:`probe_graph_ppo` tries (each checked against rsl-rl) when torch's default, "global",
fails: a failure caused by another thread's CUDA call passes in "thread_local", one caused by an unsafe call that
does not touch the captured work (an allocation, a query) passes in "relaxed"."""

GRAPH_PPO_PROBE_STAGES = ("full step", "without Adam's step", "without gradient clipping", "without backward",
                          "without sampling actions")
"""What :func:`probe_graph_ppo` leaves out of GraphPPO's recorded mini-batch step, cumulatively, stage by stage."""


def _probe_stage(device: str, stage: int) -> dict:
    """Record GraphPPO's step with the first ``stage`` pieces of GRAPH_PPO_PROBE_STAGES[1:] replaced by no-ops
    (run in a fresh process: a failed CUDA graph capture leaves torch's default generator unusable)."""
    from ftnet.models import SyncFreeGaussian

    if stage >= 1:
        torch.optim.Adam.step = lambda self, *a, **k: None
    if stage >= 2:
        torch.nn.utils.clip_grad_norm_ = lambda *a, **k: None
    if stage >= 3:
        torch.Tensor.backward = lambda self, *a, **k: None
    if stage >= 4:
        SyncFreeGaussian.sample = lambda self: self._distribution.loc.detach()
    alg = ppo_on_fixed_rollout(True, device, 1024)
    alg._begin_update()  # what GraphPPO.update does before it records
    try:
        alg._capture()
        return {"stage": GRAPH_PPO_PROBE_STAGES[stage], "captured": True}
    except Exception as e:  # noqa: BLE001 - the probe reports whatever stopped the capture
        return {"stage": GRAPH_PPO_PROBE_STAGES[stage], "captured": False, "error": failure_text(e)}


def _in_subprocess(call: str) -> dict:
    """``call`` (an expression over this module returning a dict) evaluated in a fresh Python; its JSON result."""
    import subprocess
    import sys

    code = f"import json, ftnet.bench as b; print('@@' + json.dumps(b.{call}))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    for line in proc.stdout.splitlines():
        if line.startswith("@@"):
            return json.loads(line[2:])
    return {"error": (proc.stderr or proc.stdout)[-600:]}


def probe_graph_ppo(device: str) -> list[dict]:
    """After a failed capture: the full step checked in the other capture modes (GRAPH_PPO_CAPTURE_MODES); then
    which piece of GraphPPO's step stops the default capture, each stage in its own process, until one records
    (the last piece left out is then the culprit)."""
    results = []
    for mode in GRAPH_PPO_CAPTURE_MODES:
        results.append(_in_subprocess(f"compare_graph_ppo({device!r}, capture_mode={mode!r})"))
        print(f"GraphPPO capture probe: {json.dumps(results[-1])}", flush=True)
    for stage in range(1, len(GRAPH_PPO_PROBE_STAGES)):  # the full step already failed
        results.append(_in_subprocess(f"_probe_stage({device!r}, {stage})"))
        print(f"GraphPPO capture probe: {json.dumps(results[-1])}", flush=True)
        if results[-1].get("captured"):
            break
    return results


def _timed(fn, spent: dict, key: str, device: str):
    def timed(*args, **kwargs):
        _sync(device)
        t0 = time.perf_counter()
        result = fn(*args, **kwargs)
        _sync(device)
        spent[key] += time.perf_counter() - t0
        return result

    return timed


def _training_runner(env, task, task_name: str, device: str, cuda_graph_ppo: bool, capture_mode: str = "global",
                     cuda_graph_rollout: bool = False):
    """The bench's FTNetRunner on ``env``, after its warm-up iterations (the graphs' recordings: one, two with the
    recorded rollout, which collects the first iteration eagerly)."""
    from ftnet.runner import FTNetRunner

    train = dataclasses.replace(task.train, cuda_graph_ppo=cuda_graph_ppo, cuda_graph_capture_mode=capture_mode)
    runner = FTNetRunner(env, train.to_rsl_rl(), log_dir=None, device=device, task_name=task_name,
                         cuda_graph_rollout=cuda_graph_rollout)
    runner.learn(2 if cuda_graph_rollout else 1)
    return runner


def compare_rollout(task_name: str, device: str, num_envs: int = 1024) -> dict:
    """:func:`ftnet.rollout.compare_recorded_rollout` on a fresh env of the task (the default path's runner after
    one iteration): per step, the worlds in which the recorded rollout differs from the eager one, beside a second
    eager rollout."""
    from ftnet.env import Go1Env
    from ftnet.registry import load_task
    from ftnet.rollout import compare_recorded_rollout

    task = load_task(task_name)
    env = Go1Env(dataclasses.replace(task.env, num_envs=num_envs), device)
    runner = _training_runner(env, task, task_name, device, cuda_graph_ppo=True)
    try:
        return {"task": task_name, **compare_recorded_rollout(runner)}
    except RuntimeError as e:
        return {"task": task_name, "recorded": False, "error": failure_text(e)}


def _bench_training(env, task, task_name: str, device: str, iterations: int, cuda_graph_ppo: bool,
                    capture_mode: str = "global", cuda_graph_rollout: bool = False) -> dict:
    """``iterations`` timed FTNetRunner iterations on ``env`` (after the warm-up) and where their time goes."""
    runner = _training_runner(env, task, task_name, device, cuda_graph_ppo, capture_mode, cuda_graph_rollout)
    spent = {"update": 0.0, "adaptor": 0.0}
    for name, key in (("update", "update"), ("update_adaptor", "adaptor")):
        if hasattr(runner.alg, name):  # time it between two synchronisations (one pair per iteration)
            setattr(runner.alg, name, _timed(getattr(runner.alg, name), spent, key, device))
    _sync(device)
    t0 = time.perf_counter()
    runner.learn(iterations)
    _sync(device)
    total = time.perf_counter() - t0
    del runner
    return {"train_steps_per_s": iterations * task.train.num_steps_per_env * env.num_envs / total,
            "train_collect_s_per_iter": (total - spent["update"]) / iterations,
            "train_update_s_per_iter": (spent["update"] - spent["adaptor"]) / iterations,
            "train_adaptor_s_per_iter": spent["adaptor"] / iterations}


def compare_captured_step(task_name: str, device: str, num_envs: int = 1024, steps: int = 10) -> dict:
    """Three envs of the task from the same seed, two eager and one replaying its recorded step
    (``SimCfg.capture_env_step``), driven by the same random actions for ``steps`` steps, without observation
    noise and with fixed commands, so that random draws touch only worlds that reset. From the second step on,
    each step starts all three from the first env's state (every state tensor and the simulator's arrays,
    ``Go1Env.state_objects``), so differences cannot build up over steps. Per step, over the worlds that reset in
    none of them: the largest observation difference and relative reward difference (to the largest reward) of the
    recorded env against eager, the number of worlds where either exceeds DIFF_TOL, and the same for the second
    eager env against the first (the control: on the GPU one physics step need not be bit-reproducible, its
    contact sums use atomics, and a contact at its threshold can flip); worlds whose done flags differ. All exactly
    0 on the CPU (tests/test_bench.py). A recording bug shows as more differing worlds than the control's: a stale
    or misbound buffer touches every world, a flipped contact one world; the largest difference alone cannot tell
    the two apart, since one flipped contact moves an observation by up to its full range."""
    from ftnet.capture import PersistentState
    from ftnet.env import Go1Env
    from ftnet.registry import load_task

    task = load_task(task_name)
    envs = [Go1Env(dataclasses.replace(
        task.env, num_envs=num_envs, sim=dataclasses.replace(task.env.sim, capture_env_step=capture),
        observations=dataclasses.replace(task.env.observations, add_noise=False)), device)
        for capture in (False, False, True)]
    for e in envs:
        e.set_commands((0.35, 0.0, 0.0))
    g = torch.Generator(device=device).manual_seed(3)
    per_step = {k: [] for k in ("obs", "reward", "worlds", "control_obs", "control_reward", "control_worlds")}
    done_diff = 0
    kept = torch.ones(num_envs, dtype=torch.bool, device=device)

    def diffs(a, b, w):
        (oa, ra, _, _), (ob, rb, _, _) = a, b
        d_obs = torch.stack([(oa[k] - ob[k]).flatten(1).abs().amax(1) for k in oa.keys()]).amax(0) * w
        d_rew = (ra - rb).abs() * w / ra.abs().max().clamp(min=1e-6)
        worlds = int(((d_obs > DIFF_TOL) | (d_rew > DIFF_TOL)).sum())
        return float(d_obs.max()), float(d_rew.max()), worlds

    states = None
    for step in range(steps):
        a = 0.5 * torch.randn(num_envs, 12, device=device, generator=g)
        if step == 1:  # every state attribute exists after one step; the recorded env's are its graph's buffers
            states = [PersistentState(e.state_objects()) for e in envs[:2]] + [envs[2]._step_graph.state]
        if states:
            states[0].restore()  # the eager env rebinds its attributes: its current values into the buffers first
            common = states[0].snapshot()
            for state in states[1:]:
                state.load(common)
        eager, control, recorded = (e.step(a) for e in envs)
        for out in (control, recorded):
            kept &= ~(eager[2] | out[2])  # a world that reset drew new random numbers
            done_diff = max(done_diff, int((eager[2] != out[2]).sum()))
        for prefix, out in (("", recorded), ("control_", control)):
            obs, rew, worlds = diffs(eager, out, kept)
            per_step[prefix + "obs"].append(obs)
            per_step[prefix + "reward"].append(rew)
            per_step[prefix + "worlds"].append(worlds)
    recorded = envs[2]._step_graph is not None and envs[2]._step_graph.recorded
    del envs
    gc.collect()
    return {"task": task_name, "num_envs": num_envs, "steps": steps, "recorded": recorded,
            "worlds_compared": int(kept.sum()), "max_obs_diff": max(per_step["obs"]),
            "max_rel_reward_diff": max(per_step["reward"]), "max_done_mismatch": done_diff,
            "control_max_obs_diff": max(per_step["control_obs"]),
            "control_max_rel_reward_diff": max(per_step["control_reward"]),
            "per_step": per_step, "rng": compare_graph_rng(device)}


def compare_graph_rng(device: str, replays: int = 3) -> dict:
    """Random draws from a torch generator inside a recorded step (ftnet.capture.StepGraph): whether each replay
    draws new numbers, and whether they are the numbers eager code draws from the same seed."""
    from types import SimpleNamespace

    from ftnet.capture import PersistentState, StepGraph

    gen = torch.Generator(device=device).manual_seed(11)
    o = SimpleNamespace(x=torch.zeros(4096, device=device))

    def draw():
        o.x = torch.rand(4096, device=device, generator=gen)
        return o.x

    graph = StepGraph(draw, PersistentState([o]), torch.device(device), generators=(gen,))
    graph.record()
    got = torch.stack([graph.replay().clone() for _ in range(replays)])
    ref = torch.Generator(device=device).manual_seed(11)
    want = torch.stack([torch.rand(4096, device=device, generator=ref) for _ in range(replays)])
    return {"replays_distinct": bool((got[1:] != got[:-1]).any(dim=1).all()),
            "mean": float(got.mean()), "matches_eager": bool(torch.equal(got, want))}


def bench_task(task_name: str, num_envs: int, device: str, steps: int, train_iterations: int,
               cuda_graph_ppo: bool = False, capture_env_step: bool = False, capture_mode: str = "global",
               sim: tuple[str, ...] = (), profile_iterations: int = 0, cuda_graph_rollout: bool = False) -> dict:
    from ftnet.cli import field_overrides
    from ftnet.env import Go1Env
    from ftnet.registry import load_task

    task = load_task(task_name)
    sim_cfg = field_overrides(dataclasses.replace(task.env.sim, capture_env_step=capture_env_step), list(sim), "--sim")
    task = dataclasses.replace(task, env=dataclasses.replace(task.env, sim=sim_cfg))
    cfg = dataclasses.replace(task.env, num_envs=num_envs)
    t0 = time.perf_counter()
    env = Go1Env(cfg, device)
    _sync(device)
    setup_s = time.perf_counter() - t0
    g = torch.Generator(device=device).manual_seed(0)
    actions = [torch.randn(num_envs, 12, device=device, generator=g) * 0.5 for _ in range(8)]
    targets = [env.default_dof_pos + 0.25 * a for a in actions]

    k = [0]

    def physics() -> None:
        env.sim.ctrl.copy_(targets[k[0] % 8])
        env.sim.step()
        k[0] += 1

    def env_step() -> None:
        env.step(actions[k[0] % 8])
        k[0] += 1

    _rate(physics, 10, num_envs, device)  # warm-up
    row = {"task": task_name, "num_envs": num_envs, "device": device, "setup_s": setup_s,
           "nconmax": sim_cfg.nconmax, "njmax": sim_cfg.njmax,
           "compile_s": env.sim.compile_time_s}
    row["physics_steps_per_s"] = _rate(physics, steps, num_envs, device)
    env.reset(torch.ones(num_envs, dtype=torch.bool, device=device))
    env.capture_step = False
    _rate(env_step, 10, num_envs, device)
    row["env_steps_per_s"] = _rate(env_step, steps, num_envs, device)
    row["env_over_physics"] = row["env_steps_per_s"] / row["physics_steps_per_s"]
    if capture_env_step:  # the same env replaying its recorded step (recorded in the warm-up)
        env.capture_step = True
        t0 = time.perf_counter()
        _rate(env_step, 10, num_envs, device)
        row["env_record_s"] = time.perf_counter() - t0  # the recording and the first 10 steps
        row["env_captured_steps_per_s"] = _rate(env_step, steps, num_envs, device)
        row["env_captured_over_physics"] = row["env_captured_steps_per_s"] / row["physics_steps_per_s"]
    if train_iterations > 0:
        if cuda_graph_ppo:  # rsl-rl's own update first, on the same env: the two training rates side by side
            stock = _bench_training(env, task, task_name, device, train_iterations, False)
            row.update({k.replace("train_", "train_stock_", 1): v for k, v in stock.items()})
        row.update(_bench_training(env, task, task_name, device, train_iterations, cuda_graph_ppo, capture_mode))
        row["train_over_physics"] = row["train_steps_per_s"] / row["physics_steps_per_s"]
        if cuda_graph_rollout:  # the same, each iteration's collection one recorded graph (ftnet.rollout)
            rec = _bench_training(env, task, task_name, device, train_iterations, cuda_graph_ppo, capture_mode, True)
            row.update({k.replace("train_", "train_rollout_", 1): v for k, v in rec.items()})
            row["train_rollout_over_physics"] = row["train_rollout_steps_per_s"] / row["physics_steps_per_s"]
    if profile_iterations > 0:  # the same runner's path under the profiler (ftnet.profiling)
        from ftnet.profiling import profile_runner

        runner = _training_runner(env, task, task_name, device, cuda_graph_ppo, capture_mode)
        row["profile"] = profile_runner(runner, device, profile_iterations)
        del runner
    row["gpu_mem_gb"] = _gpu_mem_gb(device)
    del env
    gc.collect()
    if device.startswith("cuda"):
        torch.cuda.empty_cache()
    return row


TRAIN_PY = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "train.py")


def bench_concurrent(task_name: str, num_envs: int, device: str, iterations: int, runs: int,
                     train_args: tuple[str, ...] = ()) -> dict:
    """``runs`` trainings of ``task_name`` side by side, each its own ``train.py`` process on ``device`` (a seed
    each, no checkpoints but the last, no adaptor phase): the steps per second they make together."""
    with tempfile.TemporaryDirectory(prefix="ftnet_concurrent_") as logdir:
        procs = []
        for i in range(runs):
            cmd = [sys.executable, TRAIN_PY, "--task", task_name, "--num_envs", str(num_envs), "--device", device,
                   "--max_iterations", str(iterations), "--seed", str(i + 1), "--logdir", logdir, "--run_name",
                   f"c{runs}_{i}", "--save_interval", str(10 ** 9), "--adaptor_iterations", "0", *train_args]
            procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                          env={**os.environ, "OMP_NUM_THREADS": "1"}))
        t0 = time.perf_counter()
        logs = [pr.communicate()[0] for pr in procs]
        wall = time.perf_counter() - t0
        failed = [(i, pr.returncode) for i, pr in enumerate(procs) if pr.returncode != 0]
        if failed:
            i, rc = failed[0]
            raise RuntimeError(f"concurrent run {i} of {runs} exited {rc}: {logs[i][-800:]}")
        summaries = []
        for i in range(runs):
            (path,) = glob.glob(os.path.join(logdir, "*", f"*_c{runs}_{i}", "summary.json"))
            with open(path) as f:
                summaries.append(json.load(f))
    steps = [s["env_steps"] for s in summaries]
    learn = [s["learn_time_s"] for s in summaries]
    return {"task": task_name, "num_envs": num_envs, "runs": runs, "iterations": iterations,
            "aggregate_steps_per_s": sum(steps) / max(learn),
            "per_run_steps_per_s": [s["steps_per_s"] for s in summaries],
            "learn_time_s": learn, "wall_time_s": wall, "path": summaries[0]["path"]}


def row_path(cuda_graph_ppo: bool, capture_env_step: bool) -> str:
    """A row's ``"path"``: "default" with both graphs (train.py's default on CUDA), "eager" with neither."""
    return "default" if cuda_graph_ppo and capture_env_step else "partial" if cuda_graph_ppo or capture_env_step \
        else "eager"


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="*", default=["go1_flat", "go1_ft"], help="tasks to time (none: only the PPO loop)")
    p.add_argument("--num_envs", nargs="+", type=int, default=[1024, 4096, 8192])
    p.add_argument("--steps", type=int, default=200, help="timed policy steps per measurement")
    p.add_argument("--train_iterations", type=int, default=0, help="timed rsl-rl iterations (0: skip)")
    p.add_argument("--ppo_only_iterations", type=int, default=0,
                   help="also time the PPO loop alone with a trivial env, per world count (0: skip)")
    p.add_argument("--cuda_graph_ppo", action="store_true",
                   help="PPO's mini-batch step as a CUDA graph (ftnet.ppo.GraphPPO) in the training rows and the PPO "
                        "loop; rsl-rl's own update is timed beside it in the PPO loop")
    p.add_argument("--capture_env_step", action="store_true",
                   help="also time env.step() replaying its recorded torch part (SimCfg.capture_env_step), check it "
                        "against the eager step, and run the training rows with it")
    p.add_argument("--sim", action="append", default=[], metavar="FIELD=VALUE",
                   help="set a SimCfg field of every task (repeatable), e.g. --sim nconmax=16 --sim njmax=64 "
                        "(sizes from scripts/scene_sizes.py)")
    p.add_argument("--cuda_graph_rollout", action="store_true",
                   help="also time the training rows with each iteration's collection as one recorded graph "
                        "(ftnet.rollout), after checking it against the eager rollout")
    p.add_argument("--profile_iterations", type=int, default=0, metavar="N",
                   help="also run N training iterations under torch.profiler and write, per row, where the GPU time "
                        "goes (ftnet.profiling: per phase busy / idle, physics / matmul / torch kernels, the top "
                        "kernels); 0: skip")
    p.add_argument("--concurrent", nargs="*", type=int, default=[], metavar="K",
                   help="also time K trainings side by side (train.py processes) of the first task and world count, "
                        "for each K given, e.g. 1 2 3 4")
    p.add_argument("--concurrent_iterations", type=int, default=50, help="iterations of each concurrent training")
    p.add_argument("--matmul_precision", nargs="+", default=["highest"], choices=("highest", "high", "medium"),
                   help="float32 matmul precision(s) of the PPO loop and training rows (TrainCfg.matmul_precision; "
                        "'high': TF32 on CUDA); with several, those rows are timed for each, and GraphPPO's losses "
                        "at each are compared with float32's on one rollout")
    p.add_argument("--no_cuda_graph", action="store_true",
                   help="on CUDA, time the eager path only (neither graph; the default times both, eager beside)")
    p.add_argument("--device", default=None)
    p.add_argument("--json", default=None, help="write the results here")
    args = p.parse_args(argv)
    args.capture_mode = "global"  # GraphPPO's capture_error_mode: another only if the default fails and it passes
    args.extra_checks = {}
    device = args.device or ("cuda:0" if torch.cuda.is_available() else "cpu")
    if device == "cpu":
        torch.set_num_threads(1)
    card = card_name(device)
    if args.no_cuda_graph:
        args.cuda_graph_ppo = args.capture_env_step = False
    elif device.startswith("cuda"):  # train.py's default path on CUDA
        args.cuda_graph_ppo = args.capture_env_step = True
    ppo = {}  # the PPO loop alone first: the cheapest figures, kept if the run is cut short
    check = None
    checks: dict = {}
    if args.cuda_graph_ppo:
        # in a fresh process: a failed capture would leave this one's default CUDA generator unusable
        check = _in_subprocess(f"compare_graph_ppo({device!r})") if device.startswith("cuda") else \
            compare_graph_ppo(device, num_envs=64)
        print(f"GraphPPO vs rsl-rl's PPO, 3 updates on one rollout: {json.dumps(check)}", flush=True)
        if device.startswith("cuda") and not check.get("captured"):
            check["probe"] = probe_graph_ppo(device)
            passed = [c["capture_mode"] for c in check["probe"] if c.get("captured")
                      and c.get("capture_mode") and c["max_rel_loss_diff"] < 0.01]
            if passed:  # time GraphPPO recorded in the first mode that passed its check
                args.capture_mode = check["capture_mode_used"] = passed[0]
                print(f"GraphPPO recorded in capture mode {passed[0]!r}: the rows below use it", flush=True)
            else:
                args.cuda_graph_ppo = False  # GraphPPO would only run eagerly: time rsl-rl's update alone
                print("GraphPPO's capture failed: the rows below time rsl-rl's own update", flush=True)
        _write(args, card, [], check)
    if args.capture_env_step:
        for task in args.tasks:  # on CUDA in a fresh process, as for GraphPPO
            checks[task] = _in_subprocess(f"compare_captured_step({task!r}, {device!r})") \
                if device.startswith("cuda") else compare_captured_step(task, device, num_envs=16)
            print(f"recorded env step vs eager, {task}: {json.dumps(checks[task])}", flush=True)
            _write(args, card, [], check, checks)
        if not all(c.get("recorded") for c in checks.values()):
            args.capture_env_step = False  # the recording failed: time the eager step only
            print("recording env.step failed: the rows below time the eager step", flush=True)
    if args.cuda_graph_rollout:
        rollout_checks = args.extra_checks.setdefault("recorded_rollout_vs_eager", {})
        for task in args.tasks:
            rollout_checks[task] = _in_subprocess(f"compare_rollout({task!r}, {device!r})") \
                if device.startswith("cuda") else compare_rollout(task, device, num_envs=4)
            print(f"recorded rollout vs eager, {task}: {json.dumps(rollout_checks[task])}", flush=True)
        if not all(c.get("recorded") for c in rollout_checks.values()):
            args.cuda_graph_rollout = False
            print("recording the rollout failed: no recorded-rollout rows", flush=True)
    for prec in args.matmul_precision[1:] if args.cuda_graph_ppo else ():
        precision_checks = args.extra_checks.setdefault("matmul_precision_vs_highest", {})
        precision_checks[prec] = compare_matmul_precision(device, prec,
                                                          num_envs=4096 if device.startswith("cuda") else 16)
        print(f"GraphPPO at matmul precision {prec!r} vs 'highest': {json.dumps(precision_checks[prec])}",
              flush=True)
    kept_precision = torch.get_float32_matmul_precision()
    for prec in args.matmul_precision:
        torch.set_float32_matmul_precision(prec)
        if args.ppo_only_iterations > 0:
            for n in args.num_envs:
                ppo[prec, n] = {"ppo_only_ms_per_iter": bench_ppo_only(n, device, args.ppo_only_iterations,
                                                                       args.cuda_graph_ppo, args.capture_mode)}
                line = (f"PPO loop alone, trivial env, {n} worlds, matmul precision {prec}: "
                        f"{ppo[prec, n]['ppo_only_ms_per_iter']:.1f} ms per iteration")
                if args.cuda_graph_ppo:
                    ppo[prec, n]["ppo_only_stock_ms_per_iter"] = bench_ppo_only(n, device, args.ppo_only_iterations)
                    line += f" (CUDA graph; rsl-rl's own update: {ppo[prec, n]['ppo_only_stock_ms_per_iter']:.1f})"
                print(line, flush=True)
    rows = []
    print(f"{'task':<16}{'envs':>7}{'physics/s':>13}{'env/s':>13}{'env/phys':>10}{'train/s':>13}{'mem GB':>8}"
          f"{'compile s':>11}")
    for prec, task, n in ((p_, t, n) for p_ in args.matmul_precision for t in args.tasks for n in args.num_envs):
        torch.set_float32_matmul_precision(prec)
        r = bench_task(task, n, device, args.steps, args.train_iterations, args.cuda_graph_ppo,
                       args.capture_env_step, args.capture_mode, tuple(args.sim), args.profile_iterations,
                       args.cuda_graph_rollout)
        r.update(ppo.get((prec, n), {}), cuda_graph_ppo=args.cuda_graph_ppo,
                 capture_env_step=args.capture_env_step, matmul_precision=prec,
                 path=row_path(args.cuda_graph_ppo, args.capture_env_step))
        rows.append(r)
        train = f"{r['train_steps_per_s']:>13.0f}" if "train_steps_per_s" in r else f"{'-':>13}"
        mem = f"{r['gpu_mem_gb']:>8.1f}" if r["gpu_mem_gb"] is not None else f"{'-':>8}"
        print(f"{task:<16}{n:>7}{r['physics_steps_per_s']:>13.0f}{r['env_steps_per_s']:>13.0f}"
              f"{r['env_over_physics']:>10.2f}{train}{mem}{r['compile_s']:>11.1f}", flush=True)
        if "env_captured_steps_per_s" in r:
            print(f"  env.step replaying its recorded step: {r['env_captured_steps_per_s']:.0f} steps/s "
                  f"({r['env_captured_over_physics']:.2f} of physics; recording + 10 steps {r['env_record_s']:.1f} s)",
                  flush=True)
        if "train_steps_per_s" in r:
            print(f"  per iteration: collect {r['train_collect_s_per_iter']:.3f} s, PPO update "
                  f"{r['train_update_s_per_iter']:.3f} s, adaptor {r['train_adaptor_s_per_iter']:.3f} s",
                  flush=True)
        if "train_stock_steps_per_s" in r:
            print(f"  rsl-rl's own update on the same env: {r['train_stock_steps_per_s']:.0f} steps/s, PPO update "
                  f"{r['train_stock_update_s_per_iter']:.3f} s per iteration", flush=True)
        if "train_rollout_steps_per_s" in r:
            print(f"  recorded rollout: {r['train_rollout_steps_per_s']:.0f} steps/s ({r['train_rollout_over_physics']:.2f}"
                  f" of physics), collect {r['train_rollout_collect_s_per_iter']:.3f} s per iteration", flush=True)
        if "profile" in r:
            for phase, f in r["profile"]["phases"].items():
                busy = f"busy {f['busy_s']:.4f} s, idle {f['idle_share']:.0%}, " if f["busy_s"] is not None else ""
                print(f"  profile {phase}: {f['wall_s']:.4f} s per iteration, {busy}"
                      f"{json.dumps({k: round(v, 4) for k, v in f['by_kind_s'].items()})}", flush=True)
        _write(args, card, rows, check, checks)
    torch.set_float32_matmul_precision(kept_precision)
    concurrent = []
    flags = (("--no_cuda_graph",) if args.no_cuda_graph else ()) + tuple(f"--sim={x}" for x in args.sim) + (
        "--matmul_precision", args.matmul_precision[0])
    for k in args.concurrent if args.tasks else ():
        concurrent.append(bench_concurrent(args.tasks[0], args.num_envs[0], device, args.concurrent_iterations, k,
                                           flags))
        c = concurrent[-1]
        print(f"{k} training(s) of {c['task']} side by side, {c['num_envs']} worlds each: "
              f"{c['aggregate_steps_per_s']:.0f} steps/s together", flush=True)
        _write(args, card, rows, check, checks, concurrent)
    if not args.tasks:  # the PPO loop alone: one row per world count
        rows = [{"task": None, "num_envs": n, "device": device, **r, "cuda_graph_ppo": args.cuda_graph_ppo,
                 "matmul_precision": prec, "path": row_path(args.cuda_graph_ppo, args.capture_env_step)}
                for (prec, n), r in ppo.items()]
    return _write(args, card, rows, check, checks, concurrent)


def _write(args, card: str, rows: list[dict], check: dict | None = None, checks: dict | None = None,
           concurrent: list[dict] | None = None) -> dict:
    """The JSON so far (written after every row: a run cut short keeps what it measured)."""
    out = {"card": card, "date": date.today().isoformat(), "steps": args.steps, "rows": rows}
    if check is not None:
        out["graph_ppo_vs_rsl_rl"] = check
    if checks:
        out["captured_step_vs_eager"] = checks
    out.update(getattr(args, "extra_checks", {}))  # the recorded rollout's and TF32's checks
    if concurrent:
        out["concurrent"] = concurrent
    write_json(args.json, out)
    return out


if __name__ == "__main__":
    main()
