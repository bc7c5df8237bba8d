"""Grease Pencil drawings -> core Drawing, seen through the scene camera or the Front view.

Blender 4.3+ / 5.x Grease Pencil v3: ``obj.data.layers[...].frames[...].drawing.strokes[i]
.points[j].position`` (object space). Blender 4.2's legacy GP (``layers.frames.strokes.points.co``)
is read too.

The returned drawing is in the view frame at scale 1 (SVG unit = world unit): ``u = x``,
``v = −z`` of the view coordinates, so a pose solved from it overlays the strokes exactly.
"""
from __future__ import annotations

import numpy as np

from ..core.drawing import Drawing
from ..core.errors import Gesture3DInputError


def view_from_world(camera=None) -> np.ndarray:
    """Rotation (3, 3) from world into the view frame (x right, y away from the viewer,
    z up): the camera's axes, or the identity (Front view) without a camera."""
    if camera is None:
        return np.eye(3)
    r = np.array([list(row) for row in camera.matrix_world.to_3x3().normalized()])
    right, up, back = r[:, 0], r[:, 1], r[:, 2]
    return np.vstack([right, -back, up])


def _layer_frame(layer, frame_number):
    frames = list(layer.frames)
    if not frames:
        return None
    if frame_number is None:
        cur = getattr(layer, "current_frame", None)
        if callable(cur):
            f = cur()
            if f is not None:
                return f
        cur = getattr(layer, "active_frame", None)
        if cur is not None:
            return cur
        return frames[0]
    eligible = [f for f in frames if f.frame_number <= frame_number]
    return max(eligible, key=lambda f: f.frame_number) if eligible else None


def _stroke_points(frame):
    """Object-space stroke point arrays of one GP frame: v3 reads the drawing's
    ``position`` attribute and ``curve_offsets`` in bulk; legacy GP reads ``points.co``."""
    drawing = getattr(frame, "drawing", None)
    if drawing is not None:
        if not len(drawing.strokes):
            return []
        attr = drawing.attributes["position"]
        co = np.empty(len(attr.data) * 3, dtype=np.float64)
        attr.data.foreach_get("vector", co)
        co = co.reshape(-1, 3)
        offsets = np.empty(len(drawing.curve_offsets), dtype=np.int64)
        drawing.curve_offsets.foreach_get("value", offsets)
        return [co[a:b] for a, b in zip(offsets[:-1], offsets[1:]) if b - a >= 2]
    out = []
    for s in frame.strokes:
        n = len(s.points)
        if n >= 2:
            co = np.empty(n * 3, dtype=np.float64)
            s.points.foreach_get("co", co)
            out.append(co.reshape(n, 3))
    return out


def gp_layer_name(layer) -> str:
    """A layer's name: ``name`` in GP v3, ``info`` in Blender 4.2's legacy GP."""
    name = getattr(layer, "name", None)
    return layer.info if name is None else name


def grease_pencil_layers(gp_object) -> list[str]:
    return [gp_layer_name(layer) for layer in gp_object.data.layers]


def grease_pencil_keyframes(gp_object, layer_name: str | None = None) -> list[int]:
    """Sorted frame numbers of the drawing keyframes of a layer (the active one if None)."""
    layer = _find_layer(gp_object, layer_name)
    return sorted({int(f.frame_number) for f in layer.frames})


def _find_layer(gp_object, name):
    layers = gp_object.data.layers
    if not len(layers):
        raise Gesture3DInputError(f"Grease Pencil object '{gp_object.name}' has no layers: draw the pose on a layer first.")
    if name:
        for layer in layers:
            if gp_layer_name(layer) == name:
                return layer
        raise Gesture3DInputError(
            f"Grease Pencil object '{gp_object.name}' has no layer '{name}': pick one of "
            f"{', '.join(grease_pencil_layers(gp_object))}.")
    return layers.active or layers[0]


def _matrix(m) -> np.ndarray:
    return np.array([list(r) for r in m], dtype=np.float64)


def _posed_bone_world(parent, bone: str):
    """(4, 4) world matrix of ``parent``'s posed bone ``bone``, or None when ``parent`` is
    not an armature with that bone."""
    if parent.type != "ARMATURE" or not bone or bone not in parent.pose.bones:
        return None
    return _matrix(parent.matrix_world) @ _matrix(parent.pose.bones[bone].matrix)


def _layer_to_world(gp_object, layer) -> np.ndarray:
    """(4, 4) world matrix of a layer's stroke positions, as Blender draws them.

    GP v3 layers have their own transform and may be parented to an object or bone
    (``Layer::to_world_space``: parent world (its bone's, when it has that bone) · parent
    inverse · layer, else object world · layer). Blender 4.2's legacy layers are composed
    the other way round (``BKE_gpencil_update_layer_transforms`` moves the points into the
    object's space by the parent, then applies the layer's location, rotation and scale):
    object world · layer · object world⁻¹ · parent world · parent inverse, where the parent
    world is the parent object's (type Object or Armature), its bone's (type Bone), or —
    a Bone parent without that bone, or with no bone — none: object world · layer · parent
    inverse; unparented, object world · layer."""
    parent = getattr(layer, "parent", None)
    obj_world = _matrix(gp_object.matrix_world)
    local = getattr(layer, "matrix_local", None)
    if local is not None:                       # GP v3
        if parent is None:
            return obj_world @ _matrix(local)
        parent_world = _posed_bone_world(parent, getattr(layer, "parent_bone", ""))
        if parent_world is None:
            parent_world = _matrix(parent.matrix_world)
        return parent_world @ _matrix(layer.matrix_parent_inverse) @ _matrix(local)
    if not hasattr(layer, "matrix_inverse"):    # no layer transform: the object's
        return obj_world
    # legacy: the layer's own transform from its properties (its matrix_layer is refreshed
    # only when the depsgraph is evaluated): location · rotation (Euler XYZ) · scale
    from mathutils import Euler, Matrix, Vector
    layer_m = _matrix(Matrix.LocRotScale(Vector(layer.location), Euler(layer.rotation, "XYZ"),
                                         Vector(layer.scale)))
    if parent is None:
        return obj_world @ layer_m
    if layer.parent_type in {"OBJECT", "ARMATURE"}:
        to_object = np.linalg.inv(obj_world) @ _matrix(parent.matrix_world)
    else:                                       # Bone (reads '' on a parent that is no armature)
        bone_world = _posed_bone_world(parent, layer.parent_bone)
        to_object = np.eye(4) if bone_world is None else np.linalg.inv(obj_world) @ bone_world
    return obj_world @ layer_m @ to_object @ _matrix(layer.matrix_inverse)


def drawing_from_grease_pencil(gp_object, layer_name=None, frame_number=None, camera=None,
                               depth_point=None) -> Drawing:
    """The strokes of one layer and frame of ``gp_object`` as a Drawing in the view frame.

    camera : a camera object (orthographic, or perspective treated as weak perspective at
        ``depth_point``) or None for the Front view
    depth_point : (3,) world point at the character's depth (perspective cameras)
    """
    if gp_object is None or gp_object.type not in {"GREASEPENCIL", "GPENCIL"}:
        raise Gesture3DInputError("Pick a Grease Pencil object as the drawing (or use an SVG file).")
    layer = _find_layer(gp_object, layer_name)
    frame = _layer_frame(layer, frame_number)
    if frame is None:
        raise Gesture3DInputError(
            f"Layer '{gp_layer_name(layer)}' of '{gp_object.name}' has no drawing at this frame: draw on it or choose another frame.")
    mw = _layer_to_world(gp_object, layer)
    strokes = [p @ mw[:3, :3].T + mw[:3, 3] for p in _stroke_points(frame)]
    if not strokes:
        raise Gesture3DInputError(
            f"Layer '{gp_layer_name(layer)}' of '{gp_object.name}' has no strokes at frame {frame.frame_number}: draw the pose first.")
    v = view_from_world(camera)
    if camera is not None and camera.data.type == "PERSP" and depth_point is not None:
        cam = np.array(camera.matrix_world.translation[:])
        fwd = v[1]
        d_char = float(np.dot(np.asarray(depth_point, float) - cam, fwd))
        proj = []
        for p in strokes:
            d = np.maximum((p - cam) @ fwd, 1e-9)
            proj.append(cam + (p - cam) * (d_char / d)[:, None])
        strokes = proj
    view_pts = [p @ v.T for p in strokes]
    return Drawing([np.column_stack([q[:, 0], -q[:, 2]]) for q in view_pts],
                   source=f"{gp_object.name}/{gp_layer_name(layer)}@{frame.frame_number}")
