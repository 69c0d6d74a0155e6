"""The recorded rollout (ftnet.learning.rollout) trains exactly as rsl-rl's loop does, on the CPU stand-in of the graph.

On the CPU the recording replays the same aten ops (and warp's physics in its place) on the same tensors, with the
same generators, so a training with it must be bit-for-bit the training without it; on a card the bench counts
the worlds that differ (``compare_recorded_rollout``) beside two eager rollouts."""

from __future__ import annotations

import contextlib
import dataclasses
import io

import pytest
import torch

from ftnet import capture
from ftnet.envs.env import Go1Env
from ftnet.registry import load_task
from ftnet.learning.rollout import RecordedRollout, compare_recorded_rollout
from ftnet.learning.runner import FTNetRunner


def _runner(recorded: bool, log_dir=None, task_name: str = "go1_ft", **train):
    task = load_task(task_name)
    torch.manual_seed(0)
    env = Go1Env(dataclasses.replace(task.env, num_envs=4, seed=3), "cpu")
    cfg = dataclasses.replace(task.train, cuda_graph_ppo=True, **train).to_rsl_rl()
    with contextlib.redirect_stdout(io.StringIO()):
        return FTNetRunner(env, cfg, log_dir=log_dir, device="cpu", task_name=task.name, cuda_graph_rollout=recorded)


def _scalars(run_dir) -> dict:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    acc.Reload()
    return {tag: [(e.step, e.value) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]
            if not tag.startswith("Perf/") and not tag.endswith("/time")}  # timings differ


def test_recorded_rollout_trains_as_rsl_rl_bit_for_bit(tmp_path):
    """go1_ft (faults, terrain, E_theta and the concurrent E_phi) for 3 iterations with TensorBoard logs: the
    first collected eagerly, the second recorded and replayed, the third replayed. Parameters, the simulator's
    state, the logger's per-world episode sums and every logged scalar (the episode terms come from the replay's
    refilled logs) equal those of rsl-rl's own loop."""
    runs = {}
    for recorded in (False, True):
        r = _runner(recorded, log_dir=str(tmp_path / str(recorded)))
        with contextlib.redirect_stdout(io.StringIO()):
            r.learn(3)
        runs[recorded] = r
        if recorded:
            assert r._recorded_rollout.graph is not None and r._recorded_rollout.graph.recorded
    eager, rec = runs[False], runs[True]
    for p, q in zip(eager.alg.actor.parameters(), rec.alg.actor.parameters()):
        assert torch.equal(p, q)
    assert torch.equal(eager.env.sim.qpos, rec.env.sim.qpos)
    assert torch.equal(eager.logger.last_reward, rec.logger.last_reward)
    assert torch.equal(eager.logger.cur_reward_sum, rec.logger.cur_reward_sum)
    a, b = _scalars(tmp_path / "False"), _scalars(tmp_path / "True")
    assert set(a) == set(b) and any(t.startswith("Episode_Reward/") for t in a)
    assert a == b


def test_the_check_finds_no_difference_on_the_cpu_and_catches_a_recording_without_physics(monkeypatch):
    """compare_recorded_rollout from one state: 0 differing worlds at every step for the recording and the control;
    a recording that leaves the physics out (warp's step run once while recording, not replayed) is caught: the
    replayed rollout's worlds differ from the second step on."""
    r = _runner(True)
    with contextlib.redirect_stdout(io.StringIO()):
        r.learn(1)
    ok = compare_recorded_rollout(r)
    assert ok["recorded"] and ok["worlds"] == ok["control_worlds"] == [0] * 24
    broken = _runner(True)
    with contextlib.redirect_stdout(io.StringIO()):
        broken.learn(1)
    monkeypatch.setattr(capture, "external", lambda fn: fn())  # runs, but is not part of the recording
    bad = compare_recorded_rollout(broken)
    assert bad["control_worlds"] == [0] * 24
    assert bad["worlds"][0] == 0 and all(n > 0 for n in bad["worlds"][1:])


def test_what_a_recording_cannot_hold_is_refused():
    """A latent that changes every iteration ("schedule") and rsl-rl's per-step NaN check (a host read) are
    refused with a reason."""
    with pytest.raises(ValueError, match="schedule"):
        RecordedRollout(_runner(True, adaptor=dataclasses.replace(load_task("go1_ft").train.adaptor,
                                                                     rollout_latent="schedule")))
    with pytest.raises(ValueError, match="check_for_nan"):
        RecordedRollout(_runner(True, check_for_nan=True))
