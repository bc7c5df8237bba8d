"""The metrics of CONVENTIONS §5 (pure numpy).

A *joints* dict is the ``joints`` of a result (§3) or of a case (§4):
``{bone: {"head_2d": [u, v], "tail_2d": [u, v], "head_3d": [x, y, z], "tail_3d": [x, y, z]}}``.
``parents`` is ``{bone: parent bone or None}`` of the armature (a case file does not carry
the hierarchy; the benchmark manifest does).
"""
from __future__ import annotations

import math

import numpy as np

SUCCESS_PCK = 0.9          # PCK@0.05 at least this ...
SUCCESS_ANGLE_DEG = 20.0   # ... and mean bone angle error at most this
DEPTH_MIN_FRACTION = 0.3   # depth order counts bones with |Δy| > 0.3 · bone length


def leaf_bones(eval_bones, parents):
    """Eval bones that have no child in ``eval_bones``."""
    ev = set(eval_bones)
    has_child = {parents.get(b) for b in eval_bones if parents.get(b) in ev}
    return [b for b in eval_bones if b not in has_child]


def evaluated_joints(joints, eval_bones, parents, kind="2d"):
    """{"<bone>.head" | "<bone>.tail": point} of §5: the head of every eval bone plus the
    tail of each eval bone with no child in ``eval_bones``. ``kind``: "2d" or "3d"."""
    out = {}
    for b in eval_bones:
        out[f"{b}.head"] = np.asarray(joints[b][f"head_{kind}"], float)
    for b in leaf_bones(eval_bones, parents):
        out[f"{b}.tail"] = np.asarray(joints[b][f"tail_{kind}"], float)
    return out


def joint_errors_2d(result, truth, eval_bones, parents):
    """{joint: 2D distance (SVG units)}; a joint missing from the result counts as inf."""
    gt = evaluated_joints(truth, eval_bones, parents, "2d")
    err = {}
    for k, p in gt.items():
        bone, end = k.rsplit(".", 1)
        r = result.get(bone) if result else None
        if r is None or f"{end}_2d" not in r:
            err[k] = math.inf
        else:
            err[k] = float(np.linalg.norm(np.asarray(r[f"{end}_2d"], float) - p))
    return err


def pck(result, truth, eval_bones, parents, H, t):
    """Share of evaluated joints whose 2D error is below ``t·H``."""
    err = np.array(list(joint_errors_2d(result, truth, eval_bones, parents).values()))
    return float(np.mean(err < t * H)) if len(err) else float("nan")


def _vec(j, bone):
    return np.asarray(j[bone]["tail_3d"], float) - np.asarray(j[bone]["head_3d"], float)


def bone_angle_errors(result, truth, eval_bones):
    """{bone: angle (degrees) between result and truth of tail_3d − head_3d}. A missing or
    zero-length bone in the result counts as 180°."""
    out = {}
    for b in eval_bones:
        g = _vec(truth, b)
        if not result or b not in result:
            out[b] = 180.0
            continue
        r = _vec(result, b)
        ng, nr = np.linalg.norm(g), np.linalg.norm(r)
        if ng < 1e-12 or nr < 1e-12:
            out[b] = 180.0
            continue
        c = float(np.clip(g @ r / (ng * nr), -1.0, 1.0))
        out[b] = math.degrees(math.acos(c))
    return out


def segment_vector(joints, bone, eval_bones, parents):
    """The bone's drawn direction: from its head to the head of its first child in
    ``eval_bones`` (glTF imports guess tails that need not point at the child), or
    tail − head for a bone without one."""
    for c in eval_bones:
        if parents.get(c) == bone:
            return np.asarray(joints[c]["head_3d"], float) - np.asarray(joints[bone]["head_3d"], float)
    return _vec(joints, bone)


def segment_angle_errors(result, truth, eval_bones, parents):
    """Supplementary (not §5): {bone: angle (degrees) between result and truth of
    :func:`segment_vector`}. Insensitive to the twist of bones whose tail does not point at
    their child. A missing bone counts as 180°."""
    out = {}
    for b in eval_bones:
        g = segment_vector(truth, b, eval_bones, parents)
        try:
            r = segment_vector(result, b, eval_bones, parents) if result else None
        except KeyError:
            r = None
        ng = np.linalg.norm(g)
        nr = np.linalg.norm(r) if r is not None else 0.0
        if r is None or ng < 1e-12 or nr < 1e-12:
            out[b] = 180.0
            continue
        out[b] = math.degrees(math.acos(float(np.clip(g @ r / (ng * nr), -1.0, 1.0))))
    return out


def depth_order(result, truth, eval_bones):
    """(agreeing, counted): over eval bones whose true |Δy| (tail − head) exceeds 0.3 of the
    true bone length, how many have the same sign of Δy in the result."""
    agree = counted = 0
    for b in eval_bones:
        g = _vec(truth, b)
        if abs(g[1]) <= DEPTH_MIN_FRACTION * np.linalg.norm(g):
            continue
        counted += 1
        if result and b in result:
            r = _vec(result, b)
            if np.sign(r[1]) == np.sign(g[1]):
                agree += 1
    return agree, counted


def case_metrics(result, truth_case, parents, H):
    """All §5 metrics of one case. ``result``: a §3 joints dict (or None on failure),
    ``truth_case``: the §4 case dict, ``H``: drawing diagonal (SVG units)."""
    ev = truth_case["eval_bones"]
    gt = truth_case["joints"]
    ang = bone_angle_errors(result, gt, ev)
    a, n = depth_order(result, gt, ev)
    errs = joint_errors_2d(result, gt, ev, parents)
    e = np.array(list(errs.values()))
    m = {
        "pck05": float(np.mean(e < 0.05 * H)),
        "pck10": float(np.mean(e < 0.10 * H)),
        "angle_mean": float(np.mean(list(ang.values()))),
        "angle_median": float(np.median(list(ang.values()))),
        "angles": ang,
        "joint_errors": errs,
        "depth_agree": a,
        "depth_count": n,
        "H": float(H),
    }
    m["success"] = bool(m["pck05"] >= SUCCESS_PCK and m["angle_mean"] <= SUCCESS_ANGLE_DEG)
    seg = segment_angle_errors(result, gt, ev, parents)
    m["dir_angles"] = seg
    m["dir_mean"] = float(np.mean(list(seg.values())))
    return m


def aggregate(rows):
    """Summary of a group of per-case rows (each: a case_metrics dict plus ``time_s``,
    ``match_2d_s``, ``wall_s``, ``peak_mb``, and ``error`` — a message when the solve failed).

    PCK and the success rate are means over cases (a failed case counts as PCK 0 and not
    successful); bone angle errors are pooled over all eval bones of the solved cases;
    depth order is pooled over the counted bones; times are over solved cases."""
    n = len(rows)
    ok = [r for r in rows if not r.get("error")]
    out = {"cases": n, "errors": n - len(ok)}
    if n == 0:
        return out
    out["pck05"] = float(np.mean([r["pck05"] if not r.get("error") else 0.0 for r in rows]))
    out["pck10"] = float(np.mean([r["pck10"] if not r.get("error") else 0.0 for r in rows]))
    out["success"] = float(np.mean([bool(r.get("success")) and not r.get("error") for r in rows]))
    angles = [v for r in ok for v in r["angles"].values()]
    out["angle_mean"] = float(np.mean(angles)) if angles else float("nan")
    out["angle_median"] = float(np.median(angles)) if angles else float("nan")
    dirs = [v for r in ok for v in r.get("dir_angles", {}).values()]
    out["dir_mean"] = float(np.mean(dirs)) if dirs else float("nan")
    out["dir_median"] = float(np.median(dirs)) if dirs else float("nan")
    cnt = sum(r["depth_count"] for r in ok)
    out["depth"] = float(sum(r["depth_agree"] for r in ok) / cnt) if cnt else float("nan")
    t = [r["time_s"] for r in ok if r.get("time_s") is not None]
    out["time_median"] = float(np.median(t)) if t else float("nan")
    out["time_p90"] = float(np.percentile(t, 90)) if t else float("nan")
    t2 = [r["match_2d_s"] for r in ok if r.get("match_2d_s") is not None]
    out["match_median"] = float(np.median(t2)) if t2 else float("nan")
    w = [r["wall_s"] for r in ok if r.get("wall_s") is not None]
    out["wall_median"] = float(np.median(w)) if w else float("nan")
    pk = [r["peak_mb"] for r in rows if r.get("peak_mb") is not None]
    out["peak_mb"] = float(max(pk)) if pk else float("nan")
    return out
