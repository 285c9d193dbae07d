"""`collabots bag render FILE [-o out.gif|out.mp4]`: an animation of a bag's run (collabots_ros/viz/render.py)."""
from __future__ import annotations

HELP = "an animation (GIF or MP4) of a bag's run from its ground truth and robot states"


def main(argv: list[str]) -> int:
    from collabots_ros.viz.render import main as render_main
    return render_main(argv)
