"""Writing a solved pose onto the armature, and reading the posed bones back."""
from __future__ import annotations

import bpy
import numpy as np
from mathutils import Quaternion, Vector

from ..core.errors import Gesture3DInputError
from ..core.kinematics import forward_kinematics, local_pose
from .frames import evaluate_at_frame, view_layer_of

#: A written pose further than this (fraction of a bone's length) from the solve is reported.
POSE_GAP_TOLERANCE = 1e-3


def bones_to_write(skeleton) -> list[int]:
    """Indices of the bones a pose is written to: the posing bones, the root bones (which
    carry the character's translation) and every bone between them (the Fox's
    ``b_Root_00``: the solve keeps it at its bind local rotation, which a clip may have
    changed). Other bones keep their values and keys."""
    write = np.array([bool(skeleton.posing[b]) or skeleton.parents[b] < 0
                      for b in range(skeleton.n_bones)])
    for b in np.flatnonzero(skeleton.posing):
        p = skeleton.parents[b]
        while p >= 0 and not write[p]:
            write[p] = True
            p = skeleton.parents[p]
    return [int(b) for b in np.flatnonzero(write)]


def keyed_bones(skeleton) -> list[str]:
    """The names of the pose bones :func:`write_pose` sets and keys (:func:`bones_to_write`)."""
    return [skeleton.bone_names[b] for b in bones_to_write(skeleton)]


def set_rotation(pose_bone, quat) -> list[str]:
    """Set ``pose_bone``'s rotation from ``quat (w, x, y, z)`` in its own rotation mode.
    Returns the data paths that were set."""
    q = Quaternion([float(x) for x in quat])
    mode = pose_bone.rotation_mode
    if mode == "QUATERNION":
        pose_bone.rotation_quaternion = q
        return ["rotation_quaternion"]
    if mode == "AXIS_ANGLE":
        # in double precision: mathutils' to_axis_angle (a single-precision acos of w) gives
        # angle 0 for any rotation below about 5e-4 rad
        w, v = float(quat[0]), np.asarray(quat[1:], dtype=np.float64)
        if w < 0.0:
            w, v = -w, -v
        norm = float(np.linalg.norm(v))
        axis = v / norm if norm > 0.0 else np.array([0.0, 1.0, 0.0])
        angle = 2.0 * float(np.arctan2(norm, w))
        pose_bone.rotation_axis_angle = (angle, float(axis[0]), float(axis[1]), float(axis[2]))
        return ["rotation_axis_angle"]
    pose_bone.rotation_euler = q.to_euler(mode, pose_bone.rotation_euler)
    return ["rotation_euler"]


def require_local(armature) -> None:
    """An input error for an armature linked from a library without a Library Override:
    keys made on it live in this session only and are lost when the file is saved."""
    lib = getattr(armature, "library", None)
    if lib is not None:
        raise Gesture3DInputError(
            f"Armature '{armature.name}' is linked from the library '{lib.filepath}', so keys made on it "
            "would not be saved: make it a Library Override (Object > Library Override > Make), then pose again.")


def channel_owners(armature) -> list:
    """What holds ``armature``'s F-curves and channel groups: its slot's channel bag on every
    layer's strips (Blender 4.4+ layered actions), else the action itself (4.2 legacy
    actions); none without an action."""
    ad = armature.animation_data
    if ad is None or ad.action is None:
        return []
    action = ad.action
    layers = getattr(action, "layers", None)
    if layers is None:
        return [action]
    slot = getattr(ad, "action_slot", None)
    bags = (strip.channelbag(slot) if slot is not None else None
            for layer in layers for strip in layer.strips)
    return [bag for bag in bags if bag is not None]


def pose_fcurves(armature) -> list:
    """The F-curves of ``armature``'s action (:func:`channel_owners`)."""
    return [fc for owner in channel_owners(armature) for fc in owner.fcurves]


def bone_path_prefixes(bone_names) -> tuple[str, ...]:
    """The data-path prefixes of the pose bones ``bone_names`` (``pose.bones["name"]``, the
    name escaped as Blender escapes it: a ``"`` or ``\\`` in a bone name)."""
    return tuple(f'pose.bones["{bpy.utils.escape_identifier(name)}"]' for name in bone_names)


def require_keyable(armature, bone_names) -> None:
    """An input error, before anything is written, when a channel the writer keys on one of
    ``bone_names`` is locked or baked to samples: ``keyframe_insert`` would skip it (Blender
    only prints a line) and the frame would keep its old value."""
    prefixes = bone_path_prefixes(bone_names)
    for fc in pose_fcurves(armature):
        if not fc.data_path.startswith(prefixes):
            continue
        why = "locked" if fc.lock else ("baked to samples" if len(fc.sampled_points) else None)
        if why:
            raise Gesture3DInputError(
                f"The F-curve {fc.data_path}[{fc.array_index}] of '{armature.name}' is {why}, so the pose "
                f"cannot be keyed on it: {'unlock it' if fc.lock else 'turn its samples back into keyframes'} "
                "in the Graph Editor (Channel menu), then pose again.")


def write_pose(armature, skeleton, result, frame: int | None = None, keyframe: bool = True,
               scene=None) -> int:
    """Write ``result`` (a PoseResult) onto ``armature``'s pose bones and key it.

    frame : the frame that receives the keys (the scene moves to it first when it stands
        elsewhere, so the pose is written over that frame's evaluated animation); None keys
        nothing.
    scene : the scene the armature is posed in (None: the context's).
    Only :func:`bones_to_write` are touched; other bones' values and every other frame's
    keys stay as they were. A written bone's location (zero but for root bones) and scale
    (one) are set and keyed too when the frame's animation had moved or scaled it, so the
    keyed pose is the solved one. Works with Blender 4.2 actions and 5.0 layered actions
    (``keyframe_insert`` creates the action, layer, strip and slot when missing).
    Returns the number of bones written.
    """
    scene = bpy.context.scene if scene is None else scene
    writing = bones_to_write(skeleton)
    if keyframe and frame is not None:
        require_keyable(armature, keyed_bones(skeleton))
    evaluate_at_frame(scene, frame, armature)
    quats, locs = local_pose(skeleton, result.deltas, result.root_translation)
    pose_bones = armature.pose.bones
    written = 0
    for b in writing:
        pb = pose_bones[skeleton.bone_names[b]]
        paths = set_rotation(pb, quats[b])
        # the solved pose keeps every bone at its rest offset and size: a clip's location
        # or scale on a posing bone (the Fox's hips bob) would move the pose off the solve
        if skeleton.parents[b] < 0 or any(abs(x) > 0.0 for x in pb.location):
            pb.location = Vector([float(x) for x in locs[b]])
            paths.append("location")
        if any(abs(x - 1.0) > 0.0 for x in pb.scale):
            pb.scale = Vector((1.0, 1.0, 1.0))
            paths.append("scale")
        if keyframe and frame is not None:
            for path in paths:
                pb.keyframe_insert(data_path=path, frame=int(frame), group=pb.name)
        written += 1
    view_layer_of(scene, armature).update()
    return written


def read_posed_bones(armature, skeleton, scene=None):
    """Posed ``(heads, tails)``, each ``(B, 3)``, in the skeleton's view frame, as Blender
    evaluates them in ``scene`` (None: the context's; ``view_layer.update()`` first)."""
    view_layer_of(bpy.context.scene if scene is None else scene, armature).update()
    m = skeleton.view_from_armature
    heads = np.array([armature.pose.bones[n].head[:] for n in skeleton.bone_names])
    tails = np.array([armature.pose.bones[n].tail[:] for n in skeleton.bone_names])
    return heads @ m[:3, :3].T + m[:3, 3], tails @ m[:3, :3].T + m[:3, 3]


def pose_gap(skeleton, result, heads, tails):
    """``(gap, bone name)``: the largest distance, over the written bones' heads and tails,
    between Blender's evaluated pose ``heads, tails (B, 3)`` (:func:`read_posed_bones`) and
    the solved pose's forward kinematics, as a fraction of that bone's length; and the
    bone where it is. A constraint on the rig (IK, Copy Rotation, Child Of ...) that moves
    written bones makes it large."""
    h_fk, t_fk = forward_kinematics(skeleton, result.deltas, result.root_translation)
    lengths = np.maximum(np.linalg.norm(skeleton.rest_tails - skeleton.rest_heads, axis=1), 1e-12)
    bones = np.asarray(bones_to_write(skeleton))
    gap = np.maximum(np.linalg.norm(heads - h_fk, axis=1), np.linalg.norm(tails - t_fk, axis=1))
    rel = gap[bones] / lengths[bones]
    i = int(np.argmax(rel))
    return float(rel[i]), skeleton.bone_names[bones[i]]
