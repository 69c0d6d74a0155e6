"""ftnet.evaluation.screen: the study's rows and the resume arithmetic of its chunks, against hand-worked numbers."""

from __future__ import annotations


from types import SimpleNamespace

import pytest


@pytest.fixture(scope="module")
def screen():
    from ftnet.evaluation import screen

    return screen


def test_share_rows_follow_the_papers_rule(screen):
    """5 % of the reference gait's tracking (1.443 per second) over each term's mean: theta 0.1894 rad gives
    -0.05 * 1.443 / 0.1894 = -0.3809; theta_ddot^2 37.87 gives -0.001905; the support polygon 0.0792 m, -0.9110."""
    task, w = screen.ROWS["share5"]
    assert task == "go1_ft_paper"
    assert w == pytest.approx({"vhip_angle": -0.38094, "vhip_acceleration": -0.0019052,
                               "support_polygon_distance": -0.91098}, rel=1e-4)
    _, forms = screen.ROWS["share5_forms"]
    assert forms["vhip_angle"] == forms["vhip_acceleration"] == forms["support_polygon_distance"] == 0.0
    assert forms["vhip_acceleration_abs"] == pytest.approx(-0.05 * 1.443 / 5.210)
    assert screen.ROWS["paper"] == ("go1_ft_paper", {})
    # the margin row: Table I's three terms off, the dead-zone angle at 5 % (-0.05 * 1.443 / 0.0994 = -0.7259), the
    # stability margin rewarded at 5 % of tracking in magnitude (0.05 * 1.443 / 0.0182 = +3.964)
    _, m = screen.ROWS["margin"]
    assert m == pytest.approx({"vhip_angle": 0.0, "vhip_acceleration": 0.0, "support_polygon_distance": 0.0,
                               "vhip_angle_deadzone": -0.72586, "support_polygon_margin": 3.9643}, rel=1e-4)
    # the shortfall row: the dead-zone angle and the shortfall each at 5 % (-0.05 * 1.443 / 0.00733 = -9.843)
    _, sf = screen.ROWS["shortfall"]
    assert sf == pytest.approx({"vhip_angle": 0.0, "vhip_acceleration": 0.0, "support_polygon_distance": 0.0,
                                "vhip_angle_deadzone": -0.72586, "support_polygon_shortfall": -9.8431}, rel=1e-4)
    assert screen.ROWS["acdr"] == ("go1_ft_acdr", {}) and screen.ROWS["acdr_heading"] == ("go1_ft_acdr_heading", {})
    # the failed foot's penalty at ACDR's constant (-0.1 while a fault is in force): the same cost per step down
    assert screen.ROWS["acdr_lift"] == ("go1_ft_acdr", {"failed_foot_contact": -0.1})
    assert screen.ROWS["acdr_lift3"] == ("go1_ft_acdr", {"failed_foot_contact": -0.3})
    assert screen.ROWS["acdr_lift10"] == ("go1_ft_acdr", {"failed_foot_contact": -1.0})
    assert screen.ROWS["acdr_lift5"] == ("go1_ft_acdr", {"failed_foot_contact": -0.5})
    assert screen.ROWS["acdr_lift10_ramp"] == ("go1_ft_acdr_liftramp", {})
    from ftnet.registry import load_task

    ramp = load_task("go1_ft_acdr_liftramp").env.rewards
    assert ramp.all_weights()["failed_foot_contact"] == -1.0 and ramp.all_weights()["fault_active"] == -0.1
    assert ramp.heuristic_ramp == (200, 400) and ramp.heuristic_ramp_terms == ("failed_foot_contact",)
    from ftnet.config import HEURISTIC_WEIGHTS

    assert HEURISTIC_WEIGHTS["acdr"]["fault_active"] == -0.1


def test_chunks_resume_towards_the_iteration_budget(screen, tmp_path):
    """A run saved at iteration 249 of 500 resumes for 500 - 249 - 1 = 250 more; at 499 it is done."""
    args = SimpleNamespace(num_envs=64, logdir=tmp_path, save_interval=50, train_args="--device cpu", iterations=500)
    assert screen.train_command("go1_ft_paper", {}, "paper", 1, args, [])[-2:] == ["--max_iterations", "500"]
    run = tmp_path / "go1_ft_paper" / "2026-12-18_00-00-00_paper_s1"
    run.mkdir(parents=True)
    for it in (199, 249):
        (run / f"model_{it}.pt").write_bytes(b"")
    dirs = screen.run_dirs(tmp_path, SimpleNamespace(train=SimpleNamespace(experiment_name="go1_ft_paper")), "paper", 1)
    assert dirs == [run]
    cmd = screen.train_command("go1_ft_paper", {"vhip_acceleration": 0.0}, "paper", 1, args, dirs)
    assert cmd[-7:] == ["--resume", "--load_run", str(run), "--checkpoint", "249", "--max_iterations", "250"]
    assert "--reward=vhip_acceleration=0" in cmd and "--run_name" in cmd
    (run / "model_499.pt").write_bytes(b"")
    assert screen.train_command("go1_ft_paper", {}, "paper", 1, args, dirs) is None


def test_a_run_stopped_in_its_adaptor_phase_resumes_the_rest_of_it(screen, tmp_path):
    """PPO iterations 0-999, then 150 of the adaptor phase numbered 1000-1149: saved at 600 it resumes PPO for
    1000 - 600 - 1 = 399 (the phase follows in that process); at 999, the phase alone, all 150; at 1022 (23 of the
    phase done, as pretrained/go1_ft_acdr was cut), 1000 + 150 - 1022 - 1 = 127; at 1149 it is done. The phase's
    length is --adaptor_iterations in --train_args where given (0: done at 999), else the task's."""
    args = SimpleNamespace(num_envs=64, logdir=tmp_path, save_interval=50, train_args="--device cpu", iterations=1000)
    run = tmp_path / "go1_ft_acdr" / "2026-12-25_00-00-00_acdr_s1"
    run.mkdir(parents=True)
    exp = SimpleNamespace(train=SimpleNamespace(experiment_name="go1_ft_acdr"))
    expected = {600: ["--max_iterations", "399"], 999: ["--adaptor_only", "150"], 1022: ["--adaptor_only", "127"]}
    for it, tail in expected.items():
        (run / f"model_{it}.pt").write_bytes(b"")
        cmd = screen.train_command("go1_ft_acdr", {}, "acdr", 1, args, screen.run_dirs(tmp_path, exp, "acdr", 1), 150)
        assert cmd[-6:] == ["--load_run", str(run), "--checkpoint", str(it), *tail]
    (run / "model_1149.pt").write_bytes(b"")
    assert screen.train_command("go1_ft_acdr", {}, "acdr", 1, args, [run], 150) is None
    from ftnet.registry import load_task

    acdr = load_task("go1_ft_acdr")
    assert screen.adaptor_phase(acdr, "--device cpu") == acdr.train.adaptor.after_iterations == 150
    assert screen.adaptor_phase(acdr, "--device cpu --adaptor_iterations 0") == 0
    assert screen.adaptor_phase(acdr, "--adaptor_iterations=40") == 40


def test_chunk_summaries_are_read_from_the_runs_log(screen, tmp_path):
    """Two chunks appended to one log: both closing summaries, in order, and nothing from the other lines."""
    log = tmp_path / "acdr_s1.log"
    log.write_text("it 1/2  1000 steps/s\n"
                   '[ftnet] done: {"last_iteration": 599, "wall_time_s": 700.5, "interrupted": true}\n'
                   "[ftnet] resumed from x at iteration 600\n"
                   '[ftnet] done: {"last_iteration": 1149, "wall_time_s": 650.0, "interrupted": false}\n')
    chunks = screen.chunk_summaries(log)
    assert [c["last_iteration"] for c in chunks] == [599, 1149]
    assert [c["wall_time_s"] for c in chunks] == [700.5, 650.0] and chunks[0]["interrupted"] is True
    assert screen.chunk_summaries(tmp_path / "none.log") == []


def test_table_joins_training_and_evaluation():
    """Two seeds of one row: the row's means are the seeds' means (SsR 100 and 90 -> 95), the weakest leg's FTL is
    listed per seed, and a run without an evaluation is left out."""
    from ftnet.evaluation import screen_table as table

    legs = ("FR", "FL", "RR", "RL")

    def ev(ssr, ftl_fr):
        per = {"SsR": dict.fromkeys(legs, ssr), "DynR": dict.fromkeys(legs, 100.0),
               "FTL": {"FR": ftl_fr, "FL": 100.0, "RR": 100.0, "RL": 100.0}}
        return {"SsR": ssr, "DynR": 100.0, "FTL": (ftl_fr + 300) / 4, "FD_0.3": 0.2, "FD_0.1": 0.3, "per_leg": per,
                "gait": {"feet_in_use": 4, "duty": dict.fromkeys(legs, 0.5)}}

    screen = {"num_envs": 4096, "runs": [
        {"row": "share5", "seed": s, "task": "go1_ft_paper", "reward_weights_set": {}, "last_iteration": 499,
         "checkpoint": f"share5_s{s}/model_499.pt", "final_20_iterations": {"Gait/lifted_foot_share": 0.0}}
        for s in (1, 2, 3)]}
    evals = {"variants": {"share5_s1": ev(100.0, 100.0), "share5_s2": ev(90.0, 50.0)}}
    rows = table.run_rows(screen, evals, evals, "docs/results/screen")
    assert [r["run"] for r in rows] == ["share5_s1", "share5_s2"]
    assert rows[0]["env_steps"] == 500 * 24 * 4096 and rows[1]["checkpoint"] == "docs/results/screen/share5_s2/model_499.pt"
    md = table.markdown(rows)
    assert "| share5 | 2 | 4, 4 | 95 / 100 / 94 | 95 / 100 / 94 | 100, 50 |" in md


def test_table_reads_encoder_rates_from_a_with_encoder_evaluation():
    """One evaluation with --with_encoder: E_theta's rates from each variant's ``encoder`` (SsR 100 -> the row's
    E_theta column), its gait unknown ('-')."""
    from ftnet.evaluation import screen_table as table

    legs = ("FR", "FL", "RR", "RL")
    per = {k: dict.fromkeys(legs, 100.0) for k in ("SsR", "DynR", "FTL")}
    ada = {"SsR": 90.0, "DynR": 80.0, "FTL": 70.0, "FD_0.3": 0.2, "FD_0.1": 0.3, "per_leg": per,
           "gait": {"feet_in_use": 4, "duty": dict.fromkeys(legs, 0.5)},
           "encoder": {"SsR": 100.0, "DynR": 100.0, "FTL": 100.0, "per_leg": per}}
    screen = {"num_envs": 4096, "runs": [
        {"row": "none", "seed": 1, "task": "go1_ft_paper", "reward_weights_set": {}, "last_iteration": 499,
         "checkpoint": "none_s1/model_499.pt", "final_20_iterations": {}}]}
    rows = table.run_rows(screen, None, {"variants": {"none_s1": ada}}, "docs/results/screen")
    assert rows[0]["encoder"] == {"SsR": 100.0, "DynR": 100.0, "FTL": 100.0, "per_leg": per}
    assert "| none_s1 | 500 | - / 4 | 0.50 / 0.50 / 0.50 / 0.50 | 100 / 100 / 100 | 90 / 80 / 70 |" in table.markdown(rows)


def test_the_prediction_compares_the_best_gait_of_each_kind():
    """scripts/heuristics/screen_prediction.py: each row predicts the kind (natural, unnatural, foot lifted) whose best
    gait scores highest (hand-made scores: under "a" the natural w2 at 1.2 beats the pronk p at 1.15; under "b" the
    pronk's 1.4 beats the lifted l1's 1.3); every row's objective has its task's weights with the row's on top,
    clipped at zero except under go1_ft_paper_noclip."""
    from conftest import load_script

    pred = load_script("heuristics/screen_prediction")

    def gait(feet, natural, a, b):
        return {"feet_in_use": feet, "natural": natural, "objective_per_s": {"a": {"all": a}, "b": {"all": b}}}

    gaits = {"w1": gait(4, True, 1.0, 1.0), "w2": gait(4, True, 1.2, 0.9), "p": gait(4, False, 1.15, 1.4),
             "l1": gait(3, True, 1.1, 1.3), "l2": gait(2, True, 0.5, 0.5)}
    out = pred.predict(gaits, ["a", "b"])
    assert out["a"]["predicts"] == "natural" and out["a"]["natural"] == {"gait": "w2", "objective_per_s": 1.2}
    assert out["a"]["unnatural"] == {"gait": "p", "objective_per_s": 1.15}
    assert out["b"]["predicts"] == "unnatural" and out["b"]["foot_lifted"] == {"gait": "l1", "objective_per_s": 1.3}
    rows = pred.row_rewards()
    weights, clipped = rows["paper"]
    assert clipped and weights["vhip_acceleration"] == -0.01 and weights["tracking_lin_vel"] == 1.0
    assert rows["paper_noclip"][1] is False and rows["none"][0].get("vhip_acceleration") is None
    assert rows["margin"][0]["support_polygon_margin"] == pytest.approx(3.9643, rel=1e-4)
    assert set(pred.row_rewards(["none", "shortfall"])) == {"none", "shortfall"}


def test_pack_only_brings_back_whole_checkpoints_to_resume_elsewhere(screen, tmp_path):
    """A one-iteration CPU screen run, then --pack_only --full_checkpoints from the logdir, training nothing:
    OUT.json names its checkpoint, OUT.tar.gz holds the actor-only one (no optimiser), and OUT.<run>.model_<it>.pt
    is the whole checkpoint byte for byte, from which a run in another logdir resumes at the next iteration."""
    import tarfile

    import torch

    logdir = tmp_path / "runs"
    common = ["--rows", "shortfall", "--seeds", "1", "--logdir", str(logdir)]
    screen.main(common + ["--num_envs", "2", "--iterations", "1", "--save_interval", "1", "--out",
                          str(tmp_path / "first"), "--train_args", "--device cpu --adaptor_iterations 0"])
    out = screen.main(common + ["--out", str(tmp_path / "pack"), "--pack_only", "--full_checkpoints"])
    assert [r["checkpoint"] for r in out["runs"]] == ["shortfall_s1/model_0.pt"]
    chunk, = out["runs"][0]["chunks"]  # the one chunk's summary, from its train.py output
    assert chunk["last_iteration"] == 0 and chunk["env_steps"] == 2 * 24 and chunk["num_envs"] == 2
    assert out["num_envs"] == 2  # the worlds the run trained with, not --pack_only's unused default (4096)
    whole = tmp_path / "pack.shortfall_s1.model_0.pt"
    original = next(logdir.glob("go1_ft_paper/*_shortfall_s1/model_0.pt"))
    assert whole.read_bytes() == original.read_bytes()
    with tarfile.open(tmp_path / "pack.tar.gz") as tar:  # read, not extracted: Debian 12's Python 3.11.2 has no filter=
        (tmp_path / "actor.pt").write_bytes(tar.extractfile("shortfall_s1/model_0.pt").read())
    actor = torch.load(tmp_path / "actor.pt", weights_only=False)
    assert "optimizer_state_dict" not in actor and "optimizer_state_dict" in torch.load(whole, weights_only=False)
    elsewhere = tmp_path / "elsewhere" / "go1_ft_paper" / "from_card_shortfall_s1"
    elsewhere.mkdir(parents=True)
    (elsewhere / "model_0.pt").write_bytes(whole.read_bytes())
    args = SimpleNamespace(num_envs=2, logdir=tmp_path / "elsewhere", save_interval=1, train_args="", iterations=3)
    dirs = screen.run_dirs(tmp_path / "elsewhere", SimpleNamespace(train=SimpleNamespace(experiment_name="go1_ft_paper")),
                           "shortfall", 1)
    assert screen.train_command("go1_ft_paper", {}, "shortfall", 1, args, dirs)[-6:] == [
        "--load_run", str(elsewhere), "--checkpoint", "0", "--max_iterations", "2"]
    # --also_pack: a later checkpoint (here a copy named model_5) is the last, and the one of iteration 0 (before an
    # adaptor phase, say) travels beside it; an iteration the run never saved (3) is left out, not an error
    (original.parent / "model_5.pt").write_bytes(original.read_bytes())
    screen.main(common + ["--out", str(tmp_path / "pack2"), "--pack_only", "--also_pack", "0", "3"])
    with tarfile.open(tmp_path / "pack2.tar.gz") as tar:
        models = sorted(n for n in tar.getnames() if n.endswith(".pt"))
    assert models == ["shortfall_s1/model_0.pt", "shortfall_s1/model_5.pt"]
