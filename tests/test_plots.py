"""play.py's figures from a hand-made trajectory."""

from __future__ import annotations

from PIL import Image

from ftnet.plots import _onsets, gait_plot, velocity_plot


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


def test_pngs_written(tmp_path):
    for fn, name in ((velocity_plot, "v.png"), (gait_plot, "g.png")):
        path = fn(records(), tmp_path / name)
        w, h = Image.open(path).size
        assert w > 400 and h > 100
