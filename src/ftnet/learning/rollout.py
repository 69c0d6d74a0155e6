"""rsl-rl's rollout recorded once and replayed: one launch per PPO iteration for the whole collection (issue #44).

With both CUDA graphs of train.py's default path, a go1_ft rollout step still launches from the host: the policy's
action (pi with E_theta, the critic, the sampling: about 40 kernels), the physics graph, the env's recorded torch
part, the copies of its outputs, the rollout storage's writes and the logger's sums (about 30 more). Whether the
card waits on those launches is measured by ``python -m ftnet.perf.bench --profile_iterations`` (the collection's
``idle_share``). :class:`RecordedRollout` records the whole collection of one iteration, ``num_steps_per_env`` x
(act, ``env.step``, ``process_env_step``, the logger) and the returns (``compute_returns``), as one CUDA graph (on
the CPU, :mod:`ftnet.capture`'s stand-in), and replays it every iteration: the algorithm, the losses and the
observations are rsl-rl's, unchanged.

How the pieces fit in a recording:

* the physics is part of it (:meth:`ftnet.envs.sim.Sim.step`): on CUDA warp's kernels go into torch's capture (a
  graph cannot be launched into a capture), on the CPU the stand-in reruns it in place;
* the env runs its torch part eagerly inside the recording (its own recorded step would be a graph launched
  into a capture), and :class:`ftnet.capture.PersistentState` keeps every state tensor of the env, its parts,
  the rollout storage and the logger in fixed buffers across replays;
* the Python side effects a replay does not redo are redone after it: the storage's step count, the per-step
  episode logs the logger reads once per iteration (their tensors refilled by the replay);
* what the Python code branches on (the latent that drives the rollout, fixed commands, scripted faults) is baked
  in, so a change of it records again; a rollout latent that changes every iteration (``"schedule"``) is refused.

The first iteration runs eagerly (every buffer then exists), the second records and replays, each later one
replays. ``TrainCfg.cuda_graph_rollout`` / ``train.py --cuda_graph_rollout``; not a default until a card has
measured it (docs/benchmarks.md).
"""

from __future__ import annotations

import os
import time

import torch

from ftnet.capture import DIFF_TOL, GraphCaptureError, PersistentState, StepGraph, failure_text


class RecordedRollout:
    """The collection of ``runner`` (an :class:`ftnet.learning.runner.FTNetRunner`) as one recorded graph."""

    def __init__(self, runner) -> None:
        alg = runner.alg
        if getattr(alg, "rollout_latent", None) == "schedule":
            raise ValueError("a recorded rollout bakes in which latent drives it: rollout_latent 'schedule' changes "
                             "it every iteration")
        if runner.is_distributed or alg.rnd is not None or alg.actor.is_recurrent or alg.critic.is_recurrent:
            raise ValueError("a recorded rollout takes one GPU, no RND and feed-forward models")
        if runner.cfg.get("check_for_nan", True):
            raise ValueError("a recorded rollout cannot read the env's outputs on the host: TrainCfg.check_for_nan "
                             "must be off")
        self.runner = runner
        self.graph: StepGraph | None = None
        self.obs = None
        """The observations the rollout starts from, in fixed buffers: each replay ends by writing the last ones
        back into them."""
        self._key: tuple | None = None
        self._logs: list = []

    # --- the recorded function --------------------------------------------------------------------------------
    def _collect(self) -> list:
        self.runner.alg.storage.clear()  # each warm-up run and the recording fill the storage from its start
        obs, logs = collect_steps(self.runner, self.obs)
        self.obs.update_(obs)
        return logs

    def _python_choices(self) -> tuple:
        """What the recorded Python code branched on besides the config (see the module doc)."""
        r = self.runner
        actor = getattr(r.alg, "_raw_actor", r.alg.actor)
        env_choices = r.env._python_choices() if hasattr(r.env, "_python_choices") else None
        return (getattr(actor, "latent_source", None), getattr(actor, "adaptor_prob", None), env_choices)

    # --- recording and replay ---------------------------------------------------------------------------------
    def _record(self, obs) -> None:
        r = self.runner
        env, alg = r.env, r.alg
        self.obs = obs.clone()
        generators = (env.generator,)
        if torch.device(r.device).type == "cpu":
            generators += (torch.default_generator,)  # the policy's noise; CUDA registers its default itself
        graph = StepGraph(self._collect, PersistentState(_state_objects(r)), torch.device(r.device),
                          generators=generators)
        extras_before = list(getattr(r.logger, "ep_extras", []))
        step_before = alg.storage.step
        own_step_graph, env.capture_step = env.capture_step, False  # its recorded step cannot run inside this one
        try:
            graph.record()
        except Exception as e:
            raise GraphCaptureError(f"recording the rollout failed ({failure_text(e)}); run without "
                                    "--cuda_graph_rollout") from e
        finally:
            env.capture_step = own_step_graph
            if hasattr(r.logger, "ep_extras"):
                r.logger.ep_extras[:] = extras_before  # the recording's own appends are not episodes
            alg.storage.step = step_before
        self.obs.update_(obs)  # the warm-ups and the CPU recording ran from it: start again where they started
        self.graph, self._logs = graph, graph.outputs
        self._key = self._python_choices()

    def collect(self, obs):
        """One iteration's collection from ``obs`` (replayed; recorded first where needed); returns the last
        observations (the same buffers every time)."""
        r = self.runner
        if self.graph is None or self._key != self._python_choices():
            self._record(obs)
        elif obs is not self.obs:
            self.obs.update_(obs)
        self.graph.replay()
        r.alg.storage.step = r.cfg["num_steps_per_env"]
        if getattr(r.logger, "writer", None) is not None:
            r.logger.ep_extras.extend(log for log in self._logs if log is not None)
        return self.obs


def _state_objects(runner) -> list:
    """What a recorded rollout keeps in fixed buffers: the env and its parts, the rollout storage, the logger."""
    return [*runner.env.state_objects(), runner.alg.storage, runner.logger]


def recorded_rollout(runner) -> RecordedRollout:
    """``runner``'s recorded rollout, made on first use."""
    if "_recorded_rollout" not in runner.__dict__:
        runner._recorded_rollout = RecordedRollout(runner)
    return runner._recorded_rollout


def learn(runner, num_learning_iterations: int, init_at_random_ep_len: bool = False) -> None:
    """rsl-rl's ``OnPolicyRunner.learn`` loop (one GPU), its collection eager in the first iteration and then a
    :class:`RecordedRollout` replayed: the same logging, checkpoints and final save."""
    if init_at_random_ep_len:
        runner.env.episode_length_buf = torch.randint_like(runner.env.episode_length_buf,
                                                           high=int(runner.env.max_episode_length))
    rollout = recorded_rollout(runner)
    obs = runner.env.get_observations().to(runner.device)
    runner.alg.train_mode()
    runner.logger.init_logging_writer()
    start_it = runner.current_learning_iteration
    total_it = start_it + num_learning_iterations
    for it in range(start_it, total_it):
        start = time.time()
        with torch.inference_mode():
            if rollout.graph is None and runner.alg.storage.distribution_params is None:
                obs, _ = collect_steps(runner, obs)  # the first: every buffer exists afterwards
            else:
                obs = rollout.collect(obs)
        collect_time = time.time() - start
        start = time.time()
        loss_dict = runner.alg.update()
        learn_time = time.time() - start
        runner.current_learning_iteration = it
        runner.logger.log(it=it, start_it=start_it, total_it=total_it, collect_time=collect_time,
                          learn_time=learn_time, loss_dict=loss_dict, learning_rate=runner.alg.learning_rate,
                          action_std=runner.alg.get_policy().output_std, rnd_weight=None)
        if runner.logger.writer is not None and it % runner.cfg["save_interval"] == 0:
            runner.save(os.path.join(runner.logger.log_dir, f"model_{it}.pt"))
    if runner.logger.writer is not None:
        runner.save(os.path.join(runner.logger.log_dir, f"model_{runner.current_learning_iteration}.pt"))
        runner.logger.stop_logging_writer()


def collect_steps(runner, obs) -> tuple:
    """rsl-rl's collection (``OnPolicyRunner.learn``'s inner loop, without its NaN check and RND) and the returns:
    (the last observations, each step's ``extras["log"]``)."""
    alg, env = runner.alg, runner.env
    logs = []
    for _ in range(runner.cfg["num_steps_per_env"]):
        actions = alg.act(obs)
        obs, rewards, dones, extras = env.step(actions.to(env.device))
        obs, rewards, dones = obs.to(runner.device), rewards.to(runner.device), dones.to(runner.device)
        alg.process_env_step(obs, rewards, dones, extras)
        runner.logger.process_env_step(rewards, dones, extras)
        logs.append(extras.get("log"))
    alg.compute_returns(obs)
    return obs, logs


def compare_recorded_rollout(runner, tol: float = DIFF_TOL) -> dict:
    """The recorded rollout against the eager one from the same state (env, storage, logger and generators set
    back before each): per step, the number of worlds whose stored observation moves by more than ``tol`` or whose
    reward by more than ``tol`` of the largest, for the recording and for a second eager rollout (the control: on
    the GPU one physics step need not be bit-reproducible). ``runner`` must have collected once (its buffers
    exist). On the CPU both counts are 0 at every step."""
    alg, env = runner.alg, runner.env
    rollout = recorded_rollout(runner)
    state = PersistentState(_state_objects(runner))
    gens = [env.generator, torch.default_generator]
    cuda = torch.device(runner.device).type == "cuda"
    with torch.inference_mode():
        obs0 = runner.env.get_observations().to(runner.device).clone()
        state.restore()
        saved, gen_states = state.snapshot(), [g.get_state() for g in gens]
        cuda_rng = torch.cuda.get_rng_state(runner.device) if cuda else None
        stored = []
        for run in ("eager", "recorded", "control"):
            state.load(saved)
            for g, s in zip(gens, gen_states):
                g.set_state(s)
            if cuda:
                torch.cuda.set_rng_state(cuda_rng, runner.device)
            alg.storage.clear()
            if run == "recorded":
                rollout.collect(obs0.clone())
            else:
                collect_steps(runner, obs0.clone())
            st = alg.storage
            stored.append({"obs": torch.cat([v.flatten(2) for v in st.observations.values()], dim=-1).clone(),
                           "reward": st.rewards.squeeze(-1).clone()})
        alg.storage.clear()

    def worlds(a, b) -> list[int]:
        d_obs = (a["obs"] - b["obs"]).abs().amax(-1)
        d_rew = (a["reward"] - b["reward"]).abs() / a["reward"].abs().max().clamp(min=1e-6)
        return [int(n) for n in ((d_obs > tol) | (d_rew > tol)).sum(-1).tolist()]

    eager, recorded, control = stored
    return {"num_envs": env.num_envs, "steps": runner.cfg["num_steps_per_env"], "tol": tol,
            "recorded": rollout.graph is not None, "worlds": worlds(eager, recorded),
            "control_worlds": worlds(eager, control)}
