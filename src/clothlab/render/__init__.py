"""Cameras, the batched z-buffer rasterizer and pixel <-> world conversion."""

from clothlab.render.camera import Camera
from clothlab.render.renderer import Appearance, Occluders, Renderer, RenderOutput

__all__ = ["Appearance", "Camera", "Occluders", "RenderOutput", "Renderer"]
