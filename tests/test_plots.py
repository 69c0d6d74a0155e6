"""play.py's figures from a hand-made trajectory."""

from __future__ import annotations

from PIL import Image

from ftnet.evaluation.plots import _falls, _onsets, gait_plot, learning_curve_plot, velocity_plot


def records():
    out = []
    for k in range(100):
        t = (k + 1) * 0.02
        alpha = [1.0] * 12
        if t >= 1.0:
            alpha[2] = 0.0  # FR_calf fails at 1 s
        trot = (k // 10) % 2 == 0
        out.append({"t": t, "cmd": [0.35, 0.0, 0.0], "base_lin_vel": [0.3, 0.0, 0.0], "alpha": alpha,
                    "contacts": [int(trot), int(not trot), int(not trot), int(trot)]})
    return out


def test_onset_found():
    (t, name), = _onsets(records())
    assert abs(t - 1.0) < 1e-9 and name == "FR_calf alpha=0.00"


def test_fall_found():
    recs = records()
    assert _falls(recs) == []
    recs[59]["terminated"] = True  # the step ending at t = 1.2 s
    assert _falls(recs) == [1.2]


def test_pngs_written(tmp_path):
    recs = records()
    recs[59]["terminated"] = True
    for fn, name in ((velocity_plot, "v.png"), (gait_plot, "g.png")):
        path = fn(recs, tmp_path / name)
        w, h = Image.open(path).size
        assert w > 400 and h > 100


def test_gait_plot_says_what_its_marks_mean():
    """The legend names the bars (a foot on the ground) and, where the record has them, the failure and the fall."""
    from ftnet.evaluation.plots import gait_figure

    recs = records()
    labels = lambda fig: [t.get_text() for t in fig.axes[0].get_legend().get_texts()]  # noqa: E731
    assert labels(gait_figure(recs)) == ["foot on the ground", "motor failure"]
    recs[59]["terminated"] = True
    assert labels(gait_figure(recs)) == ["foot on the ground", "motor failure", "fell (world reset)"]
    healthy = [{**r, "alpha": [1.0] * 12} for r in records()]
    assert labels(gait_figure(healthy)) == ["foot on the ground"]


def test_learning_curve_png_has_a_panel_per_tag(tmp_path):
    curve = {"Train/mean_reward": [[i, 0.1 * i] for i in range(10)],
             "Loss/adaptor": [[i, 1.0 / (i + 1)] for i in range(10)]}
    path = learning_curve_plot({"a": curve, "b": curve}, ["Train/mean_reward", "Loss/adaptor"], tmp_path / "c.png")
    w, h = Image.open(path).size
    assert w == int(2 * 3.6 * 110) and h == int(3 * 110)


def test_plot_curves_puts_runs_on_samples_and_leaves_the_resume_restart_out(tmp_path):
    """ftnet.evaluation.plot_curves: x is env steps (iteration x worlds x 24), and the episode statistics of the
    resume_gap iterations after a chunk boundary are left out (NaN), other tags kept."""
    import json
    import math


    from ftnet.evaluation import plot_curves as mod

    # two chunks, iterations 0-3 and 4-9 (resumed at 4), 1000 worlds x go1_ft's 24 steps: 24,000 per iteration
    result = {"task": "go1_ft", "num_envs": 1000, "chunks": [{"iterations": 4, "last_iteration": 3}, {"iterations": 6, "last_iteration": 9}],
              "learning_curve": {"Train/mean_reward": [[i, float(i)] for i in range(10)],
                                 "Loss/value": [[i, 1.0] for i in range(10)]}}
    assert mod.resume_starts(result) == [4]
    reward = mod.curve_by_samples(result, "Train/mean_reward", resume_gap=3)
    assert [x for x, _ in reward] == [0.024 * i for i in range(10)]
    assert [i for i, (_, v) in enumerate(reward) if math.isnan(v)] == [4, 5, 6]
    assert [v for _, v in mod.curve_by_samples(result, "Loss/value", resume_gap=3)] == [1.0] * 10
    (tmp_path / "r.json").write_text(json.dumps(result))
    out = mod.main([str(tmp_path / "c.png"), f"a={tmp_path / 'r.json'}", "--tags", "Train/mean_reward"])
    assert Image.open(out).size[0] > 100


def test_collect_result_writes_json_that_reads_back_the_same():
    """ftnet.evaluation.collect_result's compact layout (one line per learning-curve tag) is still plain JSON."""
    import json


    from ftnet.evaluation import collect_result as mod

    out = {"task": "go1_ft", "chunks": [{"run": "a", "iterations": 2}], "play": None,
           "learning_curve": {"Train/mean_reward": [[0, 1.5], [1, 2.25]], "Loss/value": [[0, -0.5]]}}
    text = mod.dumps(out)
    assert json.loads(text) == out
    assert len(text.splitlines()) < 20 and '"Train/mean_reward": [[0,1.5],[1,2.25]]' in text


def test_fault_contacts_counts_windows_by_hand_and_stops_at_the_fall():
    """scripts/heuristics/fault_contacts.py on a hand-made play record at 50 Hz (t = k / 50): FR_calf fails at 2 s, the episode
    ends at 3.5 s. Before the onset FR, FL, RL touch at every step and RR never; in [2, 3) s FR is up and RR
    touches at k = 120 and 121 (2 of 50 steps); from 3 s FR touches at even k (k = 150..174: 13 of 25 steps).
    Records after the end (a new episode, all feet down) must not count."""
    from conftest import load_script

    mod = load_script("heuristics/fault_contacts")
    recs = []
    for k in range(1, 201):
        t = k / 50
        if t >= 3.5:
            c = [1, 1, 1, 1]
        elif t < 2.0:
            c = [1, 1, 0, 1]
        elif t < 3.0:
            c = [0, 1, int(k in (120, 121)), 1]
        else:
            c = [int(k % 2 == 0), 1, 0, 1]
        recs.append({"t": t, "contacts": c})
    play = {"summary": {"faults": ["FR_calf=0.0@2.0"], "terminated_at_s": 3.5}, "records": recs}
    r = mod.contact_shares(play, [-2.0, 0.0, 1.0, 2.0, 5.0])
    w = r["windows"]
    assert [x["steps"] for x in w] == [99, 50, 25, 0]
    assert w[0]["contact_share"] == {"FR": 1.0, "FL": 1.0, "RR": 0.0, "RL": 1.0}
    assert w[1]["contact_share"] == {"FR": 0.0, "FL": 1.0, "RR": 0.04, "RL": 1.0}
    assert w[2]["contact_share"]["FR"] == 13 / 25 and w[2]["contact_share"]["RR"] == 0.0
    assert w[3]["contact_share"] is None
    assert r["steps_after_onset"] == 75
    assert r["contact_steps_after_onset"] == {"FR": 13, "FL": 75, "RR": 2, "RL": 75}
