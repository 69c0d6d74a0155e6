"""The torch part of an env step recorded once and replayed: one launch instead of some hundreds.

After the physics graph, ``Go1Env.step`` runs several hundred small torch kernels (state refresh, terminations,
the Table I rewards, masked resets, commands, faults, observations): eagerly 2.5 of the 9.2 ms of a go1_ft step
at 4096 worlds on an H100, 1.6 ms replayed as one CUDA graph (docs/benchmarks.md).

A recorded graph replays the same kernels on the same memory with the Python values of the recording baked in.
The env code, however, *rebinds* its state (``self.x = torch.where(...)``): a graph recorded from it would read,
at every replay, the tensor ``self.x`` was bound to while recording, never the new value. :class:`PersistentState`
fixes that without changing the env's code: it keeps every tensor attribute of the env and its parts in one
buffer for good. :meth:`PersistentState.restore` copies values that were rebound into the buffers the attributes
had and binds the attributes back to them; called at the end of the recorded function it is part of the graph, so
each replay reads step t's state from the buffers it wrote at step t-1.

:class:`StepGraph` records a function as a CUDA graph on CUDA. On the CPU it records the function's aten ops
(a ``TorchDispatchMode``) and replays them on the same tensors, Python values baked in, as a CUDA graph would;
so the CPU tests run a recorded env against the eager one. Recording refuses what a CUDA graph cannot hold:
host synchronisation (``.item()``, ``bool(tensor)``) and data-dependent shapes (``nonzero``, boolean indexing).
"""

from __future__ import annotations

import contextlib
import gc
import traceback
from typing import Any, Callable, Iterator

import torch
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils._pytree import tree_flatten, tree_map

aten = torch.ops.aten

_REFUSED = {
    aten._local_scalar_dense.default: "reads a device value on the host (.item(), bool(), int() of a tensor)",
    aten.nonzero.default: "has a data-dependent shape (nonzero)",
    aten.masked_select.default: "has a data-dependent shape (masked_select)",
    aten.unique_dim.default: "has a data-dependent shape (unique)",
    aten._unique2.default: "has a data-dependent shape (unique)",
    # torch.normal with a tensor std (Normal.sample) checks std >= 0 by reading std.min() on the host inside its
    # kernel, below what this recorder sees: it stopped GraphPPO's CUDA capture on an H200
    aten.normal.Tensor_Tensor: "reads std.min() on the host to check std >= 0 (torch.normal with a tensor std)",
    aten.normal.float_Tensor: "reads std.min() on the host to check std >= 0 (torch.normal with a tensor std)",
}


class GraphCaptureError(RuntimeError):
    """A CUDA graph capture failed (GraphPPO's mini-batch step or the recorded env step). Torch's CUDA generator
    stays in capture mode after one, so the eager code cannot run in the same process: ``train.py`` starts itself
    again with ``--no_cuda_graph`` when the graphs were its default, not asked for."""


@contextlib.contextmanager
def cuda_graph_capture(graph: "torch.cuda.CUDAGraph", capture_error_mode: str = "global") -> Iterator[None]:
    """``torch.cuda.graph(graph)`` with Python's cyclic garbage collector paused while recording: torch collects
    before the capture begins, but a collection that starts inside it can free objects of other libraries (a warp
    array or module, whose ``cudaFree`` / module unload is not allowed during a capture and invalidates it;
    mujoco_warp issue 425 shows warp's module unload failing that way)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        with torch.cuda.graph(graph, capture_error_mode=capture_error_mode):
            yield
    finally:
        if was_enabled:
            gc.enable()


def failure_text(e: BaseException, limit: int = 1200) -> str:
    """``e`` with the exceptions it arose from (a failed capture's first error is usually the ``__context__`` of
    the ``cudaErrorStreamCaptureInvalidated`` raised on leaving ``torch.cuda.graph``), and where each was raised."""
    parts = []
    seen = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        frames = traceback.extract_tb(e.__traceback__)[-3:]
        where = " <- ".join(f"{f.filename.rsplit('/', 2)[-1]}:{f.lineno} {f.name}" for f in reversed(frames))
        parts.append(f"{type(e).__name__}: {str(e).strip()[:400]} [at {where}]")
        e = e.__cause__ or e.__context__
    return " | arose from: ".join(parts)[:limit]


class PersistentState:
    """The tensor attributes of ``objects`` (None entries skipped), each held in one buffer for good.

    Taken when every attribute the recorded code reads exists (after one eager step). Attributes bound to
    something else later (by the recorded code, or eagerly between replays) go back into their buffer on
    :meth:`restore`. Broadcast views (``expand``, stride 0) are constants, not state, and are left out. Views of
    the simulator's arrays are never rebound; they are in so that :meth:`snapshot` and :meth:`load` cover the
    physics state a recording's warm-up steps write.
    """

    def __init__(self, objects: list[Any]) -> None:
        self._slots: list[tuple[Any, str, torch.Tensor]] = [
            (obj, name, value)
            for obj in objects if obj is not None
            for name, value in vars(obj).items()
            if isinstance(value, torch.Tensor) and not any(st == 0 and sz > 1 for st, sz in
                                                           zip(value.stride(), value.shape))
        ]

    def __len__(self) -> int:
        return len(self._slots)

    def restore(self) -> int:
        """Copy every rebound attribute's value into its buffer and bind the attribute back; returns how many.

        Values are read before any buffer is written, so ``self.a = self.b`` followed by a new ``self.b``
        gives ``a`` the old value of ``b``, as in eager code."""
        moved = [(obj, name, buf, getattr(obj, name)) for obj, name, buf in self._slots if getattr(obj, name) is not buf]
        if not moved:
            return 0
        targets = {buf.untyped_storage().data_ptr() for _, _, buf, _ in moved}
        values = []
        for obj, name, buf, value in moved:
            if not isinstance(value, torch.Tensor) or value.shape != buf.shape or value.dtype != buf.dtype:
                got = tuple(value.shape) if isinstance(value, torch.Tensor) else type(value).__name__
                raise RuntimeError(f"{type(obj).__name__}.{name} changed from {tuple(buf.shape)} {buf.dtype} to {got}"
                                   f"{' ' + str(value.dtype) if isinstance(value, torch.Tensor) else ''}: a recorded "
                                   "step needs its state in fixed buffers")
            # a value that lives in one of the buffers about to be written is read first
            values.append(value.clone() if value.untyped_storage().data_ptr() in targets else value)
        for (obj, name, buf, _), value in zip(moved, values):
            buf.copy_(value)
            setattr(obj, name, buf)
        return len(moved)

    def snapshot(self) -> list[torch.Tensor]:
        """Copies of every buffer (to undo the warm-up runs of a recording)."""
        return [buf.clone() for _, _, buf in self._slots]

    def load(self, saved: list[torch.Tensor]) -> None:
        for (obj, name, buf), value in zip(self._slots, saved):
            buf.copy_(value)
            setattr(obj, name, buf)


DIFF_TOL = 1e-3
"""The checks of a recording against the eager code on a card (``ftnet.perf.checks.compare_captured_step``,
``ftnet.learning.rollout.compare_recorded_rollout``): a world differs where an observation moves by more than this, or its
reward by more than this fraction of the largest reward."""

_CPU_RECORDINGS: list["_Recorder"] = []
"""The CPU recordings in progress (:meth:`StepGraph.record`), innermost last."""


def external(fn: Callable[[], None]) -> None:
    """Run ``fn``, work that is not torch's (warp's physics kernels), as part of the step being recorded on the CPU:
    the stand-in replays it in its place among the aten ops (an entry with no result to refill). A CUDA graph
    captures such kernels itself when they are launched on the capturing stream (:meth:`ftnet.envs.sim.Sim.step`).
    Outside a CPU recording it just runs."""
    if _CPU_RECORDINGS:
        _CPU_RECORDINGS[-1].ops.append((fn, (), {}, None))
    fn()


class _Recorder(TorchDispatchMode):
    """Records each aten op with its arguments and results; refuses the ops a CUDA graph cannot hold."""

    def __init__(self) -> None:
        super().__init__()
        self.ops: list[tuple[Any, tuple, dict, Any]] = []

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        why = _REFUSED.get(func)
        if why is None and func in (aten.index.Tensor, aten.index_put.default, aten.index_put_.default):
            if any(isinstance(i, torch.Tensor) and i.dtype == torch.bool for i in tree_flatten(args[1])[0]):
                why = "indexes with a boolean mask (data-dependent shape)"
        if why is not None:
            raise RuntimeError(f"{func} {why}: not allowed in a recorded step")
        out = func(*args, **kwargs)
        self.ops.append((func, args, kwargs, out))
        return out


def _copy_result(recorded, fresh) -> None:
    if isinstance(recorded, torch.Tensor):
        if fresh is not recorded and not (
            fresh.data_ptr() == recorded.data_ptr() and fresh.stride() == recorded.stride()
        ):
            recorded.copy_(fresh)
    elif isinstance(recorded, (tuple, list)):
        for r, f in zip(recorded, fresh):
            _copy_result(r, f)


class _RecordedOps:
    """The CPU stand-in for a CUDA graph: the recorded aten ops, rerun in order, results written into the
    tensors the recording returned (views are recomputed as the same views, in-place ops act in place)."""

    def __init__(self, ops) -> None:
        self.ops = ops

    def replay(self) -> None:
        for func, args, kwargs, out in self.ops:
            _copy_result(out, func(*args, **kwargs))


class StepGraph:
    """``fn`` recorded once (a CUDA graph on CUDA, :class:`_RecordedOps` on the CPU) over ``state``.

    ``record()`` runs ``warmup`` eager calls on CUDA, then records ``fn`` followed by ``state.restore()``; afterwards
    the buffers and generators are put back as they were before (the warm-up and the CPU recording ran the step,
    a CUDA recording rebound attributes to unrun outputs); the caller then calls ``replay()`` for the real step. ``outputs`` is what ``fn`` returned while recording: the tensors
    each replay refills. ``generators`` are the torch generators ``fn`` draws from (registered with the graph).
    """

    def __init__(self, fn: Callable[[], Any], state: PersistentState, device: torch.device, *,
                 generators: tuple[torch.Generator, ...] = (), warmup: int = 2) -> None:
        self.fn, self.state, self.device = fn, state, torch.device(device)
        self.generators, self.warmup = generators, warmup
        self.outputs: Any = None
        self._graph: Any = None

    @property
    def recorded(self) -> bool:
        return self._graph is not None

    def record(self) -> None:
        """Record ``fn``; if recording fails, the state is put back as it was and the error raised again."""
        self.state.restore()
        saved = self.state.snapshot()
        gen_states = [g.get_state() for g in self.generators]

        def undo() -> None:
            self.state.load(saved)
            for g, s in zip(self.generators, gen_states):
                g.set_state(s)

        try:
            if self.device.type == "cuda":
                side = torch.cuda.Stream(self.device)
                side.wait_stream(torch.cuda.current_stream(self.device))
                with torch.cuda.stream(side):
                    for _ in range(self.warmup):
                        self.fn()
                        self.state.restore()
                torch.cuda.current_stream(self.device).wait_stream(side)
                undo()
                graph = torch.cuda.CUDAGraph()
                for g in self.generators:
                    graph.register_generator_state(g)
                with cuda_graph_capture(graph):
                    self.outputs = self.fn()
                    self.state.restore()
                # recording a CUDA graph runs nothing, but the code rebound attributes to its unrun outputs
                undo()
                self._graph = graph
            else:
                rec = _Recorder()
                _CPU_RECORDINGS.append(rec)
                try:
                    with rec:
                        self.outputs = self.fn()
                        self.state.restore()
                finally:
                    _CPU_RECORDINGS.remove(rec)
                undo()  # the recording ran the step once
                self._graph = _RecordedOps(rec.ops)
        except Exception:
            undo()
            self._graph, self.outputs = None, None
            raise

    def replay(self) -> Any:
        """Run the recorded step; returns ``outputs`` (refilled in place)."""
        self.state.restore()  # state rebound eagerly since the last replay goes back into its buffer
        self._graph.replay()
        return self.outputs


def clone_outputs(tree: Any) -> Any:
    """Copies of the tensors in ``tree`` (dicts, tuples, lists; TensorDicts through their ``clone``)."""
    return tree_map(lambda t: t.clone() if hasattr(t, "clone") else t, tree)
