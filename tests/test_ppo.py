"""GraphPPO's own step: the same PPO as rsl-rl's on a fixed rollout, and the adaptive learning-rate rule by hand.

On the CPU the step runs eagerly; on CUDA the same step is what the graph records (``ftnet.learning.ppo``)."""

import dataclasses

import pytest
import torch

from rsl_rl.algorithms import PPO

from ftnet.perf.ppo_only import ppo_on_fixed_rollout
from ftnet.learning.ppo import GraphPPO
from ftnet.registry import load_task


DEVICES = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])  # on a GPU machine the graph itself is tested


def _algorithm(cuda_graph: bool, desired_kl: float, device: str = "cpu"):
    return ppo_on_fixed_rollout(cuda_graph, device, num_envs=32, num_steps=8, desired_kl=desired_kl)


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("desired_kl", [0.01, 1e-6])  # 1e-6: the rate falls at every mini-batch
def test_same_losses_parameters_and_learning_rate_as_rsl_rl(desired_kl, device):
    stock = _algorithm(False, desired_kl, device)
    ours = _algorithm(True, desired_kl, device)
    assert type(stock) is PPO and isinstance(ours, GraphPPO) and ours.own_step
    assert ours.use_cuda_graph == (device == "cuda")
    tol = 1e-5 if device == "cpu" else 1e-3  # CUDA: fused vs foreach Adam kernels round differently
    for _ in range(3):  # on CUDA: warm-up and capture, then replays; new advantages each time
        torch.manual_seed(2)  # the same mini-batch permutation
        a = stock.update()
        torch.manual_seed(2)
        b = ours.update()
        for k in ("value", "surrogate", "entropy"):
            assert b[k] == pytest.approx(a[k], rel=tol, abs=1e-7), k
        assert float(ours.learning_rate) == pytest.approx(float(stock.learning_rate), rel=1e-6)
        stock.storage.advantages = stock.storage.advantages * 0.5  # what compute_returns does: a new tensor
        ours.storage.advantages = ours.storage.advantages * 0.5
    assert ours.use_cuda_graph == (device == "cuda")  # the capture held (no fallback to the eager step)
    if desired_kl == 1e-6:  # 3 x 20 mini-batches, each dividing the rate by 1.5, floored at 1e-5
        assert stock.learning_rate == pytest.approx(max(1e-3 / 1.5 ** 60, 1e-5))
    for p, q in zip(stock.actor.parameters(), ours.actor.parameters()):
        assert torch.allclose(p, q, rtol=10 * tol, atol=tol)
    for p, q in zip(stock.critic.parameters(), ours.critic.parameters()):
        assert torch.allclose(p, q, rtol=10 * tol, atol=tol)
    assert ours.optimizer.param_groups[0]["lr"] is ours._lr  # Adam reads the device tensor in place


@pytest.mark.parametrize("lr, kl, expected", [
    (1e-3, 0.05, 1e-3 / 1.5),   # KL > 2 x 0.01: down by 1.5
    (1e-3, 0.001, 1.5e-3),      # 0 < KL < 0.01 / 2: up by 1.5
    (1e-3, 0.01, 1e-3),         # in the band: unchanged
    (1e-3, 0.0, 1e-3),          # KL = 0 (no change of the policy): unchanged
    (1.2e-5, 1.0, 1e-5),        # floor 1e-5
    (8e-3, 0.0001, 1e-2),       # ceiling 1e-2
])
def test_adaptive_learning_rate_rule(lr, kl, expected):
    alg = _algorithm(True, 0.01)
    alg.learning_rate = lr
    alg._adapt_learning_rate(torch.tensor(kl))
    assert float(alg.learning_rate) == pytest.approx(expected, rel=1e-6)


def _record_step(alg) -> set[str]:
    """GraphPPO's step as CUDA records it, on the CPU: fused Adam reading its learning rate from a tensor, one eager
    step first (Adam's state, as in the warm-up before a capture), then one step under ftnet.capture's recorder,
    which refuses .item() / bool(tensor) and nonzero-like ops. Returns the aten op names recorded."""
    from itertools import chain

    from ftnet.capture import _Recorder

    alg.optimizer = torch.optim.Adam(chain(alg.actor.parameters(), alg.critic.parameters()), lr=alg._lr, fused=True)
    alg._begin_update()
    assert alg._next_mini_batch()
    alg._step()
    assert alg._next_mini_batch()
    before = [p.detach().clone() for p in alg.actor.parameters()]
    with _Recorder() as recorder:
        alg._step()
    assert any(not torch.equal(b, p) for b, p in zip(before, alg.actor.parameters()))  # the step did update
    return {str(op[0]) for op in recorder.ops}


def test_step_has_no_host_read_or_data_dependent_shape():
    """What a CUDA graph cannot hold, checked on the CPU: rsl-rl's MLP actor on the trivial env. The GPU capture
    failed on action sampling (torch.normal reads std.min() on the host inside its kernel), which this recorder
    did not see until it learnt to refuse that op: with rsl-rl's GaussianDistribution instead of
    ftnet.learning.models.SyncFreeGaussian it fails now."""
    names = _record_step(_algorithm(True, 0.01))
    assert any("fused_adam" in n for n in names) and any("addmm" in n for n in names)


def test_ftnet_step_has_no_host_read_or_data_dependent_shape(ft_flat_train_env, ft_task):
    """The same for the step training records: FTNetPPO with FT-Net's actor (E_theta(mu) and the policy) on a
    go1_ft rollout."""
    import dataclasses

    from ftnet.learning.runner import FTNetRunner

    train = dataclasses.replace(ft_task.train, cuda_graph_ppo=True)
    runner = FTNetRunner(ft_flat_train_env, train.to_rsl_rl(), log_dir=None, device="cpu", task_name="go1_ft")
    alg, seen = runner.alg, {}
    update = alg.update

    def record_then_update():
        seen["names"] = _record_step(alg)
        return update()

    alg.update = record_then_update
    runner.learn(1)
    assert any("fused_adam" in n for n in seen["names"]) and any("addmm" in n for n in seen["names"])


def test_off_is_rsl_rl_unchanged():
    alg = _algorithm(False, 0.01)
    assert type(alg) is PPO
    ft = load_task("go1_ft").train.to_rsl_rl()["algorithm"]
    assert "cuda_graph" not in ft  # the committed tasks train with rsl-rl's update


def test_go1_ft_training_with_graph_ppo_matches_rsl_rl(tmp_path):
    """One go1_ft iteration through train.py (FTNetPPO: PPO with E_theta, then the adaptor regression), same seed,
    with and without --cuda_graph_ppo (eager on the CPU): the same parameters come out. Measured: they agree to
    1e-7, except single adaptor weights whose near-zero gradients Adam scales up (8e-6); one wrong mini-batch
    step would move weights by the order of the learning rate, 1e-3."""
    import train

    runs = []
    for flag in ([], ["--cuda_graph_ppo"]):
        d = train.main(["--task", "go1_ft", "--num_envs", "4", "--max_iterations", "1", "--device", "cpu",
                        "--adaptor_iterations", "0", "--seed", "3", "--logdir", str(tmp_path),
                        "--run_name", "graph" if flag else "stock", *flag])
        runs.append(torch.load(d / "model_0.pt", map_location="cpu", weights_only=False))
    stock, ours = runs
    for key in ("actor_state_dict", "critic_state_dict"):
        for name, p in stock[key].items():
            assert torch.allclose(p, ours[key][name], rtol=0, atol=5e-5), (key, name)
    assert isinstance(ours["optimizer_state_dict"]["param_groups"][0]["lr"], float)  # loads into rsl-rl's PPO too
    assert ours["optimizer_state_dict"]["param_groups"][0]["lr"] == pytest.approx(
        stock["optimizer_state_dict"]["param_groups"][0]["lr"], rel=1e-6)
    # a run of rsl-rl's PPO resumes with GraphPPO: its Adam state and learning rate carry over
    stock_run = next((tmp_path / "go1_ft").glob("*_stock"))
    d = train.main(["--task", "go1_ft", "--num_envs", "4", "--max_iterations", "1", "--device", "cpu",
                    "--adaptor_iterations", "0", "--logdir", str(tmp_path), "--resume", "--load_run", stock_run.name,
                    "--run_name", "resumed", "--cuda_graph_ppo"])
    resumed = torch.load(d / "model_1.pt", map_location="cpu", weights_only=False)
    steps = [float(v["step"]) for v in resumed["optimizer_state_dict"]["state"].values()]
    assert steps and min(steps) == 2 * 20  # 20 mini-batch steps before the resume, 20 after


def test_go1_ft_rollout_step_has_no_host_read(ft_flat_train_env, ft_task):
    """The issue's "no host synchronisation in the rollout loop", checked on the CPU: one rollout step of go1_ft
    training (FTNetPPO's act with rsl-rl's storage, the eager env.step with physics, faults, rewards and a
    time-out reset, the transition stored, the device logger) under the recorder that refuses host reads and
    data-dependent shapes. Before ftnet.learning.models.SyncFreeGaussian, act failed it (torch.normal's std check)."""
    from ftnet.capture import _Recorder
    from ftnet.learning.runner import FTNetRunner

    env = ft_flat_train_env
    runner = FTNetRunner(env, ft_task.train.to_rsl_rl(), log_dir=None, device="cpu", task_name="go1_ft")
    alg = runner.alg
    alg.train_mode()
    obs = env.get_observations()
    with torch.inference_mode():
        for step in range(3):
            if step == 1:
                env.episode_length_buf[0] = env.max_episode_length - 1  # world 0 times out in this step
            with _Recorder() as recorder:
                actions = alg.act(obs)
                obs, rewards, dones, extras = env.step(actions)
                alg.process_env_step(obs, rewards, dones, extras)
                runner.logger.process_env_step(rewards, dones, extras)
            if step == 1:
                assert bool(dones[0]) and env.episode_length_buf[0] == 0  # the reset ran inside the recorder
    assert len(recorder.ops) > 500


def test_go1_ft_8192_takes_4096_x_2000s_gradient_steps_and_mini_batch_size():
    """By hand: 4096 x 24 / 4 = 8192 x 24 / 8 = 24,576 samples per mini-batch; 2000 x 5 x 4 = 1000 x 5 x 8 = 40,000
    gradient steps over the paper's 4096 x 24 x 2000 = 196,608,000 env steps."""
    paper, fast = load_task("go1_ft"), load_task("go1_ft_8192")
    assert paper.env == dataclasses.replace(fast.env, num_envs=4096)  # the same env otherwise
    for task, envs, iters, mbs in ((paper, 4096, 2000, 4), (fast, 8192, 1000, 8)):
        t = task.train
        assert (task.env.num_envs, t.max_iterations, t.ppo.num_mini_batches, t.adaptor.mini_batches) == (envs, iters, mbs, mbs)
        assert envs * t.num_steps_per_env // mbs == 24_576
        assert iters * t.ppo.num_learning_epochs * mbs == 40_000
        assert envs * t.num_steps_per_env * iters == 196_608_000
    rsl = fast.train.to_rsl_rl()["algorithm"]
    assert (rsl["num_mini_batches"], rsl["adaptor_mini_batches"]) == (8, 8)
    assert dataclasses.replace(fast.train, experiment_name="go1_ft", max_iterations=2000,
                               ppo=paper.train.ppo, adaptor=paper.train.adaptor) == paper.train
