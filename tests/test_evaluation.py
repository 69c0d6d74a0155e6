"""Table II metrics on scripted policies, against values known by construction; the table command end to end."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch

from ftnet.evaluation.protocols import EvalCfg, final_deviation, make_eval_env, recovery_trials

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SMALL = EvalCfg(fd_trials_per_leg=1, fd_timeout_s=2.0, ssr_trials=4, dyn_trials=4, onset_s=0.5, recovery_s=1.0,
                hold_s=0.5, walk_s=1.0)


def still(env):
    """Holds the default pose: never moves."""
    return lambda obs: torch.zeros(env.num_envs, 12)


def lie_down(env):
    """Folds every leg (thighs forward to 1.6 rad, calves to -2.8 rad): the trunk ends on the ground."""
    a = torch.zeros(env.num_envs, 12)
    a[:, [1, 4, 7, 10]] = (1.6 - env.default_dof_pos[[1, 4, 7, 10]]) / 0.25
    a[:, [2, 5, 8, 11]] = (-2.8 - env.default_dof_pos[[2, 5, 8, 11]]) / 0.25
    return lambda obs: a


@pytest.fixture(scope="module")
def eval_env(ft_task):
    return make_eval_env(ft_task, 4, "cpu", SMALL)


def test_still_robot_has_no_deviation_and_no_locomotion(eval_env):
    fd = final_deviation(eval_env, still(eval_env), 0.3, SMALL)
    assert fd["arrived"] == 0 and fd["FD"] < 0.02  # it never walks, so it never drifts sideways
    # the heading at the end is the mean yaw rate times the trial's time (none arrives: all run fd_timeout_s);
    # a standing robot on a weak calf sags and turns a little (up to 0.08 rad here)
    for yaw, rate in zip(fd["yaw_end_per_trial"], fd["yaw_rate_per_trial"]):
        assert abs(yaw - rate * SMALL.fd_timeout_s) < 0.01 and abs(yaw) < 0.2
    assert torch.allclose(eval_env.motor_strength[:, [2, 5, 8, 11]].diagonal(), torch.full((4,), 0.3))
    dyn = recovery_trials(eval_env, still(eval_env), (SMALL.speed, 0.0, 0.0), SMALL, SMALL.walk_s)
    ftl = dyn["recovered"] & (dyn["mean_speed"] >= SMALL.speed_share * SMALL.speed)
    assert ftl.float().mean().item() == 0.0  # FTL 0 %
    assert dyn["mean_speed"].abs().max() < 0.05


def test_fallen_robot_never_recovers(eval_env):
    ssr = recovery_trials(eval_env, lie_down(eval_env), (0.0, 0.0, 0.0), SMALL, SMALL.hold_s)
    assert ssr["recovered"].float().mean().item() == 0.0  # SsR 0 %
    assert torch.all(eval_env.base_height < SMALL.min_height)


def test_recovery_trials_show_each_step_to_an_observer(eval_env):
    """``observe(k, obs, fell)`` sees, after every step k, the very observation the policy chose that step's action
    from, and the fallen worlds so far; the trial spans onset + recovery window + walk, (0.5 + 1.0 + 1.0) / 0.02 =
    125 steps."""
    seen_by_policy, seen_by_observer = [], []

    def policy(obs):
        seen_by_policy.append(obs)
        return torch.zeros(eval_env.num_envs, 12)

    dyn = recovery_trials(eval_env, policy, (0.0, 0.0, 0.0), SMALL, SMALL.walk_s,
                          observe=lambda k, obs, fell: seen_by_observer.append((k, obs, fell.clone())))
    assert [k for k, _, _ in seen_by_observer] == list(range(1, 126))
    assert all(a is b for a, (_, b, _) in zip(seen_by_policy, seen_by_observer))
    assert not seen_by_observer[-1][2].any() and not dyn["fell"].any()  # standing on three calves: nobody falls
    assert dyn["onset"].tolist() == [25] * 4 and dyn["window_end"].tolist() == [75] * 4


def test_each_trial_breaks_a_calf_of_its_leg(eval_env):
    recovery_trials(eval_env, still(eval_env), (0.0, 0.0, 0.0), SMALL, 0.0)
    s = eval_env.motor_strength
    assert torch.equal(s[:, [2, 5, 8, 11]], torch.eye(4) * 0.0 + (1 - torch.eye(4)))  # world k: leg k's calf at 0


def test_table_command_end_to_end(tmp_path):
    import train
    from ftnet.evaluation import table2 as ftnet_eval

    logdir = tmp_path / "logs"
    train.main(["--task", "go1_ft_drparam", "--num_envs", "4", "--max_iterations", "2", "--device", "cpu",
                "--logdir", str(logdir)])
    out = ftnet_eval.main(["--variant", "drparam=go1_ft_drparam", "--logdir", str(logdir), "--device", "cpu",
                           "--out", str(tmp_path / "table2"), "--quick", "--terrains", "slope"])
    data = json.loads((tmp_path / "table2.json").read_text())
    row = data["variants"]["drparam"]
    assert set(row) >= {"FD_0.3", "FD_0.1", "SsR", "DynR", "FTL"} and 0.0 <= row["SsR"] <= 100.0
    md = (tmp_path / "table2.md").read_text()
    assert "| drparam |" in md and "SsR [%]" in md
    assert set(row["terrains"]["slope"]) == {"DynR", "FTL", "DynR_ci95", "FTL_ci95"} and "slope DynR / FTL [%]" in md
    assert out["variants"]["drparam"]["task"] == "go1_ft_drparam"


@pytest.mark.parametrize("yaw, expected", [
    (0.2, -0.1),          # turned 0.2 rad left: turn right at 0.5 x 0.2
    (-0.4, 0.2),
    (3.0, -1.0),          # 0.5 x 3.0 = 1.5, clipped to the trained range
    (2 * torch.pi + 0.2, -0.1),  # headings wrap
    (-3.1, 1.0),
])
def test_heading_hold_command(yaw, expected):
    from ftnet.envs.math import heading_command

    assert heading_command(torch.tensor([yaw]), 0.5).item() == pytest.approx(expected, abs=1e-5)


def test_success_rates_per_failed_leg():
    from ftnet.evaluation.protocols import per_leg

    # worlds 0..7 broke FR, FL, RR, RL, FR, FL, RR, RL; FR succeeded twice, FL never, RR once, RL twice
    ok = torch.tensor([1, 0, 1, 1, 1, 0, 0, 1], dtype=torch.bool)
    assert per_leg(ok) == {"FR": 100.0, "FL": 0.0, "RR": 50.0, "RL": 100.0}


def test_onsets_spread_over_each_legs_trials():
    from ftnet.evaluation.protocols import onset_steps

    # 8 worlds = 2 trials per leg; onsets at 2.0 s and 2.5 s, dt 0.02 s: steps 100 and 125
    assert onset_steps(8, 2.0, 0.5, 0.02).tolist() == [100] * 4 + [125] * 4
    # 12 worlds = 3 trials per leg over 0.4 s: 2.0, 2.2, 2.4 s
    assert onset_steps(12, 2.0, 0.4, 0.02).tolist() == [100] * 4 + [110] * 4 + [120] * 4
    assert onset_steps(4, 2.0, 0.5, 0.02).tolist() == [100] * 4  # one trial per leg: at onset_s


@pytest.mark.parametrize("k, n, lo, hi", [
    (32, 64, 38.1, 61.9),   # p = 0.5: centre 0.5, half-width 1.96 sqrt(1/256 + 1.96^2 / 16384) / 1.06 = 0.119
    (64, 64, 94.3, 100.0),  # all succeed: lower bound (1 + z^2/2n - z^2/2n) / (1 + z^2/n) = 1 / 1.0600 = 0.943
    (0, 64, 0.0, 5.7),      # none succeed: the mirror image
    (0, 0, 0.0, 100.0),     # no trials: nothing known
])
def test_wilson_interval_by_hand(k, n, lo, hi):
    from ftnet.evaluation.protocols import wilson_interval

    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=0.05) and got[1] == pytest.approx(hi, abs=0.05)


def test_rates_carry_their_interval_into_the_table():
    from ftnet.evaluation.table2 import markdown_table
    from ftnet.evaluation.protocols import rate_with_interval

    rate, ci = rate_with_interval(torch.tensor([True] * 32 + [False] * 32))
    assert rate == 50.0 and ci == pytest.approx([38.1, 61.9], abs=0.05)
    row = {"FD_0.3": 0.05, "FD_0.1": 0.14, "SsR": 100.0, "SsR_ci95": [94.3, 100.0], "DynR": 50.0,
           "DynR_ci95": ci, "FTL": 50.0}  # FTL without an interval: an older result, printed as it was
    md = markdown_table({"ftnet": row}, "T")
    assert "| ftnet | 0.050 | 0.140 | 100.0 [94.3, 100.0] | 50.0 [38.1, 61.9] | 50.0 |" in md


def _walk_on(recovered: list[bool], duty: list[list[float]], load: bool = True) -> dict:
    """A recovery result with these duty factors after the window; ``load``: each foot's mean force 100 N x its duty."""
    out = {"recovered": torch.tensor(recovered), "duty_after": torch.tensor(duty)}
    return {**out, "load_after": 100.0 * out["duty_after"]} if load else out


def test_gait_after_a_complete_failure_by_hand():
    """Eight trials, world k breaking leg k % 4 (FR, FL, RR, RL, FR, FL, RR, RL); 0, 1, 3, 4, 7 recovered. On three
    feet: 0 (FR up), 3 (RL at 0.1), 4 (FR at 0.2); not 1 (FL still in use at 0.3) nor 7 (FL held up beside RL):
    3 of 5 = 60 %, the failed feet's duty (0 + 0.3 + 0.1 + 0.2 + 0) / 5 = 0.12 and, with each foot's force
    proportional to its duty, their load share (0 / 1.7 + 0.3 / 2.1 + 0.1 / 1.6 + 0.2 / 2.3 + 0 / 1.0) / 5 = 0.05846.
    By leg: FR 2 of 2, FL 0 of 1, RR none recovered, RL 1 of 2. Pooled with a second seed (no forces recorded)
    whose one recovered FR trial walks on three feet (FR 0.0): 4 of 6 = 66.7 %, duty (0.12 x 5 + 0) / 6 = 0.1, no
    load share; FR 3 of 3 with FR's own duty (0 + 0.2 + 0) / 3."""
    from ftnet.evaluation.protocols import _after_failure_over_seeds, gait_after_failure
    from ftnet.evaluation.table2 import _three_feet

    a = gait_after_failure(_walk_on([True, True, False, True, True, False, False, True],
                                    [[0.0, 0.6, 0.5, 0.6], [0.6, 0.3, 0.6, 0.6], [0.0] * 4, [0.5, 0.5, 0.5, 0.1],
                                     [0.2, 0.7, 0.7, 0.7], [0.0] * 4, [0.0] * 4, [0.5, 0.0, 0.5, 0.0]]))
    assert (a["recovered_trials"], a["three_feet_trials"]) == (5, 3)
    assert a["three_feet"] == pytest.approx(60.0) and a["failed_foot_duty"] == pytest.approx(0.12)
    legs = a["per_leg"]
    assert [legs[leg]["three_feet"] for leg in ("FR", "FL", "RL")] == pytest.approx([100.0, 0.0, 50.0])
    assert legs["RR"]["three_feet"] is None and legs["RR"]["duty"] is None
    assert legs["FR"]["duty"] == pytest.approx({"FR": 0.1, "FL": 0.65, "RR": 0.6, "RL": 0.65})
    assert legs["RL"]["failed_foot_duty"] == pytest.approx(0.05)
    assert a["failed_foot_load"] == pytest.approx((0.3 / 2.1 + 0.1 / 1.6 + 0.2 / 2.3) / 5)
    b = gait_after_failure(_walk_on([True, False, False, False], [[0.0, 0.5, 0.5, 0.5]] + [[0.0] * 4] * 3,
                                    load=False))
    both = _after_failure_over_seeds([a, b])
    assert (both["recovered_trials"], both["three_feet_trials"]) == (6, 4)
    assert both["three_feet"] == pytest.approx(200.0 / 3) and both["failed_foot_duty"] == pytest.approx(0.1)
    assert both["per_leg"]["FR"]["three_feet"] == pytest.approx(100.0)
    assert both["per_leg"]["FR"]["duty"]["FR"] == pytest.approx(0.2 / 3)
    assert both["per_leg"]["RR"]["three_feet"] is None and "failed_foot_load" not in both
    assert _three_feet({"after_failure": a}) == "60.0 (0.12, 0.06)" and _three_feet({}) == "-"
    assert _three_feet({"after_failure": both}) == "66.7 (0.10)"


def test_speed_on_three_feet_against_the_other_recovered_trials_by_hand():
    """Four trials (FR, FL, RR, RL failed), the first three recovered: FR held up (three feet) at 0.10 m/s, FL still
    in use at 0.30, RR held up at 0.20, the fallen RL trial at 0.35 does not count. On three feet (0.10 + 0.20) / 2 =
    0.15, otherwise 0.30; by leg FR 0.10 / none, FL none / 0.30. Pooled with a seed whose one FR trial walks on three
    at 0.25: on three (0.15 x 2 + 0.25) / 3 = 0.1833, otherwise 0.30 from the first seed's one trial."""
    from ftnet.evaluation.protocols import _after_failure_over_seeds, gait_after_failure

    a = gait_after_failure({**_walk_on([True, True, True, False], [[0.0, 0.6, 0.6, 0.6], [0.6, 0.5, 0.6, 0.6],
                                                                   [0.6, 0.6, 0.0, 0.6], [0.0] * 4]),
                            "mean_speed": torch.tensor([0.10, 0.30, 0.20, 0.35])})
    assert a["three_feet_trials"] == 2
    assert a["speed_on_three"] == pytest.approx(0.15) and a["speed_otherwise"] == pytest.approx(0.30)
    assert (a["per_leg"]["FR"]["speed_on_three"], a["per_leg"]["FR"]["speed_otherwise"]) == (pytest.approx(0.10), None)
    assert (a["per_leg"]["FL"]["speed_on_three"], a["per_leg"]["FL"]["speed_otherwise"]) == (None, pytest.approx(0.30))
    b = gait_after_failure({**_walk_on([True], [[0.0, 0.6, 0.6, 0.6]]), "mean_speed": torch.tensor([0.25])})
    both = _after_failure_over_seeds([a, b])
    assert both["speed_on_three"] == pytest.approx(0.55 / 3) and both["speed_otherwise"] == pytest.approx(0.30)
    assert both["per_leg"]["RL"]["speed_on_three"] is None
    assert "speed_on_three" not in _after_failure_over_seeds([a, gait_after_failure(_walk_on([True], [[0.0] * 4]))])


def test_table_groups_split_table2_from_the_heuristic_benchmark():
    """The paper's two tables: Table II compares policy inputs under FT-Net's reward (ftnet, encnetparam, netparam,
    drparam); the heuristic benchmark compares heuristic terms with FT-Net's policy (ftnet, none, gcpo, acdr).
    go1_ft belongs to both; with a single heuristic variant there is one table."""
    from ftnet.evaluation.table2 import HEURISTIC_BENCHMARK_TITLE, policy_architecture, table_groups
    from ftnet.registry import load_task

    names = {"ftnet": "go1_ft", "encnetparam": "go1_ft_encnetparam", "netparam": "go1_ft_netparam",
             "drparam": "go1_ft_drparam", "none": "go1_ft_noheur", "gcpo": "go1_ft_gcpo", "acdr": "go1_ft_acdr"}
    tasks = {n: load_task(t) for n, t in names.items()}
    assert {n: policy_architecture(t) for n, t in tasks.items()} == {
        "ftnet": "ftnet", "encnetparam": "encnetparam", "netparam": "netparam", "drparam": "drparam",
        "none": "ftnet", "gcpo": "ftnet", "acdr": "ftnet"}
    assert table_groups(tasks, "T") == [("T", ["ftnet", "encnetparam", "netparam", "drparam"]),
                                        (HEURISTIC_BENCHMARK_TITLE, ["ftnet", "none", "gcpo", "acdr"])]
    baselines = {n: tasks[n] for n in ("ftnet", "netparam", "drparam")}
    assert table_groups(baselines, "T") == [("T", ["ftnet", "netparam", "drparam"])]
    # two benchmark variants and no row with FT-Net's heuristic terms: the benchmark table alone, no empty Table II
    pair = {n: tasks[n] for n in ("gcpo", "acdr")}
    assert table_groups(pair, "T") == [(HEURISTIC_BENCHMARK_TITLE, ["gcpo", "acdr"])]


def _seed_row(seed, ssr, dyn_fr, duty_rr, feet, fd):
    """An evaluate() row by hand: 64 trials per rate, FR's DynR as given and the other legs' 100 %."""
    legs = ("FR", "FL", "RR", "RL")
    dyn = {"FR": dyn_fr, "FL": 100.0, "RR": 100.0, "RL": 100.0}
    rates = {"SsR": ssr, "DynR": sum(dyn.values()) / 4, "FTL": sum(dyn.values()) / 4,
             "per_leg": {"SsR": dict.fromkeys(legs, ssr), "DynR": dyn, "FTL": dyn}}
    gait = {"feet_in_use": feet, "duty": {"FR": 0.6, "FL": 0.6, "RR": duty_rr, "RL": 0.5},
            "load_n": dict.fromkeys(legs, 30.0), "foot_offset_m": dict.fromkeys(legs, [0.1 * seed, 0.0]),
            "mean_vx": 0.3, "yaw_rate": 0.01,
            # seed 1 trots (nothing airborne, 4 % in phase), seed 2 pronks (airborne 40 %, in phase 90 %)
            "airborne_share": 0.4 * (seed - 1), "in_phase_share": 0.04 if seed == 1 else 0.9,
            "diagonal_share": 0.6 if seed == 1 else 0.0, "natural": seed == 1}
    return {"seed": seed, "checkpoint": f"s{seed}/model_9.pt", "FD_0.3": fd, "FD_0.1": 2 * fd, **rates,
            "gait": gait, "encoder": {**rates, "SsR": 100.0}}


def test_a_variant_over_seeds_is_their_mean_with_pooled_intervals_and_spread():
    """Seed 1: SsR 100 %, FR's DynR 0 % (DynR 75 %), RR held up (duty 0, 3 feet in use); seed 2: SsR 50 %, every
    leg 100 %, four feet. The row: SsR 75 %, with the Wilson interval of 96 of 128 pooled trials: p = 0.75,
    centre 0.75 + 1.96^2 / 256 = 0.76501, half-width 1.96 sqrt(0.75 * 0.25 / 128 + 1.96^2 / 65536) = 0.07650,
    scale 1 + 1.96^2 / 128 = 1.03001: [66.8, 81.7]. DynR (75 + 100) / 2 = 87.5, FR's 50 %; FD the mean; RR's duty
    the mean 0.25 and its minimum 0; the row walks on 3 feet, the fewest of its seeds. Its gait pattern: airborne
    (0 + 0.4) / 2 = 0.2, in phase (0.04 + 0.9) / 2 = 0.47, and not natural, since seed 2 pronks."""
    from ftnet.evaluation.protocols import EvalCfg, over_seeds

    rows = [_seed_row(1, 100.0, 0.0, 0.0, 3, 0.2), _seed_row(2, 50.0, 100.0, 0.5, 4, 0.4)]
    r = over_seeds(rows, EvalCfg())
    assert r["SsR"] == 75.0 and r["SsR_ci95"] == pytest.approx([66.8, 81.7], abs=0.05)
    assert r["DynR"] == 87.5 and r["per_leg"]["DynR"]["FR"] == 50.0 and r["per_leg"]["DynR"]["FL"] == 100.0
    assert r["FD_0.3"] == pytest.approx(0.3) and r["FD_0.1"] == pytest.approx(0.6)
    assert r["spread"]["SsR"] == [50.0, 100.0] and r["spread"]["per_leg"]["DynR"]["FR"] == [0.0, 100.0]
    assert r["spread"]["FD_0.3"] == [0.2, 0.4] and r["spread"]["feet_in_use"] == [3, 4]
    g = r["gait"]
    assert g["feet_in_use"] == 3 and g["feet_in_use_per_seed"] == [3, 4]
    assert g["duty"]["RR"] == pytest.approx(0.25) and g["duty_min"]["RR"] == 0.0 and g["duty_min"]["FR"] == 0.6
    assert g["foot_offset_m"]["FR"] == pytest.approx([0.15, 0.0])  # seeds 0.1 and 0.2 m ahead of the COM
    assert g["airborne_share"] == pytest.approx(0.2) and g["in_phase_share"] == pytest.approx(0.47)
    assert g["airborne_share_per_seed"] == [0.0, 0.4] and g["natural"] is False and g["walks"] is True
    assert r["encoder"]["SsR"] == 100.0 and r["encoder"]["SsR_ci95"] == pytest.approx([97.1, 100.0], abs=0.05)
    assert r["spread"]["encoder"]["DynR"] == [75.0, 100.0]
    assert [s["seed"] for s in r["seeds"]] == [1, 2]
    one = over_seeds(rows[:1], EvalCfg())  # one seed: its own figures, interval over its 64 trials
    assert one["SsR"] == 100.0 and one["SsR_ci95"] == pytest.approx([94.3, 100.0], abs=0.05)
    assert one["gait"]["duty"] == rows[0]["gait"]["duty"] and one["spread"]["DynR"] == [75.0, 75.0]


def test_a_row_with_a_seed_that_does_not_walk_says_so():
    """Seed 2 sits still (mean speed 0.001 of 0.35 m/s commanded): its contact pattern (never airborne, never in
    phase) would pass the natural line, but the row's gait is not natural, and its table cell says why."""
    from ftnet.evaluation.protocols import EvalCfg, over_seeds
    from ftnet.evaluation.table2 import _pattern

    rows = [_seed_row(1, 100.0, 100.0, 0.5, 4, 0.4), _seed_row(2, 100.0, 0.0, 0.0, 2, 0.0)]
    rows[0]["gait"]["walks"] = True
    rows[1]["gait"].update(mean_vx=0.001, airborne_share=0.0, in_phase_share=0.0, diagonal_share=0.0, walks=False,
                           natural=False)
    g = over_seeds(rows, EvalCfg())["gait"]
    assert g["walks"] is False and g["natural"] is False
    assert _pattern({"gait": g}) == "0.00 / 0.02 / 0.30, no (a seed does not walk)"
    assert _pattern({"gait": over_seeds(rows[:1], EvalCfg())["gait"]}) == "0.00 / 0.04 / 0.60, yes"


def test_several_seed_row_prints_spread_and_each_seeds_feet():
    from ftnet.evaluation.table2 import markdown_table
    from ftnet.evaluation.protocols import EvalCfg, over_seeds

    r = over_seeds([_seed_row(1, 100.0, 0.0, 0.0, 3, 0.2), _seed_row(2, 50.0, 100.0, 0.5, 4, 0.4)], EvalCfg())
    md = markdown_table({"ftnet": r}, "T")
    assert ("| ftnet (2 seeds) | 0.300 (0.20-0.40) | 0.600 (0.40-0.80) | 75.0 [66.8, 81.7] (50.0-100.0) | "
            "87.5 [80.7, 92.2] (75.0-100.0) |") in md
    assert "| 3, 4: min 0.60 / 0.60 / 0.00 / 0.50 | 0.20 / 0.47 / 0.30, no | 100.0 / 87.5 / 87.5 |" in md and "E_theta(mu)" in md


def test_variant_names_several_trainings():
    from ftnet.evaluation.table2 import parse_variant

    assert parse_variant("ftnet=go1_ft:run_a,go1_ft:run_b") == ("ftnet", [("go1_ft", "run_a"), ("go1_ft", "run_b")])
    assert parse_variant("acdr=go1_ft_acdr") == ("acdr", [("go1_ft_acdr", None)])
    assert parse_variant("ftnet=pretrained/go1_ft,pretrained/go1_ft_s2") == (
        "ftnet", [(None, "pretrained/go1_ft"), (None, "pretrained/go1_ft_s2")])


def test_checkpoint_seed_from_the_checkpoint_or_its_config(tmp_path):
    from ftnet.cli import checkpoint_seed

    torch.save({"task": "go1_ft", "seed": 7}, tmp_path / "a.pt")
    assert checkpoint_seed(tmp_path / "a.pt") == 7
    run = tmp_path / "run"
    run.mkdir()
    torch.save({"task": "go1_ft"}, run / "model_9.pt")
    assert checkpoint_seed(run / "model_9.pt") is None
    (run / "config.json").write_text(json.dumps({"task": "go1_ft", "env": {"seed": 3}}))
    assert checkpoint_seed(run / "model_9.pt") == 3
    assert checkpoint_seed(ROOT / "pretrained" / "go1_ft_s2" / "model_1149.pt") == 2


def test_seeds_of_an_ftnet_variant_end_to_end(tmp_path):
    """Two trainings of go1_ft (seeds 3 and 4, one iteration each) as one variant, with E_theta's rates beside."""
    import train
    from ftnet.evaluation import table2 as ftnet_eval

    logdir = tmp_path / "logs"
    for seed in (3, 4):
        train.main(["--task", "go1_ft", "--num_envs", "4", "--max_iterations", "1", "--device", "cpu", "--seed",
                    str(seed), "--logdir", str(logdir), "--run_name", f"s{seed}", "--adaptor_iterations", "0"])
    out = ftnet_eval.main(["--variant", "ftnet=go1_ft:s3,go1_ft:s4", "--logdir", str(logdir), "--device", "cpu",
                           "--out", str(tmp_path / "t"), "--quick", "--with_encoder"])
    row = out["variants"]["ftnet"]
    assert [s["seed"] for s in row["seeds"]] == [3, 4] and len(row["checkpoint"]) == 2
    assert set(row["seeds"][0]["encoder"]) >= {"SsR", "DynR", "FTL", "per_leg"} and "encoder" in row
    assert row["SsR"] == pytest.approx((row["seeds"][0]["SsR"] + row["seeds"][1]["SsR"]) / 2)
    assert "| ftnet (2 seeds) |" in (tmp_path / "t.md").read_text()
