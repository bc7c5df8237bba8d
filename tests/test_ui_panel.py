"""The panel, settings and registration: every property the panels draw exists, settings
persist in the .blend, preferences seed new scenes, register/unregister is clean."""
import types

import bpy
import pytest

from gesture3d_addon.ui import MODULES, panels, properties, state
from gp_helpers import new_gp_data


pytestmark = pytest.mark.usefixtures("registered_addon")


@pytest.fixture
def scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    state.clear()
    return bpy.context.scene


class FakeLayout:
    """Records what a panel draws and checks each property and operator exists."""

    def __init__(self, log):
        self.log = log
        self.enabled = True
        self.scale_y = 1.0

    def _child(self, *a, **k):
        return FakeLayout(self.log)

    row = column = box = split = _child

    def prop(self, data, name, **kw):
        assert name in data.bl_rna.properties, name
        self.log.append(("prop", name))

    def prop_search(self, data, name, search_data, search_name, **kw):
        assert name in data.bl_rna.properties and search_name in search_data.bl_rna.properties
        self.log.append(("prop", name))

    def operator(self, idname, **kw):
        mod, _, op = idname.partition(".")
        assert op in dir(getattr(bpy.ops, mod)), idname
        self.log.append(("operator", idname))
        return types.SimpleNamespace(step=0)

    def label(self, **kw):
        self.log.append(("label", kw.get("text", "")))


def draw_all(context):
    log = []
    for cls in panels.CLASSES:
        cls.draw(types.SimpleNamespace(layout=FakeLayout(log)), context)
    return log


def test_every_module_lists_classes_and_they_are_registered():
    for module in MODULES:
        assert isinstance(module.CLASSES, tuple)
        for cls in module.CLASSES:
            assert cls.is_registered, cls
    for op in ("pose_from_drawing", "draw_here", "cycle_solution", "pose_all_frames"):
        assert op in dir(bpy.ops.gesture3d)


def test_panels_draw_for_both_sources(scene):
    s = scene.gesture3d
    log = draw_all(bpy.context)
    assert ("operator", "gesture3d.pose_from_drawing") in log and ("operator", "gesture3d.draw_here") in log
    assert ("operator", "gesture3d.pose_all_frames") in log and ("prop", "show_overlay") in log
    assert ("operator", "gesture3d.cycle_solution") in log and ("prop", "method") in log and ("prop", "alternatives") in log
    s.source = "SVG"
    log = draw_all(bpy.context)
    assert ("prop", "svg_path") in log and ("prop", "svg_folder") in log and ("prop", "frame_step") in log
    gp = bpy.data.objects.new("GP", new_gp_data("GP"))
    scene.collection.objects.link(gp)
    s.source, s.grease_pencil = "GREASE_PENCIL", gp
    assert ("prop", "layer") in draw_all(bpy.context)


def test_settings_persist_in_the_blend(scene, tmp_path):
    s = scene.gesture3d
    s.source, s.svg_path, s.auto_scale, s.scale, s.start_frame, s.frame_step = "SVG", "//pose.svg", False, 0.02, 12, 3
    path = str(tmp_path / "settings.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    assert bpy.context.scene.gesture3d.source == "GREASE_PENCIL"
    bpy.ops.wm.open_mainfile(filepath=path)
    s = bpy.context.scene.gesture3d
    assert (s.source, s.svg_path, s.auto_scale, s.frame_step, s.start_frame) == ("SVG", "//pose.svg", False, 3, 12)
    assert abs(s.scale - 0.02) < 1e-9


def test_preferences_seed_a_new_scene_once(scene):
    s = bpy.data.scenes.new("Fresh").gesture3d
    prefs = types.SimpleNamespace(default_auto_scale=False, default_scale=0.5, default_show_overlay=True,
                                  default_frame_step=4, default_alternatives=5)
    properties.apply_defaults(s.id_data, prefs)
    assert (s.auto_scale, s.frame_step, s.initialized) == (False, 4, True) and abs(s.scale - 0.5) < 1e-9
    assert s.show_overlay and s.alternatives == 5
    s.frame_step = 2
    properties.apply_defaults(s.id_data, prefs)  # only the first time
    assert s.frame_step == 2
    # A loaded file's scenes are seeded by the load_post handler (no preferences: property defaults).
    assert properties._on_load_post in bpy.app.handlers.load_post
    assert scene.gesture3d.initialized


def test_method_choice_defaults_to_pipeline_default(scene):
    from gesture3d_addon.core.pipeline import DEFAULT_METHOD, METHODS
    from gesture3d_addon.ui.operators import method
    s = scene.gesture3d
    assert s.method == DEFAULT_METHOD
    items = [i.identifier for i in s.bl_rna.properties["method"].enum_items] or \
            [i[0] for i in properties._method_items(s, bpy.context)]
    assert set(items) == set(METHODS)
    assert method(s) in METHODS
