"""The browser viewer's picture in docs/viewer.md: a committed policy walking on its task's ground, a fault set live
after 3 s (default: the FR calf locks), the page rendered by a headless Chromium (Debian's package, software
WebGL) at 8 s.

    python -m ftnet.viewer.screenshot --load_run pretrained/go1_ft_acdr --out docs/results/viewer.png
"""

from __future__ import annotations

import argparse
import threading
import time

from ftnet import cli


def main(argv: list[str] | None = None) -> None:
    from ftnet.envs.faults import parse_fault
    from ftnet.viewer.browser import BrowserViewer
    from ftnet.viewer.headless import Browser, free_port
    from ftnet.viewer.session import LiveSession

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--load_run", default="pretrained/go1_ft_acdr")
    p.add_argument("--out", default="docs/results/viewer.png")
    p.add_argument("--fault", default="FR_calf=lock", help="a --fault spec without its onset")
    p.add_argument("--fail_at_s", type=float, default=3.0)
    p.add_argument("--shot_at_s", type=float, default=8.0)
    p.add_argument("--size", nargs=2, type=int, default=(1400, 900), metavar=("W", "H"),
                   help="the browser window, pixels (default 1400 x 900, a laptop's)")
    args = p.parse_args(argv)
    cli.setup_torch("cpu")
    task, ckpt = cli.task_and_checkpoint(None, args.load_run, "logs", -1)
    session = LiveSession(task, ckpt, "cpu")
    viewer = BrowserViewer(session, port=free_port(), host="127.0.0.1")
    threading.Thread(target=viewer.serve, daemon=True).start()
    browser = Browser(*args.size)
    try:
        browser.goto(viewer.url())
        browser.wait_for("document.querySelector('canvas') !== null", 60)
        while session.t < args.fail_at_s:
            time.sleep(0.05)
        for spec in parse_fault(args.fault):
            session.set_fault(spec)
        while session.t < args.shot_at_s:
            time.sleep(0.05)
        session.paused = True
        time.sleep(3.0)  # let the page draw the paused frame
        browser.screenshot(args.out)
        print(f"[ftnet] screenshot written to {args.out} (t = {session.t:.1f} s)")
    finally:
        browser.close()
        viewer.stop()


if __name__ == "__main__":
    main()
