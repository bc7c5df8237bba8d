#!/usr/bin/env python
"""Generate the Gesture3D ground-truth benchmark (CONVENTIONS §4) into benchmarks/cases/.

    python scripts/make_benchmark.py [--out benchmarks/cases] [--only knight,fox] [--sheet]

For every pose below: import the character into a clean scene, apply a clip frame, turn the
armature object to a descriptive view (yaw about world Z, 0 = facing the viewer, then a
small pitch about world X), evaluate the deformed meshes and draw their VISIBLE OCCLUDING
CONTOURS seen along world +Y (benchlib.contours). Each pose gives a ``clean`` case and two
perturbed variants (rotating through ``noisy``, ``proportions``, ``extra_strokes``,
``occluded``). Ground truth is the posed, rotated armature: every bone's head/tail in world
coordinates and in the SVG frame of CONVENTIONS §1.

Perturbations (benchlib.perturb):
- noisy: smooth wobble + jitter, strokes split into overlapping (overdrawn) or gapped
  pieces, a few traced twice;
- proportions: the arms or legs drawn 30% longer or shorter. The *deformed mesh* is warped
  before its contours are extracted (every joint J of the limb chain goes to R + f·(J − R),
  R the limb root; vertices follow by their skin weights, keeping thickness), so occlusion
  stays right. The ground truth stays the un-perturbed pose (paper Fig. 18 expects similar
  results for 30% longer limbs and foreshortened ones for 30% shorter);
- extra_strokes: a ground line under the figure and hair/cloth/fur flicks;
- occluded: the strokes of a body part removed (lower legs, a forearm, the Fox's tail;
  paper Fig. 19), using the dominant skin-weight bone of each contour point.

benchmarks/manifest.json records each case's parameters and each character's bone
hierarchy (the metrics need it; a §4 case does not carry it).

Everything is deterministic (fixed per-case seeds); running it twice gives identical files.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))  # benchlib reads characters with the add-on's reader

from benchlib import perturb  # noqa: E402
from benchlib.svgio import write_svg  # noqa: E402

PERTURBATIONS = ["noisy", "proportions", "extra_strokes", "occluded"]

# -- characters ------------------------------------------------------------------------
_KAY_EVAL = ["hips", "spine", "chest", "head",
             "upperarm.l", "lowerarm.l", "wrist.l", "upperarm.r", "lowerarm.r", "wrist.r",
             "upperleg.l", "lowerleg.l", "foot.l", "upperleg.r", "lowerleg.r", "foot.r"]
_KAY = dict(
    clips="assets/kaykit/Rig_Medium_General.glb",
    base_yaw=0.0,           # bind pose faces -Y (toes and visor point to -Y)
    eval_bones=_KAY_EVAL,
    limbs={"arms": [["upperarm.l", "lowerarm.l"], ["upperarm.r", "lowerarm.r"]],
           "legs": [["upperleg.l", "lowerleg.l"], ["upperleg.r", "lowerleg.r"]]},
    hide={"lower legs": ["lowerleg.l", "foot.l", "toes.l", "lowerleg.r", "foot.r", "toes.r"],
          "left forearm": ["lowerarm.l", "wrist.l", "hand.l", "handslot.l"],
          "right forearm": ["lowerarm.r", "wrist.r", "hand.r", "handslot.r"]},
    flicks=["head", "chest", "hips"],
)
_CES_EVAL = ["Skeleton_torso_joint_1", "Skeleton_torso_joint_2", "torso_joint_3",
             "Skeleton_neck_joint_1", "Skeleton_neck_joint_2",
             "Skeleton_arm_joint_L__4_", "Skeleton_arm_joint_L__3_", "Skeleton_arm_joint_L__2_",
             "Skeleton_arm_joint_R", "Skeleton_arm_joint_R__2_", "Skeleton_arm_joint_R__3_",
             "leg_joint_L_1", "leg_joint_L_2", "leg_joint_L_3", "leg_joint_L_5",
             "leg_joint_R_1", "leg_joint_R_2", "leg_joint_R_3", "leg_joint_R_5"]
_FOX_EVAL = ["b_Hip_01", "b_Spine01_02", "b_Spine02_03", "b_Neck_04", "b_Head_05",
             "b_LeftUpperArm_09", "b_LeftForeArm_010", "b_LeftHand_011",
             "b_RightUpperArm_06", "b_RightForeArm_07", "b_RightHand_08",
             "b_LeftLeg01_015", "b_LeftLeg02_016", "b_LeftFoot01_017", "b_LeftFoot02_018",
             "b_RightLeg01_019", "b_RightLeg02_020", "b_RightFoot01_021", "b_RightFoot02_022",
             "b_Tail01_012", "b_Tail02_013", "b_Tail03_014"]

CHARACTERS = {
    "knight": dict(_KAY, path="assets/kaykit/Knight.glb"),
    "barbarian": dict(_KAY, path="assets/kaykit/Barbarian.glb"),
    "mage": dict(_KAY, path="assets/kaykit/Mage.glb"),
    "cesiumman": dict(
        path="assets/khronos/CesiumMan/CesiumMan.glb", clips=None,
        base_yaw=0.0,       # faces -Y (toe joints lie at -Y of the ankles)
        eval_bones=_CES_EVAL,
        limbs={"arms": [["Skeleton_arm_joint_L__4_", "Skeleton_arm_joint_L__3_"],
                        ["Skeleton_arm_joint_R", "Skeleton_arm_joint_R__2_"]],
               "legs": [["leg_joint_L_1", "leg_joint_L_2"], ["leg_joint_R_1", "leg_joint_R_2"]]},
        hide={"lower legs": ["leg_joint_L_2", "leg_joint_L_3", "leg_joint_L_5",
                             "leg_joint_R_2", "leg_joint_R_3", "leg_joint_R_5"],
              "left forearm": ["Skeleton_arm_joint_L__3_", "Skeleton_arm_joint_L__2_"],
              "right forearm": ["Skeleton_arm_joint_R__2_", "Skeleton_arm_joint_R__3_"]},
        flicks=["Skeleton_neck_joint_2", "torso_joint_3", "Skeleton_torso_joint_1"],
    ),
    "fox": dict(
        path="assets/khronos/Fox/Fox.glb", clips=None,
        base_yaw=0.0,       # head at -Y, tail at +Y: faces the viewer; views use |yaw| 40..60
        eval_bones=_FOX_EVAL,
        limbs={"legs": [["b_LeftUpperArm_09", "b_LeftForeArm_010"],
                        ["b_RightUpperArm_06", "b_RightForeArm_07"],
                        ["b_LeftLeg01_015", "b_LeftLeg02_016", "b_LeftFoot01_017"],
                        ["b_RightLeg01_019", "b_RightLeg02_020", "b_RightFoot01_021"]]},
        hide={"lower legs": ["b_LeftForeArm_010", "b_LeftHand_011", "b_RightForeArm_07",
                             "b_RightHand_08", "b_LeftFoot01_017", "b_LeftFoot02_018",
                             "b_RightFoot01_021", "b_RightFoot02_022"],
              "tail": ["b_Tail01_012", "b_Tail02_013", "b_Tail03_014"]},
        flicks=["b_Head_05", "b_Neck_04", "b_Spine02_03", "b_Tail02_013", "b_Tail03_014"],
    ),
}

# held out: never used in tuning (see HOLDOUT_POSES)
_RIG_EVAL = ["torso_joint_1", "torso_joint_2", "torso_joint_3", "neck_joint_1", "neck_joint_2",
             "arm_joint_L_1", "arm_joint_L_2", "arm_joint_L_3",
             "arm_joint_R_1", "arm_joint_R_2", "arm_joint_R_3",
             "leg_joint_L_1", "leg_joint_L_2", "leg_joint_L_3", "leg_joint_L_5",
             "leg_joint_R_1", "leg_joint_R_2", "leg_joint_R_3", "leg_joint_R_5"]
CHARACTERS["riggedfigure"] = dict(
    path="assets/khronos/RiggedFigure/RiggedFigure.glb", clips=None,
    base_yaw=0.0,           # faces -Y (toe joints lie at -Y of the ankles)
    eval_bones=_RIG_EVAL,
    limbs={"arms": [["arm_joint_L_1", "arm_joint_L_2"], ["arm_joint_R_1", "arm_joint_R_2"]],
           "legs": [["leg_joint_L_1", "leg_joint_L_2"], ["leg_joint_R_1", "leg_joint_R_2"]]},
    hide={"lower legs": ["leg_joint_L_2", "leg_joint_L_3", "leg_joint_L_5",
                         "leg_joint_R_2", "leg_joint_R_3", "leg_joint_R_5"],
          "left forearm": ["arm_joint_L_2", "arm_joint_L_3"],
          "right forearm": ["arm_joint_R_2", "arm_joint_R_3"]},
    flicks=["neck_joint_2", "torso_joint_3", "torso_joint_1"],
)

# -- poses: (character, clip, frame, yaw_deg, pitch_deg) ---------------------------------
POSES = [
    ("knight", "Throw", 20, 30.0, -5.0),
    ("knight", "PickUp", 12, -40.0, 5.0),
    ("knight", "Spawn_Air", 12, 15.0, -8.0),
    ("knight", "Hit_B", 6, -20.0, 3.0),
    ("knight", "Use_Item", 13, 50.0, 0.0),
    ("knight", "Death_B", 36, -55.0, -4.0),
    ("barbarian", "Throw", 26, -35.0, 4.0),
    ("barbarian", "PickUp", 19, 45.0, -6.0),
    ("barbarian", "Spawn_Ground", 12, -10.0, 8.0),
    ("barbarian", "Interact", 15, 25.0, -3.0),
    ("barbarian", "Death_A", 8, -50.0, 2.0),
    ("barbarian", "Spawn_Air", 19, 5.0, -10.0),
    ("mage", "Throw", 13, 40.0, 6.0),
    ("mage", "PickUp", 6, -25.0, -5.0),
    ("mage", "Spawn_Air", 19, -50.0, 4.0),
    ("mage", "Hit_A", 6, 20.0, -2.0),
    ("mage", "Use_Item", 23, -45.0, 7.0),
    ("mage", "Interact", 12, 55.0, -7.0),
    ("cesiumman", "Anim_0", 10, 40.0, -4.0),
    ("cesiumman", "Anim_0", 20, -45.0, 5.0),
    ("cesiumman", "Anim_0", 29, 55.0, 2.0),
    ("cesiumman", "Anim_0", 39, -30.0, -8.0),
    ("cesiumman", "Anim_0", 45, 20.0, 9.0),
    ("cesiumman", "Anim_0", 4, -58.0, -2.0),
    ("fox", "Run", 6, 55.0, -5.0),
    ("fox", "Run", 17, -50.0, 4.0),
    ("fox", "Walk", 7, 60.0, 8.0),
    ("fox", "Walk", 14, -45.0, -3.0),
    ("fox", "Survey", 33, 50.0, 0.0),
    ("fox", "Run", 22, -58.0, 6.0),
    ("fox", "Survey", 66, -55.0, -6.0),
]

# The held-out set (``--set holdout`` -> benchmarks/holdout/): a character no solver setting
# was ever measured on (RiggedFigure), and clip/character pairs, frames and views the main
# set does not have. It answers "does it hold on drawings the project does not have": run
# it to check a change, never to tune one.
HOLDOUT_POSES = [
    ("riggedfigure", "Anim_0", 5, 30.0, -4.0),
    ("riggedfigure", "Anim_0", 12, -40.0, 6.0),
    ("riggedfigure", "Anim_0", 20, 50.0, 2.0),
    ("riggedfigure", "Anim_0", 27, -20.0, -7.0),
    ("knight", "Idle_B", 30, 35.0, 3.0),
    ("knight", "Interact", 20, -30.0, -5.0),
    ("knight", "Spawn_Ground", 20, 45.0, 6.0),
    ("barbarian", "Hit_B", 8, -40.0, 4.0),
    ("barbarian", "Use_Item", 25, 30.0, -6.0),
    ("barbarian", "Death_B", 20, 10.0, 8.0),
    ("mage", "Death_A", 10, 35.0, -3.0),
    ("mage", "Spawn_Ground", 10, -20.0, 5.0),   # frame 8 until session 24 (see FULL_SIZE_TOL)
    ("mage", "Hit_B", 12, 50.0, -2.0),
    ("cesiumman", "Anim_0", 14, 35.0, 4.0),
    ("cesiumman", "Anim_0", 33, -50.0, -6.0),
    ("fox", "Survey", 50, 40.0, 3.0),
    ("fox", "Walk", 20, -55.0, -4.0),
    ("fox", "Run", 10, 50.0, 6.0),
]
# A second held-out set (``--set fresh`` -> benchmarks/fresh/), made in session 24 after
# choices had been made with the first one's numbers in view: the poses were drawn by
# random.Random(20261221) (4 clip frames per KayKit character, 3 per other character, no
# frame within 2 of one in the other sets, yaw uniform in ±60° — the Fox's |yaw| in
# 45–60° —, pitch in ±10°) and written here before any solver ran on them.
FRESH_POSES = [
    ("knight", "Death_A", 4, 22.0, 1.0),
    ("knight", "Hit_B", 9, -44.0, -9.0),
    ("knight", "Idle_A", 22, 19.0, 0.0),
    ("knight", "Spawn_Ground", 10, -42.0, 0.0),       # drawn: frame 5 (see FULL_SIZE_TOL)
    ("barbarian", "Death_A", 14, 1.0, -6.0),
    ("barbarian", "Death_B", 13, -8.0, 3.0),
    ("barbarian", "Interact", 18, 20.0, 1.0),
    ("barbarian", "Spawn_Ground", 15, -23.0, 4.0),    # drawn: frame 3 (see FULL_SIZE_TOL)
    ("mage", "Death_B", 43, -33.0, 6.0),
    ("mage", "Use_Item", 11, 12.0, 6.0),
    ("mage", "Idle_A", 6, -48.0, 8.0),
    ("mage", "PickUp", 30, -7.0, 5.0),
    ("cesiumman", "Anim_0", 25, -27.0, 3.0),
    ("cesiumman", "Anim_0", 36, 8.0, 2.0),
    ("cesiumman", "Anim_0", 42, 7.0, -9.0),
    ("riggedfigure", "Anim_0", 23, 19.0, -5.0),
    ("riggedfigure", "Anim_0", 16, 28.0, 4.0),
    ("riggedfigure", "Anim_0", 9, 42.0, 5.0),
    ("fox", "Survey", 16, -45.0, 6.0),
    ("fox", "Survey", 78, -56.0, -7.0),
    ("fox", "Run", 3, -51.0, -8.0),
]
SETS = {"main": (POSES, ROOT / "benchmarks" / "cases"),
        "holdout": (HOLDOUT_POSES, ROOT / "benchmarks" / "holdout" / "cases"),
        "fresh": (FRESH_POSES, ROOT / "benchmarks" / "fresh" / "cases")}

#: A pose's bones may differ from their rest length by at most this share (median over the
#: evaluated bones): the KayKit Spawn clips scale the whole character up from nothing
#: (Spawn_Ground: 0.20 of its size at frame 3, 0.47 at 5, 0.87 at 8, 0.99 at 10, 1 from
#: 11), and a pose with bones of other lengths is no pose of the rig (the solver keeps
#: bone lengths by construction). Until session 24 the generator did not check: the
#: held-out Mage Spawn_Ground frame 8 and the fresh set's Knight frame 5 and Barbarian
#: frame 3 were such frames. Each was replaced by the first later frame of its clip at
#: full size that keeps 2 frames from the other sets' frames of that character and clip
#: (10, 10 and 15).
FULL_SIZE_TOL = 0.02
MARGIN = 0.06          # of the drawing's larger side
FIG_H_SVG = 500.0      # rest height of each character in SVG units (sets its scale s)
PROPORTION_VARIANTS = [("arms", 1.3), ("legs", 0.7), ("arms", 0.7), ("legs", 1.3)]


def round_sig(x, n=2):
    return float(f"{x:.{n}g}")


def seed_of(name):
    return zlib.crc32(name.encode())


def case_name(char, clip, frame, pert):
    return f"{char}_{clip.lower().replace('-', '_')}_f{int(frame):03d}_{pert}"


def plan_cases(poses=None):
    """[(pose index, perturbation)] — each pose: clean + two perturbations in rotation."""
    plan = []
    for i, pose in enumerate(POSES if poses is None else poses):
        plan.append((i, "clean"))
        plan.append((i, PERTURBATIONS[(2 * i) % 4]))
        plan.append((i, PERTURBATIONS[(2 * i + 1) % 4]))
    return plan


def bone_size(joints, rest_joints, bones) -> float:
    """Median over ``bones`` of each bone's length in ``joints`` over its length in
    ``rest_joints`` (both ``{bone: (head (3,), tail (3,))}``): 1 for a pose of the rig."""
    def length(j, b):
        return float(np.linalg.norm(np.subtract(j[b][1], j[b][0])))
    return float(np.median([length(joints, b) / length(rest_joints, b) for b in bones
                            if length(rest_joints, b) > 1e-9]))


def _project(P, s):
    """World (k,3) -> provisional drawing coords (u0, v0) = (X/s, -Z/s)."""
    return np.stack([P[:, 0] / s, -P[:, 2] / s], axis=1)


def generate(out_dir, only=None, log=print, poses=None):
    from benchlib.contours import visible_contours
    from benchlib.scene import Character

    poses = POSES if poses is None else poses
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plan = plan_cases(poses)
    manifest = []
    characters = {}
    counters = {}
    for key, cfg in CHARACTERS.items():
        if only and key not in only:
            continue
        items = [(i, p) for i, p in plan if poses[i][0] == key]
        if not items:
            continue
        t0 = time.time()
        char = Character(ROOT / cfg["path"], ROOT / cfg["clips"] if cfg["clips"] else None)
        names = char.bone_names
        bidx = {n: k for k, n in enumerate(names)}
        parents = char.bone_parents()
        children = {}
        for b, p in parents.items():
            if p:
                children.setdefault(p, []).append(b)
        missing = [b for b in cfg["eval_bones"] if b not in bidx]
        if missing:
            raise SystemExit(f"{key}: eval bones not in the armature: {missing}")
        characters[key] = {"path": cfg["path"], "parents": parents,
                            "eval_bones": list(cfg["eval_bones"])}
        char.set_rest()
        rest_joints = char.joints_3d()
        rest = np.concatenate([v for v, _, _ in char.deformed_parts()])
        rest_h = float(np.ptp(rest[:, 2]))
        s = round_sig(rest_h / FIG_H_SVG)
        fig_h = rest_h / s
        log(f"{key}: {len(names)} bones, {len(char.meshes)} mesh parts, rest height "
            f"{rest_h:.3f}, scale {s}")
        cache = {}
        for i, pert in items:
            _, clip, frame, yaw, pitch = poses[i]
            name = case_name(key, clip, frame, pert)
            rng = np.random.default_rng(seed_of(name))
            char.set_pose(clip, frame, yaw, pitch, cfg["base_yaw"])
            joints = char.joints_3d()
            size = bone_size(joints, rest_joints, cfg["eval_bones"])
            if abs(size - 1.0) > FULL_SIZE_TOL:
                raise SystemExit(f"{name}: the clip {clip} has the character's bones at {size:.2f} "
                                 f"of their length at frame {frame}; a pose keeps bone lengths, "
                                 f"so pick a frame where the character is at full size")
            parts = char.deformed_parts()
            params = {}
            step = rest_h / 260.0
            min_len = 0.01 * rest_h
            if pert == "proportions":
                n_prop = counters.get((key, "proportions"), 0)
                counters[(key, "proportions")] = n_prop + 1
                limbs = list(cfg["limbs"])
                variants = [v for v in PROPORTION_VARIANTS if v[0] in limbs] or \
                    [(limbs[0], 1.3), (limbs[0], 0.7)]
                # start each character at a different variant so all four are covered
                limb, factor = variants[(n_prop + list(CHARACTERS).index(key)) % len(variants)]
                params = {"limbs": limb, "factor": factor}
                parts = [(perturb.stretch_limbs(v, w, names, joints, children,
                                                cfg["limbs"][limb], factor), t, w)
                         for v, t, w in parts]
                raw = visible_contours([(v, t, w.argmax(1)) for v, t, w in parts],
                                       height=rest_h, step=step, min_len=min_len)
            else:
                if i not in cache:
                    cache[i] = visible_contours([(v, t, w.argmax(1)) for v, t, w in parts],
                                                height=rest_h, step=step, min_len=min_len)
                raw = cache[i]
            strokes = [(perturb.smooth(_project(P, s), 3, 0.5), L) for P, L in raw]
            j2 = {b: (np.array([h[0], -h[2]]) / s, np.array([t[0], -t[2]]) / s)
                  for b, (h, t) in joints.items()}
            if pert == "noisy":
                strokes = perturb.noisy(strokes, rng, fig_h)
            elif pert == "extra_strokes":
                segs = {bidx[b]: j2[b] for b in names}
                strokes = perturb.extra_strokes(strokes, rng, fig_h,
                                                [bidx[b] for b in cfg["flicks"]], segs)
                params = {"ground_line": True}
            elif pert == "occluded":
                n_occ = counters.get((key, "occluded"), 0)
                counters[(key, "occluded")] = n_occ + 1
                options = list(cfg["hide"])
                # alternate: the first option (lower legs), then one of the others
                k = list(CHARACTERS).index(key) + n_occ // 2
                part = options[0] if n_occ % 2 == 0 else options[1 + k % (len(options) - 1)]
                params = {"hidden": part}
                strokes = perturb.occlude(strokes, [bidx[b] for b in cfg["hide"][part]],
                                          min_len=0.01 * fig_h)
            strokes = perturb.finish(strokes, tol=0.3, min_len=0.01 * fig_h
                                     if pert != "extra_strokes" else 0.0)
            pts = np.concatenate([P for P, _ in strokes])
            lo, hi = pts.min(0), pts.max(0)
            m = MARGIN * float(max(hi - lo))
            off = m - lo                        # u = u0 + off[0], v = v0 + off[1]
            tx = -s * off[0]
            tz = s * off[1]
            W, Hh = (hi - lo) + 2 * m
            svg_strokes = [P + off for P, _ in strokes]
            # no <title>: the drawing carries nothing about the pose but its strokes
            write_svg(out_dir / f"{name}.svg", svg_strokes, W, Hh)
            jout = {}
            for b in names:
                h, t = joints[b]
                jout[b] = {
                    "head_2d": [round((h[0] - tx) / s, 3), round(-(h[2] - tz) / s, 3)],
                    "tail_2d": [round((t[0] - tx) / s, 3), round(-(t[2] - tz) / s, 3)],
                    "head_3d": [round(float(x), 6) for x in h],
                    "tail_3d": [round(float(x), 6) for x in t],
                }
            case = {
                "version": 1,
                "character": os.path.relpath(ROOT / cfg["path"], out_dir.resolve()),
                "armature": None,
                "scale": s,
                "perturbation": pert,
                "source": {"clip": clip, "frame": int(frame), "yaw_deg": float(yaw),
                           "pitch_deg": float(pitch)},
                "eval_bones": list(cfg["eval_bones"]),
                "joints": jout,
            }
            with open(out_dir / f"{name}.json", "w") as f:
                json.dump(case, f, indent=1)
                f.write("\n")
            manifest.append({"name": name, "character": key, "perturbation": pert,
                             "params": params, "strokes": len(svg_strokes),
                             "points": int(sum(len(p) for p in svg_strokes))})
            log(f"  {name}: {len(svg_strokes)} strokes, {manifest[-1]['points']} points")
        characters[key]["scale"] = s
        log(f"{key}: {len(items)} cases in {time.time() - t0:.1f} s")
    return manifest, characters


def overview_sheet(out_dir, manifest, characters, png):
    from benchlib.sheets import contact_sheet
    from benchlib.svgio import read_svg_polylines

    entries = []
    for e in manifest:
        with open(Path(out_dir) / f"{e['name']}.json") as f:
            gt = json.load(f)
        entries.append({"strokes": read_svg_polylines(Path(out_dir) / f"{e['name']}.svg"),
                        "gt": gt, "parents": characters[e["character"]]["parents"],
                        "title": e["name"]})
    contact_sheet(entries, png, ncols=6)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", default="main", choices=sorted(SETS),
                    help="main: the benchmark; holdout, fresh: drawings kept out of all tuning")
    ap.add_argument("--out", default=None, help="default: the set's cases folder")
    ap.add_argument("--only", default=None, help="comma-separated character keys")
    ap.add_argument("--sheet", default=None, help="also write an overview PNG of the cases "
                    "with their true skeletons")
    args = ap.parse_args(argv)
    only = set(args.only.split(",")) if args.only else None
    t0 = time.time()
    poses, default_out = SETS[args.set]
    out = Path(args.out) if args.out else default_out
    if only is None and out.exists():
        for f in list(out.glob("*.svg")) + list(out.glob("*.json")):
            f.unlink()
    manifest, characters = generate(out, only, poses=poses)
    manifest.sort(key=lambda e: e["name"])
    if only is None:
        with open(out.parent / "manifest.json", "w") as f:
            json.dump({"generator": "scripts/make_benchmark.py --set " + args.set,
                       "characters": characters,
                       "cases": manifest}, f, indent=1)
            f.write("\n")
    if args.sheet:
        overview_sheet(out, manifest, characters, args.sheet)
    print(f"{len(manifest)} cases written to {out} in {time.time() - t0:.1f} s")


if __name__ == "__main__":
    main()
