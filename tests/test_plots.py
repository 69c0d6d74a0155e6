"""play.py's figures from a hand-made trajectory."""

from __future__ import annotations

from PIL import Image

from ftnet.plots import _falls, _onsets, gait_plot, learning_curve_plot, velocity_plot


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


def test_learning_curve_png_has_a_panel_per_tag(tmp_path):
    curve = {"Train/mean_reward": [[i, 0.1 * i] for i in range(10)],
             "Loss/adaptor": [[i, 1.0 / (i + 1)] for i in range(10)]}
    path = learning_curve_plot({"a": curve, "b": curve}, ["Train/mean_reward", "Loss/adaptor"], tmp_path / "c.png")
    w, h = Image.open(path).size
    assert w == int(2 * 3.6 * 110) and h == int(3 * 110)
