"""The recorded env step (ftnet.capture): state kept in fixed buffers, replays equal to eager code, and what a
recording refuses. On the CPU the recording is the aten-op replay that stands in for a CUDA graph."""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import pytest
import torch

from ftnet.capture import PersistentState, StepGraph


def test_restore_keeps_buffers_and_reads_values_before_writing():
    o = SimpleNamespace(a=torch.tensor([1.0]), b=torch.tensor([2.0]))
    buf_a, buf_b = o.a, o.b
    o.a = o.b  # a takes b's value of this step ...
    o.b = o.b + 10.0  # ... before b gets a new one
    state = PersistentState([SimpleNamespace(), None])
    assert len(state) == 0
    state = PersistentState([SimpleNamespace(a=buf_a, b=buf_b)])
    holder = state._slots[0][0]
    holder.a, holder.b = o.a, o.b
    assert state.restore() == 2
    assert holder.a is buf_a and holder.b is buf_b
    assert holder.a.item() == 2.0 and holder.b.item() == 12.0


def test_restore_refuses_a_changed_shape():
    o = SimpleNamespace(x=torch.zeros(3))
    state = PersistentState([o])
    o.x = torch.zeros(4)
    with pytest.raises(RuntimeError, match="changed from"):
        state.restore()


def test_broadcast_views_are_not_state():
    o = SimpleNamespace(g=torch.tensor([0.0, 0.0, -1.0]).expand(5, 3), x=torch.zeros(5))
    assert [name for _, name, _ in PersistentState([o])._slots] == ["x"]


def _counter():
    o = SimpleNamespace(x=torch.zeros(2))

    def step():
        o.x = o.x + 1.0
        return o.x * 2.0

    return o, step


def test_replays_carry_state_from_step_to_step():
    o, step = _counter()
    graph = StepGraph(step, PersistentState([o]), torch.device("cpu"))
    graph.record()
    assert o.x.tolist() == [0.0, 0.0]  # the recording's own run is undone
    outs = [graph.replay().tolist() for _ in range(3)]
    assert outs == [[2.0, 2.0], [4.0, 4.0], [6.0, 6.0]]
    assert o.x.tolist() == [3.0, 3.0]


def test_without_persistent_state_a_replay_rereads_the_recorded_tensor():
    """The failure PersistentState prevents: a rebound attribute is never seen by the graph again."""
    o, step = _counter()
    graph = StepGraph(step, PersistentState([]), torch.device("cpu"))
    graph.record()
    assert [graph.replay().tolist() for _ in range(3)] == [[2.0, 2.0]] * 3


def test_eager_rebinding_between_replays_is_seen():
    o, step = _counter()
    graph = StepGraph(step, PersistentState([o]), torch.device("cpu"))
    graph.record()
    graph.replay()
    o.x = torch.full((2,), 10.0)  # e.g. rsl-rl's random initial episode lengths
    assert graph.replay().tolist() == [22.0, 22.0]


def test_random_draws_match_the_eager_sequence():
    gen = torch.Generator().manual_seed(5)
    o = SimpleNamespace(x=torch.zeros(3))

    def step():
        o.x = o.x + torch.rand(3, generator=gen)
        return o.x

    graph = StepGraph(step, PersistentState([o]), torch.device("cpu"), generators=(gen,))
    graph.record()
    replayed = [graph.replay().clone() for _ in range(3)]
    ref = torch.Generator().manual_seed(5)
    expected = torch.cumsum(torch.stack([torch.rand(3, generator=ref) for _ in range(3)]), dim=0)
    torch.testing.assert_close(torch.stack(replayed), expected, rtol=0, atol=1e-6)


@pytest.mark.parametrize("body, why", [
    (lambda t: t * 2 if t.sum() > 0 else t, "on the host"),
    (lambda t: t[t > 0], "boolean mask"),
    (lambda t: torch.nonzero(t), "data-dependent"),
    # rsl-rl's action sampling: torch.normal checks std >= 0 on the host (what stopped GraphPPO's CUDA capture)
    (lambda t: torch.distributions.Normal(t, t, validate_args=False).sample(), "std.min"),
])
def test_recording_refuses_what_a_cuda_graph_cannot_hold(body, why):
    t = torch.ones(4)
    graph = StepGraph(lambda: body(t), PersistentState([]), torch.device("cpu"))
    with pytest.raises(RuntimeError, match=why):
        graph.record()


def test_recorded_go1_ft_step_equals_the_eager_one(ft_task):
    """Faults, terrain, randomisation, resets (1 s episodes) and a mid-run command change: a go1_ft env that
    replays its recorded step gives bit-identical observations, rewards, dones and logs to an eager one."""
    from ftnet.envs.env import Go1Env

    def make(capture: bool) -> Go1Env:
        cfg = dataclasses.replace(
            ft_task.env, num_envs=3,
            sim=dataclasses.replace(ft_task.env.sim, capture_env_step=capture),
            termination=dataclasses.replace(ft_task.env.termination, episode_length_s=1.0))
        return Go1Env(cfg, "cpu")

    eager, captured = make(False), make(True)
    gen = torch.Generator().manual_seed(0)
    for i in range(70):
        if i == 40:  # fixed commands are a Python-side choice: the captured env records its step again
            for e in (eager, captured):
                e.set_commands((0.35, 0.0, 0.0))
        a = 0.5 * torch.randn(3, 12, generator=gen)
        (oa, ra, da, ea), (ob, rb, db, eb) = eager.step(a), captured.step(a)
        for k in oa.keys():
            assert torch.equal(oa[k], ob[k]), (i, k)
        assert torch.equal(ra, rb) and torch.equal(da, db) and torch.equal(ea["time_outs"], eb["time_outs"]), i
        assert all(torch.equal(ea["log"][k], eb["log"][k]) for k in ea["log"]), i
    assert captured._step_graph.recorded
    # episodes of 50 steps: every world was reset at least once, and the recorded env kept its buffers
    assert int(captured.episode_length_buf.max()) < 70
    assert captured.episode_length_buf is captured._step_graph.state._slots[
        [n for _, n, _ in captured._step_graph.state._slots].index("episode_length_buf")][2]


def test_outputs_are_copies(ft_flat_env):
    """rsl-rl keeps the observation it acted on until after the next step: a replay must not overwrite it."""
    env = ft_flat_env
    env.capture_step = True
    try:
        first = env.step(torch.zeros(2, 12))[0]
        second = env.step(torch.zeros(2, 12))[0]  # records the step, then replays it
        kept = second["policy"].clone()
        env.step(torch.full((2, 12), 0.5))
        assert torch.equal(second["policy"], kept)
        assert first["policy"].data_ptr() != second["policy"].data_ptr()
    finally:
        env.capture_step, env._step_graph = False, None


def test_a_failed_recording_leaves_the_state_as_it_was():
    o = SimpleNamespace(x=torch.zeros(2))
    buf = o.x

    def step():
        o.x = o.x + 1.0
        return o.x if bool(o.x.sum() > 0) else -o.x  # a host read: refused while recording

    graph = StepGraph(step, PersistentState([o]), torch.device("cpu"))
    with pytest.raises(RuntimeError, match="on the host"):
        graph.record()
    assert not graph.recorded and o.x is buf and o.x.tolist() == [0.0, 0.0]


def test_failure_text_names_the_first_error():
    """A failed CUDA capture raises cudaErrorStreamCaptureInvalidated on leaving torch.cuda.graph, while the
    error that invalidated it is that exception's __context__: both must be reported, the first last."""
    from ftnet.capture import failure_text

    try:
        try:
            raise ValueError("operation not permitted when stream is capturing")
        except ValueError:
            raise RuntimeError("operation failed due to a previous error during capture")
    except RuntimeError as e:
        text = failure_text(e)
    first, second = text.split(" | arose from: ")
    assert first.startswith("RuntimeError: operation failed") and "test_capture.py" in first
    assert second.startswith("ValueError: operation not permitted")
