"""The README's quickstart, command by command, with small step counts: the front door cannot rot."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def quickstart_commands() -> list[str]:
    """The ``python ...`` lines of the fenced block after the README's quickstart marker."""
    text = (ROOT / "README.md").read_text()
    start = text.index("<!-- quickstart")
    block = text[start:].split("```bash\n", 1)[1].split("```", 1)[0]
    return [line for line in block.splitlines() if line.startswith("python ")]


def shrink(cmd: str, out: Path) -> list[str]:
    """The command with 30 policy steps, the fault at 0.2 s, 4 quick trials, and its outputs under ``out``."""
    cmd = re.sub(r"--steps \d+", "--steps 30", cmd)
    cmd = re.sub(r"(--fault \w+=[\d.]+)@[\d.]+", r"\1@0.2", cmd)
    cmd = re.sub(r"--trials \d+", "--trials 4 --quick", cmd)
    cmd = cmd.replace(" out/", f" {out}/")
    args = shlex.split(cmd)
    return [sys.executable, *args[1:]]


def test_readme_quickstart_runs(tmp_path):
    cmds = quickstart_commands()
    assert len(cmds) >= 3 and any("play.py" in c for c in cmds) and any("ftnet.eval " in c for c in cmds)
    for cmd in cmds:
        args = shrink(cmd, tmp_path)
        r = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, f"{cmd}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    # what the commands promise: the plots of each play and the evaluation's table with its gait
    assert (tmp_path / "acdr" / "velocity.png").is_file() and (tmp_path / "acdr" / "gait.png").is_file()
    assert (tmp_path / "go1_ft" / "gait.png").is_file()
    table = (tmp_path / "eval.md").read_text()
    assert "acdr" in table and "feet in use" in table
