"""Writing poses onto the armature: rotation modes, keyframes, untouched keys, and the
core forward kinematics agreeing with Blender's evaluation."""
import numpy as np
import pytest

from gesture3d_addon.core.kinematics import deltas_from_joints, forward_kinematics, joint_positions
from gesture3d_addon.core.pipeline import PoseResult
from gesture3d_addon.core.rotations import axis_angle_to_matrix


def random_pose(skeleton, seed, max_angle=0.8):
    rng = np.random.default_rng(seed)
    deltas = np.tile(np.eye(3), (skeleton.n_bones, 1, 1))
    for b in range(skeleton.n_bones):
        p = skeleton.parents[b]
        parent = deltas[p] if p >= 0 else np.eye(3)
        local = axis_angle_to_matrix(rng.normal(size=3) * max_angle / 2) if skeleton.posing[b] else np.eye(3)
        deltas[b] = local @ parent
    return deltas, rng.normal(size=3) * 0.2


def as_result(deltas, t):
    return PoseResult("test", 1.0, np.zeros(2), deltas, t, np.zeros((0, 2)))


def channels(arm):
    """{(data_path, index): {frame: value}} of the armature's action (4.2 or 5.0 layered)."""
    act = arm.animation_data.action
    curves = list(getattr(act, "fcurves", []) or [])
    if not curves:
        curves = list(act.layers[0].strips[0].channelbag(arm.animation_data.action_slot).fcurves)
    return {(c.data_path, c.array_index): {round(k.co[0]): k.co[1] for k in c.keyframe_points} for c in curves}


def _assert_blender_matches_fk(arm, sk, deltas, t):
    from gesture3d_addon.blender.pose_writer import read_posed_bones
    heads, tails = read_posed_bones(arm, sk)
    h_core, t_core = forward_kinematics(sk, deltas, t)
    lengths = np.linalg.norm(sk.rest_tails - sk.rest_heads, axis=1)
    assert np.max(np.linalg.norm(heads - h_core, axis=1) / lengths) < 1e-4
    assert np.max(np.linalg.norm(tails - t_core, axis=1) / lengths) < 1e-4


@pytest.mark.parametrize("mode", ["QUATERNION", "XYZ", "ZXY", "AXIS_ANGLE"])
def test_written_pose_matches_core_kinematics(knight, mode):
    from gesture3d_addon.blender.pose_writer import write_pose
    arm, session = knight
    sk = session.skeleton
    for pb in arm.pose.bones:
        pb.rotation_mode = mode
    deltas, t = random_pose(sk, seed=3)
    write_pose(arm, sk, as_result(deltas, t), frame=4)
    posing_or_root = sk.posing | (sk.parents < 0)
    # Bones outside the posing skeleton keep bind local rotation: FK covers them too.
    _assert_blender_matches_fk(arm, sk, deltas, t)
    assert posing_or_root.sum() > 15


@pytest.mark.parametrize("mode", ["QUATERNION", "XYZ", "AXIS_ANGLE"])
def test_small_rotations_are_written_in_every_rotation_mode(knight, mode):
    """A pose that turns bones by fractions of a milliradian (a limb left near its bind
    pose) is written as solved: axis-angle values too (mathutils' single-precision
    ``to_axis_angle`` returns 0 for any angle below about 5e-4 rad), so no false
    constraint warning."""
    from gesture3d_addon.blender.pose_writer import POSE_GAP_TOLERANCE, pose_gap, read_posed_bones, write_pose
    arm, session = knight
    sk = session.skeleton
    for pb in arm.pose.bones:
        pb.rotation_mode = mode
    deltas, t = random_pose(sk, seed=5, max_angle=1.2e-3)
    result = as_result(deltas, t)
    write_pose(arm, sk, result, frame=2)
    _assert_blender_matches_fk(arm, sk, deltas, t)
    assert pose_gap(sk, result, *read_posed_bones(arm, sk))[0] < 0.1 * POSE_GAP_TOLERANCE


def test_joints_round_trip_through_deltas(knight):
    _, session = knight
    sk, g = session.skeleton, session.graph
    deltas, t = random_pose(sk, seed=11)
    joints = joint_positions(sk, g, deltas, t)
    d2, t2 = deltas_from_joints(sk, g, joints)
    assert np.allclose(joint_positions(sk, g, d2, t2), joints, atol=1e-9)


def test_keys_only_the_target_frame_and_leaves_other_keys(knight):
    import bpy
    from gesture3d_addon.blender.pose_writer import write_pose
    arm, session = knight
    sk = session.skeleton
    # An existing animation: a finger-like bone (handslot, not posing) and hips keyed at 1 and 20.
    for f, ang in ((1, 0.1), (20, 0.5)):
        bpy.context.scene.frame_set(f)
        for n in ("hips", "handslot.l"):
            pb = arm.pose.bones[n]
            pb.rotation_mode = "QUATERNION"
            pb.rotation_quaternion = (np.cos(ang), np.sin(ang), 0, 0)
            pb.keyframe_insert("rotation_quaternion", frame=f)
    before = channels(arm)
    deltas, t = random_pose(sk, seed=5)
    write_pose(arm, sk, as_result(deltas, t), frame=10)
    after = channels(arm)
    for key, frames in before.items():  # every old key is still there with its value
        for f, v in frames.items():
            assert after[key][f] == pytest.approx(v)
    assert 10 not in after[("pose.bones[\"handslot.l\"].rotation_quaternion", 0)]
    keyed = {k[0].split('"')[1] for k, fr in after.items() if 10 in fr}
    assert keyed == {n for i, n in enumerate(sk.bone_names) if sk.posing[i] or sk.parents[i] < 0}


def test_a_clip_moving_or_scaling_posing_bones_does_not_move_the_written_pose(knight):
    """The frame's animation may carry a location or a scale on posing bones (a hips bob);
    the solve keeps bones at their rest offsets, so the writer resets and keys them."""
    import bpy
    from gesture3d_addon.blender.pose_writer import write_pose
    arm, session = knight
    sk = session.skeleton
    for f, k in ((1, 0.0), (20, 1.0)):
        bpy.context.scene.frame_set(f)
        arm.pose.bones["hips"].location = (0.1 + 0.2 * k, -0.2, 0.05)
        arm.pose.bones["hips"].keyframe_insert("location", frame=f)
        arm.pose.bones["lowerarm.l"].scale = (1.3, 1.3 - 0.2 * k, 1.3)
        arm.pose.bones["lowerarm.l"].keyframe_insert("scale", frame=f)
    deltas, t = random_pose(sk, seed=8)
    write_pose(arm, sk, as_result(deltas, t), frame=10)
    _assert_blender_matches_fk(arm, sk, deltas, t)
    bpy.context.scene.frame_set(1)
    bpy.context.scene.frame_set(10)          # the keys hold the pose at its frame
    _assert_blender_matches_fk(arm, sk, deltas, t)
    after = channels(arm)
    assert after[('pose.bones["hips"].location', 0)][1] == pytest.approx(0.1)   # old keys kept
    assert after[('pose.bones["lowerarm.l"].scale', 1)][20] == pytest.approx(1.1)


def test_the_fox_posed_over_its_own_clip_is_the_solved_pose(clean_scene):
    """The Fox's clip bobs its hips (a location on a posing bone) and has a bone between
    the root and the hips: the pose written at frame 1 is still the solved one."""
    import bpy
    from conftest import FOX
    from gesture3d_addon.blender.pose_writer import bones_to_write, write_pose
    from gesture3d_addon.blender.session import CharacterSession
    session = CharacterSession.load(FOX)
    arm, sk = session.armature, session.skeleton
    bpy.context.scene.frame_set(1)
    assert any(abs(x) > 1e-3 for x in arm.pose.bones["b_Hip_01"].location)   # the clip's bob
    assert sk.index("b_Root_00") in bones_to_write(sk) and not sk.posing[sk.index("b_Root_00")]
    deltas, t = random_pose(sk, seed=4, max_angle=0.5)
    write_pose(arm, sk, as_result(deltas, t), frame=1)
    _assert_blender_matches_fk(arm, sk, deltas, t)


def test_a_constraint_that_moves_written_bones_is_reported(knight):
    """An IK constraint on the rig overrides the written rotations: the session says by how
    much and where, and says nothing when the keyed pose is the solved one."""
    import bpy
    from mathutils import Vector
    arm, session = knight
    sk = session.skeleton
    deltas, t = random_pose(sk, seed=6, max_angle=0.5)
    session.apply(as_result(deltas, t), frame=3)
    assert session.last_pose_gap[0] < 1e-4 and session.constraint_warning() is None
    target = bpy.data.objects.new("ik_target", None)
    bpy.context.scene.collection.objects.link(target)
    foot = arm.matrix_world @ arm.pose.bones["lowerleg.l"].tail
    target.location = foot + arm.matrix_world.to_3x3() @ Vector((0.6, -0.6, 0.4))   # away from the foot
    ik = arm.pose.bones["lowerleg.l"].constraints.new("IK")
    ik.target, ik.chain_count = target, 2
    session.apply(as_result(deltas, t), frame=3)
    gap, bone = session.last_pose_gap
    assert gap > 0.05
    assert bone.endswith(".l") and any(k in bone for k in ("leg", "foot", "toes")), bone
    msg = session.constraint_warning()
    assert msg is not None and bone in msg and "constraint" in msg


def test_unkeyed_edits_on_the_frame_do_not_change_the_keyed_pose(knight):
    """The scene already on the frame (no frame change to evaluate it): a keyed location and
    scale cleared without keying (Alt+G / Alt+S) are still what the frame's keys hold, so
    the writer resets and keys them and the frame evaluates to the solved pose."""
    import bpy
    arm, session = knight
    sk = session.skeleton
    pb = arm.pose.bones["spine"]
    for f in (1, 9):
        pb.location, pb.scale = (0.0, 0.05, 0.0), (1.2, 1.2, 1.2)
        pb.keyframe_insert("location", frame=f)
        pb.keyframe_insert("scale", frame=f)
    scene = bpy.context.scene
    scene.frame_set(5)
    pb.location, pb.scale = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)        # unkeyed
    deltas, t = random_pose(sk, seed=11, max_angle=0.5)
    session.apply(as_result(deltas, t), frame=5)
    assert session.last_pose_gap[0] < 1e-4
    scene.frame_set(4)
    scene.frame_set(5)                                                # the frame as the keys give it
    assert tuple(pb.location) == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    assert tuple(pb.scale) == pytest.approx((1.0, 1.0, 1.0), abs=1e-6)
    _assert_blender_matches_fk(arm, sk, deltas, t)


def _root_location_keyed(arm):
    """Key the root's location at frame 1; its three F-curves."""
    from gesture3d_addon.blender.pose_writer import pose_fcurves
    pb = arm.pose.bones["root"]
    pb.location = (0.3, 0.0, 0.0)
    pb.keyframe_insert("location", frame=1)
    return [c for c in pose_fcurves(arm) if c.data_path == 'pose.bones["root"].location']


def test_a_locked_channel_is_refused_before_any_key(knight):
    """A locked F-curve on a channel the writer keys: one input error naming it, before a
    single key is made (keyframe_insert would skip it with a console line only)."""
    from gesture3d_addon.core.errors import Gesture3DInputError
    arm, session = knight
    curves = _root_location_keyed(arm)
    assert len(curves) == 3
    curves[0].lock = True
    before = channels(arm)
    deltas, t = random_pose(session.skeleton, seed=12, max_angle=0.5)
    with pytest.raises(Gesture3DInputError, match=r'pose.bones\["root"\].location\[0\].*locked.*unlock it'):
        session.apply(as_result(deltas, t), frame=5)
    assert channels(arm) == before


def test_an_fcurve_modifier_that_moves_the_keyed_pose_is_reported(knight):
    """A Noise modifier on the root's location moves the keyed pose off the solve: the pose
    is read back as the keys give it, and the warning says so."""
    arm, session = knight
    _root_location_keyed(arm)[0].modifiers.new("NOISE").strength = 0.5
    deltas, t = random_pose(session.skeleton, seed=13, max_angle=0.5)
    session.apply(as_result(deltas, t), frame=5)
    assert session.last_pose_gap[0] > 0.05
    assert "F-curve modifier" in session.constraint_warning()


def test_a_linked_armature_is_refused(clean_scene, tmp_path):
    """An armature linked from a library without an override: keys made on it would be lost
    when the file is saved, so it is an input error that says to make an override."""
    import bpy
    from gesture3d_addon.blender.character import find_armature, import_character
    from gesture3d_addon.blender.session import CharacterSession
    from gesture3d_addon.core.errors import Gesture3DInputError
    from conftest import KNIGHT
    name = find_armature(import_character(KNIGHT)).name
    library = str(tmp_path / "knight_library.blend")
    bpy.ops.wm.save_as_mainfile(filepath=library, copy=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    with bpy.data.libraries.load(library, link=True) as (src, dst):
        dst.objects = list(src.objects)
    for o in dst.objects:
        bpy.context.scene.collection.objects.link(o)
    arm = bpy.data.objects[name]
    assert arm.library is not None
    with pytest.raises(Gesture3DInputError, match="linked from the library.*Library Override"):
        CharacterSession(arm)


def fail_after(monkeypatch, module, name, calls, seen):
    """Make ``module.name`` raise on its call number ``calls + 1``; ``seen`` gets the
    armature state just before (the write half done)."""
    real = getattr(module, name)
    count = [0]

    def wrapper(*args, **kwargs):
        count[0] += 1
        if count[0] > calls:
            seen.append(count[0])
            raise RuntimeError("a failure halfway through the write")
        return real(*args, **kwargs)
    monkeypatch.setattr(module, name, wrapper)


def test_a_write_that_fails_halfway_leaves_the_keys_as_they_were(knight, monkeypatch):
    """An unexpected error after some bones are keyed: the session puts the pose bones,
    every key (the frame's own keys that were being replaced, and the handles of their
    neighbours) and the channel groups back as they were, and the error goes on."""
    import bpy
    from conftest import keyframe_state
    from gesture3d_addon.blender import pose_writer
    arm, session = knight
    sk = session.skeleton
    for f, seed in ((1, 20), (5, 21), (9, 22)):          # the clip's keys; frame 5 is re-keyed
        deltas, t = random_pose(sk, seed=seed, max_angle=0.5)
        session.apply(as_result(deltas, t), frame=f)
    arm.pose.bones["spine"].location = (0.0, 0.02, 0.0)  # an unkeyed edit on the frame
    bpy.context.scene.frame_set(5)
    arm.pose.bones["chest"].rotation_quaternion = (0.9, 0.1, 0.0, 0.0)   # unkeyed
    bpy.context.view_layer.update()
    before = keyframe_state(arm)
    heads = [tuple(pb.head) for pb in arm.pose.bones]
    half_done = []
    fail_after(monkeypatch, pose_writer, "set_rotation", 8, half_done)
    original = pose_writer.write_pose

    def write_and_look(*args, **kwargs):
        try:
            return original(*args, **kwargs)
        except RuntimeError:
            half_done.append(keyframe_state(arm))    # what the failure left before the guard
            raise
    monkeypatch.setattr("gesture3d_addon.blender.session.write_pose", write_and_look)
    deltas, t = random_pose(sk, seed=23, max_angle=0.5)
    with pytest.raises(RuntimeError, match="halfway"):
        session.apply(as_result(deltas, t), frame=5)
    assert half_done[0] == 9
    assert half_done[1]["curves"] != before["curves"]        # eight bones were keyed anew
    assert keyframe_state(arm) == before
    # and evaluated: the bones stand where they stood (no update needed to see it)
    assert np.allclose([tuple(pb.head) for pb in arm.pose.bones], heads, atol=1e-6)


def test_a_first_write_that_fails_leaves_no_action(knight, monkeypatch):
    """On a rig with no animation, a failed write removes the action, slot and animation
    data the first keys created."""
    import bpy
    from conftest import keyframe_state
    from gesture3d_addon.blender import pose_writer
    arm, session = knight
    assert arm.animation_data is None or arm.animation_data.action is None
    actions = sorted(a.name for a in bpy.data.actions)
    rest = keyframe_state(arm)["values"]
    fail_after(monkeypatch, pose_writer, "set_rotation", 3, [])
    deltas, t = random_pose(session.skeleton, seed=24, max_angle=0.5)
    with pytest.raises(RuntimeError, match="halfway"):
        session.apply(as_result(deltas, t), frame=2)
    assert arm.animation_data is None
    assert sorted(a.name for a in bpy.data.actions) == actions
    assert keyframe_state(arm)["values"] == rest


def test_a_failed_write_removes_the_channel_bag_it_made_in_a_shared_action(knight, monkeypatch):
    """The rig given a slot of an action another object is keyed in: the write's first keys
    make the rig's channel bag in the action's strip; a failed write removes it and leaves
    the other object's bag alone. Blender 4.2's actions have no slots: the two objects then
    share the action's F-curves, and a failed write removes the ones it made."""
    import bpy
    from conftest import keyframe_state
    from gesture3d_addon.blender import pose_writer
    arm, session = knight
    other = arm.copy()
    other.name = "Other"
    other.animation_data_clear()
    bpy.context.scene.collection.objects.link(other)
    other.pose.bones["spine"].keyframe_insert("rotation_quaternion", frame=1)
    action = other.animation_data.action
    arm.animation_data_create()
    if hasattr(action, "slots"):
        slot = action.slots.new(id_type="OBJECT", name=arm.name)
        arm.animation_data.action, arm.animation_data.action_slot = action, slot
    else:
        arm.animation_data.action = action
    before, others = keyframe_state(arm), keyframe_state(other)
    if hasattr(action, "slots"):
        assert before["bags"] == [(action.layers[0].name, 1)]
    else:
        assert len(before["curves"]) == 4         # the other object's spine keys, shared
    fail_after(monkeypatch, pose_writer, "set_rotation", 4, [])
    deltas, t = random_pose(session.skeleton, seed=25, max_angle=0.5)
    with pytest.raises(RuntimeError, match="halfway"):
        session.apply(as_result(deltas, t), frame=3)
    assert keyframe_state(arm) == before and keyframe_state(other) == others


def test_a_failed_write_restores_bones_whose_names_need_escaping(knight, monkeypatch):
    """A bone named with a double quote: its F-curves' data paths escape the name, and the
    snapshot finds them (pose.bones["spi\\"ne"])."""
    import bpy
    from conftest import keyframe_state
    from gesture3d_addon.blender import pose_writer
    from gesture3d_addon.blender.session import CharacterSession
    arm, _ = knight
    arm.data.bones["spine"].name = 'spi"ne'
    session = CharacterSession(arm)
    for f, seed in ((1, 26), (5, 27)):
        session.apply(as_result(*random_pose(session.skeleton, seed=seed, max_angle=0.5)), frame=f)
    assert any(fc.data_path.startswith('pose.bones["spi\\"ne"]') for fc in pose_writer.pose_fcurves(arm))
    bpy.context.scene.frame_set(5)
    before = keyframe_state(arm)
    fail_after(monkeypatch, pose_writer, "set_rotation", 8, [])
    with pytest.raises(RuntimeError, match="halfway"):
        session.apply(as_result(*random_pose(session.skeleton, seed=28, max_angle=0.5)), frame=5)
    assert keyframe_state(arm) == before
