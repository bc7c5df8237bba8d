"""A Rigify-generated rig posed from a drawing: the pose goes to the FK controls, the IK/FK
switches to FK, and the ORG bones (which the DEF bones follow) take the solved orientations.

The rig is generated headless from Rigify's basic human metarig (0.1 s; the full human
metarig with a face takes ~6 s), skinned with a small point cloud weighted to its DEF bones.
"""

import bpy
import numpy as np
import pytest

from gesture3d_addon.blender import rigify
from gesture3d_addon.blender.session import CharacterSession
from gesture3d_addon.core.rotations import axis_angle_to_matrix, orthonormalize
from gesture3d_addon.ui import state

LIMB_CONTROLS = ["upper_arm_fk.L", "forearm_fk.L", "hand_fk.L", "upper_arm_fk.R", "thigh_fk.L",
                 "shin_fk.L", "foot_fk.L", "thigh_fk.R", "shin_fk.R"]


pytestmark = pytest.mark.usefixtures("registered_addon")


@pytest.fixture
def rig():
    bpy.ops.wm.read_factory_settings(use_empty=True)  # resets the preferences: enable Rigify after
    state.clear()
    bpy.ops.preferences.addon_enable(module="rigify")
    bpy.ops.object.armature_basic_human_metarig_add()
    bpy.ops.pose.rigify_generate()
    bpy.ops.object.mode_set(mode="OBJECT")
    rig = bpy.data.objects["rig"]
    verts, groups = [], []
    for b in rig.data.bones:
        if not b.name.startswith("DEF-"):
            continue
        for t in np.linspace(0.1, 0.9, 3):
            c = b.head_local.lerp(b.tail_local, t)
            for dx in (-0.03, 0.03):
                for dy in (-0.03, 0.03):
                    verts.append((c.x + dx, c.y + dy, c.z))
                    groups.append(b.name)
    me = bpy.data.meshes.new("Body")
    me.from_pydata(verts, [], [])
    body = bpy.data.objects.new("Body", me)
    bpy.context.scene.collection.objects.link(body)
    for i, n in enumerate(groups):
        (body.vertex_groups.get(n) or body.vertex_groups.new(name=n)).add([i], 1.0, "REPLACE")
    body.modifiers.new("Armature", "ARMATURE").object = rig
    bpy.context.scene.gesture3d.armature = rig
    return rig


def _fcurve_paths(obj):
    ad = obj.animation_data
    act = ad.action
    fcs = act.layers[0].strips[0].channelbag(ad.action_slot).fcurves if getattr(act, "layers", None) else act.fcurves
    return {(fc.data_path, int(round(k.co[0]))) for fc in fcs for k in fc.keyframe_points}


def test_detects_rigify_and_maps_controls(rig):
    assert rigify.is_rigify_rig(rig)
    assert not rigify.is_rigify_rig(bpy.data.objects["metarig"])
    orgs = {b.name for b in rig.data.bones if b.name.startswith("ORG-")}
    assert rigify.org_for_def("DEF-upper_arm.L.001", orgs) == "ORG-upper_arm.L"
    assert rigify.org_for_def("DEF-spine.001", orgs) == "ORG-spine.001"
    expect = {"ORG-upper_arm.L": "upper_arm_fk.L", "ORG-shin.R": "shin_fk.R", "ORG-spine": "spine_fk",
              "ORG-spine.006": "head", "ORG-shoulder.L": "shoulder.L", "ORG-spine.004": "neck"}
    for org, ctrl in expect.items():
        assert rigify.control_for_org(rig, org) == ctrl
    sk = CharacterSession(rig).skeleton
    parent = {n: (sk.bone_names[p] if p >= 0 else None) for n, p in zip(sk.bone_names, sk.parents)}
    assert parent["ORG-spine.001"] == "ORG-spine" and parent["ORG-upper_arm.L"] == "ORG-shoulder.L"
    assert parent["ORG-spine.004"] == "ORG-spine.003" and parent["ORG-spine"] is None
    posing = {n for n, p in zip(sk.bone_names, sk.posing) if p}
    assert {"ORG-thigh.L", "ORG-forearm.R", "ORG-spine.006"} <= posing
    assert not any("breast" in n or "heel" in n for n in posing)


def test_pose_from_drawing_keys_fk_controls_and_sets_fk(rig, tmp_path):
    """Through the operator with the pipeline's default method, on the ORG skeleton."""
    svg = tmp_path / "figure.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 200">'
                   '<path d="M50 10 L50 100 L30 190 M50 100 L70 190 M20 50 L80 50" stroke="black" fill="none"/></svg>')
    s = bpy.context.scene.gesture3d
    s.source, s.svg_path, s.use_current_frame, s.frame = "SVG", str(svg), False, 7
    assert all(pb["IK_FK"] == 0.0 for pb in rigify.ik_fk_switches(rig))  # generated in IK
    assert bpy.ops.gesture3d.pose_from_drawing() == {"FINISHED"}
    switches = rigify.ik_fk_switches(rig)
    assert len(switches) == 4 and all(pb["IK_FK"] == 1.0 for pb in switches)
    keyed = _fcurve_paths(rig)
    for ctrl in LIMB_CONTROLS + ["spine_fk.002", "head", "shoulder.L"]:
        assert (f'pose.bones["{ctrl}"].rotation_quaternion', 7) in keyed or \
               (f'pose.bones["{ctrl}"].rotation_euler', 7) in keyed, ctrl
    assert ('pose.bones["torso"].location', 7) in keyed
    assert ('pose.bones["upper_arm_parent.L"]["IK_FK"]', 7) in keyed
    assert not any(p.startswith(('pose.bones["DEF-', 'pose.bones["ORG-', 'pose.bones["MCH-')) for p, _ in keyed)


def test_fk_write_reaches_solved_orientations(rig):
    """A pose with raised arm and leg: every limb ORG bone ends where the solve put it."""
    session = CharacterSession(rig)
    sk = session.skeleton
    from gesture3d_addon.core.drawing import Drawing
    result = session.solve(Drawing([np.array([[0, 0], [0, -170.0]]), np.array([[-20, -140], [20, -140.0]])]),
                           method="bind")
    d = result.deltas.copy()

    def turn(bone, rotvec):
        sub = [sk.index(bone)]
        for i in range(sk.n_bones):
            if sk.parents[i] in sub:
                sub.append(i)
        r = axis_angle_to_matrix(np.array(rotvec))
        for i in sub:
            d[i] = r @ d[i]

    turn("ORG-upper_arm.L", [0.0, 0.9, 0.0])
    turn("ORG-forearm.L", [0.5, 0.0, 0.0])
    turn("ORG-thigh.R", [0.6, 0.0, 0.0])
    turn("ORG-spine.003", [0.1, 0.0, 0.15])
    result.deltas = d
    session.apply(result, frame=1)
    a = sk.view_from_armature[:3, :3]
    for name in ["ORG-shoulder.L", "ORG-upper_arm.L", "ORG-forearm.L", "ORG-hand.L", "ORG-thigh.R",
                 "ORG-shin.R", "ORG-foot.R", "ORG-thigh.L", "ORG-spine.003", "ORG-spine.006"]:
        b = sk.index(name)
        want = orthonormalize(a.T @ d[b] @ a @ orthonormalize(sk.rest_local_matrices[b, :3, :3]))
        got = np.array(rig.pose.bones[name].matrix.to_3x3().normalized())
        angle = np.degrees(np.arccos(np.clip((np.trace(want.T @ got) - 1) / 2, -1, 1)))
        assert angle < 0.05, (name, angle)
    # The deforming bones follow: DEF-upper_arm.L points where ORG-upper_arm.L does.
    bpy.context.view_layer.update()
    org = rig.pose.bones["ORG-upper_arm.L"]
    deff = rig.pose.bones["DEF-upper_arm.L"]
    assert (org.head - deff.head).length < 1e-4
    assert (org.vector.normalized() - (deff.tail - org.head).normalized()).length < 0.05


def test_result_lists_every_bone_of_the_rig(rig):
    """CONVENTIONS §3: ``joints`` lists every bone of the armature (DEF, MCH and control
    bones too, where they are after the pose), not only the ORG bones that are posed."""
    from conftest import FIGURE_SVG
    data = CharacterSession(rig).pose_svg(FIGURE_SVG, frame=3, method="bind")
    assert set(data["joints"]) == {b.name for b in rig.data.bones}
    assert all(n.startswith("ORG-") for n in data["posing_bones"])
    bpy.context.view_layer.update()
    mw = np.array(rig.matrix_world)
    for name in ("DEF-upper_arm.L", "upper_arm_fk.L", "ORG-spine", "root"):
        pb = rig.pose.bones[name]
        assert np.allclose(data["joints"][name]["head_3d"], (mw @ np.append(pb.head, 1))[:3], atol=1e-5)
        assert np.allclose(data["joints"][name]["tail_3d"], (mw @ np.append(pb.tail, 1))[:3], atol=1e-5)


def test_a_failed_fk_write_leaves_the_switches_and_keys_as_they_were(rig, monkeypatch):
    """An error after the IK/FK switches and the first controls are set and keyed: the
    switches, the controls and their keys are put back as they were."""
    from conftest import keyframe_state
    from gesture3d_addon.core.drawing import Drawing
    session = CharacterSession(rig)
    first = session.solve(Drawing([np.array([[0, 0], [0, -170.0]]), np.array([[-20, -140], [20, -140.0]])]),
                          method="bind")
    session.apply(first, frame=1)                   # keys at frame 1
    bpy.context.scene.frame_set(4)
    switches = {pb.name: pb[rigify.IK_FK_PROPERTY] for pb in rigify.ik_fk_switches(rig)}
    for pb in rigify.ik_fk_switches(rig):
        pb[rigify.IK_FK_PROPERTY] = 0.0             # back to IK on the frame, unkeyed
    before = keyframe_state(rig)
    assert switches and set(switches.values()) == {1.0}
    calls = [0]
    real = rigify._rotation_paths

    def failing(pb):
        calls[0] += 1
        if calls[0] > 3:
            raise RuntimeError("a failure halfway through the write")
        return real(pb)
    monkeypatch.setattr(rigify, "_rotation_paths", failing)
    with pytest.raises(RuntimeError, match="halfway"):
        session.apply(first, frame=4)
    assert calls[0] == 4
    assert keyframe_state(rig) == before
    assert {pb.name: pb[rigify.IK_FK_PROPERTY] for pb in rigify.ik_fk_switches(rig)} == dict.fromkeys(switches, 0.0)
