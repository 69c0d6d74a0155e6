"""The benchmark command runs and writes its JSON (figures are measured, never asserted)."""

from __future__ import annotations

import json

from ftnet import bench


def test_bench_writes_rows(tmp_path):
    out = bench.main(["--tasks", "go1_flat", "--num_envs", "4", "--steps", "3", "--ppo_only_iterations", "1",
                      "--device", "cpu", "--json", str(tmp_path / "b.json")])
    data = json.loads((tmp_path / "b.json").read_text())
    assert data == json.loads(json.dumps(out))
    row = data["rows"][0]
    assert {"task", "num_envs", "physics_steps_per_s", "env_steps_per_s", "ppo_only_ms_per_iter",
            "gpu_mem_gb"} <= set(row)
    assert row["task"] == "go1_flat" and row["num_envs"] == 4 and data["card"] == "cpu"
