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


def evaluate_at_frame(scene, frame, obj) -> None:
    """Have ``obj``'s pose be ``scene``'s animation at ``frame`` (None: leave it), as a
    ``frame_set`` there would: the scene goes to the frame when it stands elsewhere; on the
    frame already, only ``obj``'s animation is evaluated again (an artist's unkeyed edit, a
    Clear Transform or a script's ``frame_current`` are not what the frame's keys hold),
    far cheaper than evaluating the scene."""
    if frame is None or go_to_frame(scene, frame):
        return
    evaluate_animation(scene, obj)


def evaluate_animation(scene, obj) -> None:
    """Evaluate ``obj``'s animation again at ``scene``'s frame (its keys, F-curve modifiers,
    NLA and drivers over the values set on it), and the scene's dependents."""
    obj.update_tag(refresh={"TIME"})
    view_layer_of(scene, obj).update()


def view_layer_of(scene, obj=None):
    """The view layer to evaluate ``scene`` through: the context's when ``scene`` is the
    context's scene, else that of a window showing it, else the first of its layers that
    holds ``obj`` (a storyboard run keeps posing its own scene when the window shows
    another), else its first."""
    context = bpy.context
    if context.scene == scene and context.view_layer is not None:
        return context.view_layer
    wm = context.window_manager
    for window in (wm.windows if wm is not None else ()):
        if window.scene == scene:
            return window.view_layer
    if obj is not None:
        for layer in scene.view_layers:
            if obj.name in layer.objects:
                return layer
    return scene.view_layers[0]
