"""The desktop viewer of ``play.py --viewer native``: MuJoCo's own passive viewer on a
:class:`ftnet.viewer.session.LiveSession`, with the keys of :data:`ftnet.viewer.session.KEYS` (the browser viewer's)."""

from __future__ import annotations

import os

from ftnet.viewer.session import LiveSession, apply_key, run

GLFW_KEYS = {265: "arrowup", 264: "arrowdown", 263: "arrowleft", 262: "arrowright", 268: "home", 269: "end",
             260: "insert", 261: "delete", 259: "backspace", 32: "space", 257: "enter",
             **{ord(str(d)): str(d) for d in range(10)}}
"""GLFW key codes (what MuJoCo's viewer passes to ``key_callback``) -> the names of KEYS."""


def has_display() -> bool:
    """Whether a desktop window can open here (an X11 or Wayland display)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def serve(session: LiveSession, max_steps: int | None = None) -> int:
    """Open the passive viewer and run the session until its window closes."""
    import mujoco
    import mujoco.viewer

    m = session.env.mjm
    d = mujoco.MjData(m)

    def key(code: int) -> None:
        name = GLFW_KEYS.get(code)
        if name is not None:
            apply_key(session, name)

    with mujoco.viewer.launch_passive(m, d, key_callback=key) as viewer:
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        viewer.cam.trackbodyid = m.body("trunk").id
        viewer.cam.distance, viewer.cam.elevation = 1.5, -15.0

        def on_step(s: LiveSession) -> None:
            d.qpos[:], d.qvel[:] = s.world_state()
            mujoco.mj_forward(m, d)
            viewer.sync()

        return run(session, on_step, should_stop=lambda: not viewer.is_running(), max_steps=max_steps)
