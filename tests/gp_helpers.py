"""Grease Pencil test data for both kinds Blender has: GP v3 (4.3+ and 5.x:
``frame.drawing.strokes[i].points[j].position``) and Blender 4.2's legacy GP
(``frame.strokes[i].points[j].co``), so the Grease Pencil tests run on either."""
import bpy

#: Blender 4.2: legacy Grease Pencil only
LEGACY_GP = bpy.app.version < (4, 3, 0)
#: the object type and the draw mode of a Grease Pencil object made with new_gp_data
GP_OBJECT_TYPE = "GPENCIL" if LEGACY_GP else "GREASEPENCIL"
GP_PAINT_MODE = "PAINT_GPENCIL" if LEGACY_GP else "PAINT_GREASE_PENCIL"


def new_gp_data(name):
    """Empty Grease Pencil data of the kind this Blender draws with (Draw Here's own)."""
    from gesture3d_addon.ui.operators import new_grease_pencil_data
    return new_grease_pencil_data(name)


def new_gp_object(name):
    """A Grease Pencil object (new data) linked to the scene."""
    ob = bpy.data.objects.new(name, new_gp_data(name))
    bpy.context.scene.collection.objects.link(ob)
    return ob


def add_strokes(frame, strokes):
    """Add ``strokes`` (each a sequence of (x, y, z) points, object space) to a GP frame."""
    strokes = [[tuple(map(float, p)) for p in s] for s in strokes]
    if not strokes:
        return                                   # add_strokes([]) crashes Blender 5.0
    if LEGACY_GP:
        for pts in strokes:
            stroke = frame.strokes.new()
            stroke.points.add(len(pts))
            for p, q in zip(stroke.points, pts):
                p.co = q
        return
    drawing = frame.drawing
    first = len(drawing.strokes)
    drawing.add_strokes([len(s) for s in strokes])
    for stroke, pts in zip(list(drawing.strokes)[first:], strokes):
        for p, q in zip(stroke.points, pts):
            p.position = q


def set_layer_translation(layer, xyz):
    """A layer's own translation (Layer > Transform): ``translation`` in GP v3,
    ``location`` in legacy GP."""
    if LEGACY_GP:
        layer.location = xyz
    else:
        layer.translation = xyz
