"""Shared test fixtures. bpy is Blender as a Python module; every test that touches the
scene starts from an empty factory scene."""
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

ASSETS = os.path.join(ROOT, "assets")
KNIGHT = os.path.join(ASSETS, "kaykit", "Knight.glb")
MAGE = os.path.join(ASSETS, "kaykit", "Mage.glb")
CESIUM_MAN = os.path.join(ASSETS, "khronos", "CesiumMan", "CesiumMan.glb")
FOX = os.path.join(ASSETS, "khronos", "Fox", "Fox.glb")
FIGURE_SVG = os.path.join(ROOT, "tests", "data", "figure.svg")


@pytest.fixture
def clean_scene():
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield bpy.context.scene
    bpy.ops.wm.read_factory_settings(use_empty=True)


@pytest.fixture
def knight(clean_scene):
    """The KayKit Knight imported into a clean scene: (armature object, CharacterSession)."""
    from gesture3d_addon.blender.character import find_armature, import_character
    from gesture3d_addon.blender.session import CharacterSession
    objects = import_character(KNIGHT)
    arm = find_armature(objects)
    return arm, CharacterSession(arm)


@pytest.fixture(scope="module")
def knight_rig():
    """The KayKit Knight read from a scene that is cleared again after:
    ``(skeleton, joint graph, skin model)``, shared by a test module."""
    import bpy
    from gesture3d_addon.blender.character import find_armature, import_character, skeleton_from_armature
    from gesture3d_addon.core.fitting import build_skin_model
    from gesture3d_addon.core.skeleton import build_joint_graph
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sk = skeleton_from_armature(find_armature(import_character(KNIGHT)))
    g = build_joint_graph(sk)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return sk, g, build_skin_model(sk)


@pytest.fixture(scope="module")
def registered_addon():
    """The add-on registered (its classes, ``scene.gesture3d``) for a test module."""
    import bpy
    import gesture3d_addon
    registered = "pose_from_drawing" not in dir(bpy.ops.gesture3d)
    if registered:
        gesture3d_addon.register()
    yield
    if registered:
        gesture3d_addon.unregister()


def search_energy_problem(sk, model, drawing, scale, opts):
    """``(problem, energy)`` for a hop-move test: the fit's ``_Problem`` of ``drawing`` and
    the energy its basin-hop moves check, ``energy(deltas, t)`` at ``opts.search_sigma``."""
    from gesture3d_addon.core.fitting import fit as F
    prob = F._Problem(sk, model, drawing, scale, opts)

    def energy(d, t):
        return prob.energy_at(d, t, opts.search_sigma)
    return prob, energy


def bones_below(sk, name):
    """The bone ``name`` and every bone below it (skeleton indices)."""
    top = sk.index(name)
    out = []
    for b in range(sk.n_bones):
        p = b
        while p >= 0 and p != top:
            p = sk.parents[p]
        if p == top:
            out.append(b)
    return out


def posed_from_bind(sk, turns):
    """Bind-pose deltas with each ``{bone: rotation vector (3,), radians}`` turning its
    subtree (world frame), in the order given."""
    import numpy as np
    from gesture3d_addon.core.kinematics import propagate_deltas
    from gesture3d_addon.core.rotations import axis_angle_to_matrix
    d = np.tile(np.eye(3), (sk.n_bones, 1, 1))
    for name, rv in turns.items():
        g = axis_angle_to_matrix(np.asarray(rv, float))
        for b in bones_below(sk, name):
            d[b] = g @ d[b]
    return propagate_deltas(sk, d)


def bones_error(sk, bones, deltas, t, truth, t_truth, unit):
    """The largest distance between the heads or the tails of ``bones`` in the pose
    ``(deltas, t)`` and in ``(truth, t_truth)``, in ``unit`` (world units per unit)."""
    import numpy as np
    from gesture3d_addon.core.kinematics import forward_kinematics
    h, tl = forward_kinematics(sk, deltas, t)
    ht, tlt = forward_kinematics(sk, truth, t_truth)
    return max(np.linalg.norm(h[bones] - ht[bones], axis=1).max(),
               np.linalg.norm(tl[bones] - tlt[bones], axis=1).max()) / unit


def bind_drawing_cut(sk, scale, share):
    """``(full, short)``: the contour drawing of ``sk``'s bind pose at ``scale`` and the
    same with everything below ``share`` of its height cut off (the feet go first: SVG y
    points down), as a crouch is drawn shorter than the figure stands."""
    import numpy as np
    from gesture3d_addon.core.drawing import Drawing
    from gesture3d_addon.core.fitting.mesh import render_contour_drawing
    full = render_contour_drawing(sk, np.tile(np.eye(3), (sk.n_bones, 1, 1)), np.zeros(3), scale)
    lo, hi = full.bbox()
    cut = lo[1] + share * (hi[1] - lo[1])
    return full, Drawing([s[s[:, 1] <= cut] for s in full.strokes if (s[:, 1] <= cut).sum() >= 2])


def posed_skin_2d(sk, deltas, t, scale):
    """``(V, 2)`` the skin of ``sk`` posed at ``(deltas, t)``, in drawing (SVG) units."""
    from gesture3d_addon.core.fitting.fit import skin_model_for
    from gesture3d_addon.core.fitting.mesh import project, skin, slot_transforms
    model = skin_model_for(sk)
    R, T, _ = slot_transforms(model, sk, deltas, t)
    return project(skin(model, R, T), scale)


def stand_in_probes_and_solves(monkeypatch, probed, box, auto_scale, probes_given=None):
    """Stand-ins for a storyboard's scale tests: ``pipeline.sequence_probe`` gives ``(box,
    next of probed, 0.25 s)`` for each drawing in turn, and ``CharacterSession.solve``
    records the scale it is asked for (and in ``probes_given`` the probe passed to it) and
    solves with the bind baseline (at ``auto_scale`` where asked for ``auto``). Returns the
    list the scales asked for go to."""
    from gesture3d_addon.blender.session import CharacterSession
    from gesture3d_addon.core import pipeline
    probed = iter(probed)
    monkeypatch.setattr(pipeline, "sequence_probe", lambda sk, d, g: (box, next(probed), 0.25))
    real = CharacterSession.solve
    scales = []

    def solve(self, drawing, scale="auto", **kw):
        scales.append(scale)
        if probes_given is not None:
            probes_given.append(kw.get("scale_probe"))
        return real(self, drawing, scale=auto_scale if scale in (None, "auto") else scale, method="bind",
                    **{k: v for k, v in kw.items() if k != "method"})

    monkeypatch.setattr(CharacterSession, "solve", solve)
    return scales


def keyframe_state(arm):
    """Everything about the armature's keys a write can change: per F-curve every
    keyframe's point, handles, handle types, interpolation and selection; the groups; the
    action and slot; and the pose bones' channel values."""
    import bpy
    from gesture3d_addon.blender.pose_writer import channel_owners
    ad = arm.animation_data
    curves = {}
    groups = set()
    for owner in channel_owners(arm):
        groups |= {g.name for g in owner.groups}
        for fc in owner.fcurves:
            curves[(fc.data_path, fc.array_index)] = [
                (tuple(k.co), tuple(k.handle_left), tuple(k.handle_right), k.handle_left_type,
                 k.handle_right_type, k.interpolation, k.easing, k.type, k.back, k.amplitude, k.period,
                 k.select_control_point, k.select_left_handle, k.select_right_handle)
                for k in fc.keyframe_points]
    values = {pb.name: (tuple(pb.location), tuple(pb.rotation_quaternion), tuple(pb.rotation_euler),
                        tuple(pb.rotation_axis_angle), tuple(pb.scale),
                        {k: pb[k] for k in pb.keys() if isinstance(pb[k], (int, float))})
              for pb in arm.pose.bones}
    bags = None
    if ad is not None and ad.action is not None and hasattr(ad.action, "layers"):
        bags = [(layer.name, len(strip.channelbags)) for layer in ad.action.layers for strip in layer.strips]
    return {"curves": curves, "groups": groups, "values": values, "bags": bags,
            "action": None if ad is None or ad.action is None else ad.action.name,
            "slot": None if ad is None or getattr(ad, "action_slot", None) is None else ad.action_slot.identifier,
            "actions": sorted(a.name for a in bpy.data.actions)}

