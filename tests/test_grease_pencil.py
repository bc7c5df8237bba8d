"""Grease Pencil drawings (v3, and Blender 4.2's legacy GP) read into the drawing frame
(Front view and cameras)."""
import math

import numpy as np
import pytest

from gesture3d_addon.core.errors import Gesture3DInputError
from gp_helpers import LEGACY_GP, add_strokes, new_gp_object, set_layer_translation


def make_gp(strokes_by_frame, name="Sketch"):
    """A GP object with one layer; ``strokes_by_frame``: {frame: [(N, 3) world points]}."""
    ob = new_gp_object(name)
    layer = ob.data.layers.new("Lines")
    for f, strokes in strokes_by_frame.items():
        add_strokes(layer.frames.new(f), strokes)
    return ob


def one_bone_armature():
    """An armature object 'Arm' with one bone 'b' from the origin up +Z (1 unit)."""
    import bpy
    arm = bpy.data.objects.new("Arm", bpy.data.armatures.new("Arm"))
    bpy.context.scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    eb = arm.data.edit_bones.new("b")
    eb.head, eb.tail = (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    bpy.ops.object.mode_set(mode="OBJECT")
    return arm


def test_front_view_maps_x_and_z(clean_scene):
    from gesture3d_addon.blender.grease_pencil import drawing_from_grease_pencil, grease_pencil_keyframes
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.3, 2.0], [2.0, -0.2, 1.0]])
    ob = make_gp({1: [pts], 5: [pts * 2], 9: [pts + 1]})
    d = drawing_from_grease_pencil(ob, frame_number=6)
    assert np.allclose(d.strokes[0], np.column_stack([pts[:, 0] * 2, -pts[:, 2] * 2]))
    assert grease_pencil_keyframes(ob) == [1, 5, 9]


def test_object_transform_and_camera_frame(clean_scene):
    import bpy
    from gesture3d_addon.blender.grease_pencil import drawing_from_grease_pencil, view_from_world
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    ob = make_gp({1: [pts]})
    ob.location = (0.0, 0.0, 3.0)
    # A camera looking straight down (-Z): view x = world x, view up = world +Y.
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    bpy.context.scene.collection.objects.link(cam)
    cam.data.type = "ORTHO"
    cam.location = (0, 0, 10)
    cam.rotation_euler = (0, 0, 0)
    bpy.context.view_layer.update()
    v = view_from_world(cam)
    assert np.allclose(v @ [0, 0, -1], [0, 1, 0])  # looking along view +Y
    assert np.isclose(np.linalg.det(v), 1.0)
    d = drawing_from_grease_pencil(ob, camera=cam)
    assert np.allclose(d.strokes[0], np.column_stack([pts[:, 0], -pts[:, 1]]))



def test_layer_transform_and_layer_parent_place_the_strokes(clean_scene):
    """A GP v3 layer has its own transform (Layer > Transform) and may be parented to an
    object or a bone: the strokes are drawn at object (or parent) · layer transform, and are
    read there (they were read at the object's transform alone)."""
    import bpy
    from gesture3d_addon.blender.grease_pencil import drawing_from_grease_pencil
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    ob = make_gp({1: [pts]})
    ob.location = (0.0, 0.0, 2.0)
    layer = ob.data.layers[0]
    set_layer_translation(layer, (0.5, 0.0, 0.25))
    bpy.context.view_layer.update()
    d = drawing_from_grease_pencil(ob)
    assert np.allclose(d.strokes[0], [[0.5, -2.25], [1.5, -2.25]])  # as Blender converts it to a mesh
    empty = bpy.data.objects.new("Handle", None)
    bpy.context.scene.collection.objects.link(empty)
    empty.location = (3.0, 0.0, 0.0)
    bpy.context.view_layer.update()
    layer.parent = empty  # keeps the parent inverse: the empty's world then cancels out
    empty.location = (3.0, 0.0, 1.0)  # moving the parent moves the strokes
    bpy.context.view_layer.update()
    d = drawing_from_grease_pencil(ob)
    assert np.allclose(d.strokes[0], [[0.5, -1.25], [1.5, -1.25]])
    arm = one_bone_armature()
    layer.parent, layer.parent_bone = arm, "b"
    bpy.context.view_layer.update()
    at_rest = drawing_from_grease_pencil(ob).strokes[0]
    arm.pose.bones["b"].location = (0.0, 2.0, 0.0)  # bone y is world z here: the strokes rise by 2
    bpy.context.view_layer.update()
    d = drawing_from_grease_pencil(ob)
    assert np.allclose(d.strokes[0], at_rest + [0.0, -2.0])

def test_perspective_camera_is_weak_perspective_at_the_character(clean_scene):
    import bpy
    from gesture3d_addon.blender.grease_pencil import drawing_from_grease_pencil
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    bpy.context.scene.collection.objects.link(cam)
    cam.location = (0, -10, 0)
    cam.rotation_euler = (math.pi / 2, 0, 0)   # looking along +Y
    bpy.context.view_layer.update()
    # A stroke drawn on a canvas 5 units in front of the camera, character at 10 units.
    ob = make_gp({1: [np.array([[0.0, -5.0, 0.0], [0.5, -5.0, 0.5]])]})
    d = drawing_from_grease_pencil(ob, camera=cam, depth_point=(0, 0, 0))
    assert np.allclose(d.strokes[0][1], [1.0, -1.0], atol=1e-6)  # scaled x2 to the character's depth


def test_empty_layer_and_wrong_object_are_input_errors(clean_scene):
    import bpy
    from gesture3d_addon.blender.grease_pencil import drawing_from_grease_pencil
    ob = make_gp({1: []})
    with pytest.raises(Gesture3DInputError, match="no strokes"):
        drawing_from_grease_pencil(ob)
    with pytest.raises(Gesture3DInputError, match="no layer 'Ink'"):
        drawing_from_grease_pencil(ob, layer_name="Ink")
    bpy.ops.mesh.primitive_cube_add()
    with pytest.raises(Gesture3DInputError, match="Grease Pencil object"):
        drawing_from_grease_pencil(bpy.context.object)


@pytest.mark.skipif(not LEGACY_GP, reason="legacy Grease Pencil is Blender 4.2's (make test-4.2)")
def test_legacy_layer_transform_and_parent_match_blender_4_2(clean_scene):
    """Blender 4.2's legacy GP: a rotated, scaled object; a layer with its own location,
    rotation and scale; the layer parented to an empty, then to a posed bone, then to a bone
    that is not there. The strokes
    read are where Blender 4.2 puts them: its evaluated strokes (the active frame's, moved
    into object space by the layer's parent and transform) in world space."""
    import bpy
    from gesture3d_addon.blender.grease_pencil import _layer_to_world, _stroke_points
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.2, 0.5], [0.3, -0.4, 1.0]])
    ob = make_gp({1: [pts]})
    layer = ob.data.layers[0]
    ob.location, ob.rotation_euler, ob.scale = (0.3, -1.0, 2.0), (0.3, 0.5, -0.2), (1.2, 1.0, 0.8)
    layer.location, layer.rotation, layer.scale = (0.5, 0.1, 0.25), (0.1, -0.4, 0.7), (1.0, 1.5, 1.0)

    def blender_world():
        ob.data.update_tag()                        # re-evaluated (4.2 misses some changes)
        bpy.context.view_layer.update()
        ev = ob.evaluated_get(bpy.context.evaluated_depsgraph_get())
        return np.array([tuple(ev.matrix_world @ p.co) for p in ev.data.layers[0].frames[0].strokes[0].points])

    def read_world():
        bpy.context.view_layer.update()             # the objects' world matrices
        mw = _layer_to_world(ob, layer)
        return _stroke_points(layer.frames[0])[0] @ mw[:3, :3].T + mw[:3, 3]

    moved = []
    np.testing.assert_allclose(read_world(), blender_world(), atol=1e-5)
    moved.append(blender_world())
    empty = bpy.data.objects.new("Handle", None)
    bpy.context.scene.collection.objects.link(empty)
    empty.location, empty.rotation_euler = (3.0, 0.0, 0.0), (0.2, 0.0, 0.4)
    bpy.context.view_layer.update()
    layer.parent = empty
    empty.location, empty.rotation_euler = (3.0, 1.0, 1.0), (0.5, 0.3, 0.1)
    np.testing.assert_allclose(read_world(), blender_world(), atol=1e-5)
    moved.append(blender_world())
    arm = one_bone_armature()
    arm.location = (1.0, 2.0, 0.0)
    bpy.context.view_layer.update()
    layer.parent, layer.parent_type, layer.parent_bone = arm, "BONE", "b"
    bpy.context.view_layer.update()
    arm.pose.bones["b"].location = (0.2, 0.5, 0.1)
    arm.pose.bones["b"].rotation_quaternion = (0.9, 0.2, 0.3, 0.1)
    np.testing.assert_allclose(read_world(), blender_world(), atol=1e-5)
    moved.append(blender_world())
    # a Bone parent without a bone to follow: Blender takes no parent transform (the parent
    # inverse and the layer's own still apply), whether no bone is picked, the parent is
    # not an armature (its parent_type then reads ''), or the bone is gone
    layer.parent_bone = ""
    arm.location = (2.0, 0.0, 1.0)
    np.testing.assert_allclose(read_world(), blender_world(), atol=1e-5)
    moved.append(blender_world())
    layer.parent_bone = "b"
    layer.parent = empty
    np.testing.assert_allclose(read_world(), blender_world(), atol=1e-5)
    layer.parent, layer.parent_type, layer.parent_bone = arm, "BONE", "b"
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    arm.data.edit_bones.remove(arm.data.edit_bones["b"])
    bpy.ops.object.mode_set(mode="OBJECT")
    arm.location = (-1.0, 0.5, 0.0)
    np.testing.assert_allclose(read_world(), blender_world(), atol=1e-5)
    # each step moved the strokes (the comparisons are not of an unmoved drawing)
    assert min(np.abs(a - b).max() for a, b in zip(moved, moved[1:])) > 0.1
