"""Off-screen rendering of a rollout (plain arrays in, a video file out)."""

from simthrow.render.video import RenderInfo, render_throw

__all__ = ["RenderInfo", "render_throw"]
