"""The scene's frame: going to the frame a pose is read or keyed at, once, and back."""
from __future__ import annotations

import contextlib

import bpy


def go_to_frame(scene, frame) -> bool:
    """Put ``scene`` on the whole frame ``frame`` (None: leave it), evaluating it only when it
    stands elsewhere (each ``frame_set`` evaluates the whole scene). True when it moved."""
    if frame is None or (scene.frame_current == int(frame) and scene.frame_subframe == 0.0):
        return False
    scene.frame_set(int(frame))
    return True


@contextlib.contextmanager
def scene_at_frame(scene, frame, keep=False):
    """Evaluate ``scene`` at ``frame`` (None: as it is) inside the block, and go back to the
    current frame after it; ``keep``: stay at ``frame`` when the block succeeds (a pose keyed
    there), go back only when it raises."""
    current, subframe = scene.frame_current, scene.frame_subframe
    go = go_to_frame(scene, frame)
    try:
        yield scene
    except BaseException:
        if go:
            scene.frame_set(current, subframe=subframe)
        raise
    if go and not keep:
        scene.frame_set(current, subframe=subframe)


def view_layer_of(scene):
    """The view layer to evaluate ``scene`` through: the context's when ``scene`` is the
    context's scene, else the scene's first (a storyboard run keeps posing its own scene when
    the window shows another)."""
    context = bpy.context
    if context.scene == scene and context.view_layer is not None:
        return context.view_layer
    return scene.view_layers[0]
