"""The pipeline: drawing + skeleton -> pose.

Stages (see docs/ARCHITECTURE.md):

1. ``prepare``: the posing skeleton (:class:`~.skeleton.JointGraph`) and the drawing scale.
2. ``match_2d``: joint positions in the drawing (SVG units) — the paper's §5–6 matcher,
   or the ``bind`` baseline.
3. ``depth_3d``: bone rotations in the view frame — the paper's §7 solve, or the
   ``bind`` baseline (bind rotations).
4. placement: the drawing's offset ``(tx, tz)`` so the character stays where it stands.

The result (:class:`PoseResult`) is written onto the armature by the Blender adapter and
into the result JSON (CONVENTIONS §3) by :mod:`.result_json`.
"""
from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field

import numpy as np

from .drawing import Drawing
from .errors import Gesture3DInputError, Gesture3DScaleError
from .kinematics import checked_deltas, forward_kinematics, joint_positions, project_to_drawing
from .rotations import orthonormalize
from .skeleton import JointGraph, Skeleton, build_joint_graph

#: Methods the pipeline knows. ``gesture3d`` is the paper's method (§5–7: the 2D matcher,
#: then the 3D depth solve); ``gesture3d_fit`` adds a last stage beyond the paper, fitting
#: the skinned mesh's visible contours to the drawing (core/fitting) from the matcher's
#: best solution and a few turned bind poses, and once more from differently placed and
#: turned bind poses — slower, more accurate (BENCHMARKS.md); ``bind``
#: is the named baseline: the bind pose scaled and placed on the drawing's bounding box.
METHODS = ("gesture3d_fit", "gesture3d", "bind")
DEFAULT_METHOD = "gesture3d_fit"
#: Root yaws (degrees) of the bind poses that also start the mesh fit.
FIT_BIND_YAWS_DEG = (-40.0, 0.0, 40.0)
#: The mesh fit runs once from the matcher's pose and the bind poses centred on the drawing
#: by their joints' box, and once more (a restart, ``fit_pose_to_drawing(restarts=...)``)
#: from the bind poses centred by their skin's box (its top on the drawing's top for a much
#: shorter drawing, FIT_RESTART_TOP_WHEN_SHORTER; when the first run ends at or above
#: ``FitOptions.restart_energy``, by default always); the lower energy wins. False: one run.
FIT_SKIN_CENTRED_RESTART = True
#: Root yaws (degrees) of the restart's bind poses: the first list's turned by -10°, so the
#: two funnels start from different turns as well as placements. With the first list's
#: own yaws the restart often ended in the same basin. Clean dev eval, benchmark 31 /
#: held out 18 (success, angle median):
#:
#:   (-40, 0, 40) 15/31 12.2° / 12/18 9.4°;   (-50, -10, 30) 17/31 11.8° / 12/18 8.9°;
#:   (-30, 10, 50) 17/31 11.5° / 11/18 8.6°;  (-60, -20, 20, 60) 17/31 11.6° / 12/18 8.0°
#:
#: The four-yaw list costs a fourth start on the child. These differences are a case or two,
#: within the search's spread, but the median improves in every one; the held-out
#: drawings were measured for all four, so they are no independent check of this choice.
FIT_RESTART_YAWS_DEG = (-50.0, -10.0, 30.0)
#: The restart's bind poses go with their skin's top on the drawing's top, not centred, when
#: the drawing is less than this share of their height (``bind_starts(top_when_shorter=)``):
#: a figure drawn that much shorter than it stands is crouched, kneeling or bent over, and
#: its head is still the drawing's top. Clean dev eval (session 24), the 9 drawings below
#: 0.9 of the standing height (4 benchmark, 5 held out): knight_spawn_ground's energy
#: 0.352 -> 0.056, PCK@0.05 0.52 -> 1.00, gained; the other 8 pass or fail as before; every
#: drawing at or above the ratio fits as before, to the bit: benchmark 22 of 31 as before,
#: held out 12 -> 13 of 18 (its mage_spawn_ground then frame 8, since replaced: the clip
#: had the character at 0.87 of its size). Top-aligned whenever shorter (ratio 1): 21 of
#: 31 (cesiumman f039 and fox_survey_f033 lost, barbarian_interact gained), 13 of 18. The
#: ratio was chosen with the held-out numbers in view (scripts/dev_fitting_eval.py,
#: session 24).
FIT_RESTART_TOP_WHEN_SHORTER = 0.9
#: The last this many of the bind starts are searched by the fit's child process while the
#: matcher runs here (the others, after the matcher, here: the two processes then finish
#: at about the same time on 2 cores).
FIT_BIND_SEARCHED_AHEAD = 2
#: Matcher alternatives lifted to 3D to start the mesh fit (0: the best embedding only; on
#: the benchmark more bind yaws and basin hops paid better than the alternatives).
FIT_ALTERNATIVES = 0
#: ``scale='auto'`` with the default method: the box estimate's scale tried by quick mesh
#: fits at factors of it (``fitting.scale.probe_scale``). On the benchmark's 31 clean
#: drawings posed at ``auto`` (scripts/benchmark.py --scale-auto) the box estimate is
#: 0.56-1.24 of the true scale and the fit passes 9 (PCK@0.05 68.2%), with the probe 11
#: (88.6%; held out 10 -> 11 of 18, fresh 13 -> 14 of 21); at the true scale 22. README
AUTO_SCALE_PROBE = True
#: ... and the pose fitted at the probed scale tries it again about its own
#: (``fitting.scale.refine_scale``); a scale moved by more than ``AUTO_SCALE_REFINE_MIN``
#: (relative) is solved again there. README "Drawings without a scale"
AUTO_SCALE_REFINE = True
AUTO_SCALE_REFINE_MIN = 0.01
#: A given scale may differ from the drawing/character size ratio by at most this factor.
MAX_SCALE_MISMATCH = 5.0
#: ``sequence_scales``: a drawing whose probed scale is more than this factor off the
#: storyboard's (the median) is drawn at another size (a close-up) and finds its own; on
#: the five clip sequences of scripts/dev_sequence_eval.py the probes lie within 0.96-1.05
#: of their median
SEQUENCE_SCALE_SPREAD = 1.1


@dataclass
class PoseResult:
    """A solved pose.

    method : str, the solve method (``'bind'`` is the baseline)
    scale : float, world units per SVG unit
    offset : (2,) float, drawing offset ``(tx, tz)`` (CONVENTIONS §1), world units
    deltas : (B, 3, 3) float, per-bone view-frame delta rotations (see kinematics)
    root_translation : (3,) float, view frame, world units
    joints_2d : (J, 2) float, the 2D embedding of the posing joints, SVG units
    heads, tails : (B, 3) float, posed bones in the view frame
    timings : dict of stage -> seconds
    energy : dict of term -> value
    matched_segments : dict joint name -> list of (stroke index, first sample, last sample,
        side): contour segments the matcher assigned to the bone ending at that joint
        (and to the joint itself); indexes refer to ``samples``
    samples : list of (N_k, 2) float, the matcher's resampled strokes (SVG units)
    coverage : float, share of the drawing's contours explained by the embedding
    status : str, the 3D solve's status
    alternatives : list of PoseResult, further ranked solutions (best first), may be empty
    undrawn_bones : list of str, the first bone of each limb that explains no strokes (left
        out of the drawing, or hidden), left at its bind bend by the mesh fit
        (fitting/undrawn.py); empty otherwise
    """

    method: str
    scale: float
    offset: np.ndarray
    deltas: np.ndarray
    root_translation: np.ndarray
    joints_2d: np.ndarray
    heads: np.ndarray = None
    tails: np.ndarray = None
    timings: dict = field(default_factory=dict)
    energy: dict = field(default_factory=dict)
    matched_segments: dict = field(default_factory=dict)
    alternatives: list = field(default_factory=list)
    coverage: float = float("nan")
    samples: list = field(default_factory=list)
    status: str = "ok"
    undrawn_bones: list = field(default_factory=list)

    @property
    def is_baseline(self) -> bool:
        return self.method == "bind"

    def undrawn_note(self) -> str:
        """``"; no strokes of their own: upperleg.l, upperleg.r, left at the bind bend"``
        when the fit put limbs that explain no strokes (left out of the drawing, or hidden
        behind another part) back at their bind bend, else ``""`` (the end of the
        operator's and the command line's one-line report: the limbs to check first)."""
        if not self.undrawn_bones:
            return ""
        return f"; no strokes of their own: {', '.join(self.undrawn_bones)}, left at the bind bend"


def estimate_scale(drawing: Drawing, graph: JointGraph, skeleton: Skeleton) -> float:
    """World units per SVG unit, from the drawing's and the bind figure's extents.

    Compares the larger side of the drawing's bounding box with the larger side of the
    character's front-view bind extent (mesh vertices, or joints).
    """
    lo, hi = drawing.bbox()
    d_size = float(np.max(hi - lo))
    pts = skeleton.vertices if len(skeleton.vertices) else graph.positions
    ext = pts.max(axis=0) - pts.min(axis=0)
    c_size = float(max(ext[0], ext[2]))
    if d_size <= 0 or c_size <= 0:
        raise Gesture3DInputError(
            f"The drawing {drawing.source} has no extent: draw the whole figure.")
    return c_size / d_size


def sequence_probe(skeleton: Skeleton, drawing: Drawing, graph: JointGraph):
    """``(box estimate, probed scale, seconds)`` of one storyboard drawing, for
    :func:`shared_scales` (``fitting.scale.probe_scale`` from the box estimate)."""
    from .fitting.scale import probe_scale
    t = time.perf_counter()
    s_box = estimate_scale(drawing, graph, skeleton)
    return s_box, probe_scale(skeleton, graph, drawing, s_box)[0], time.perf_counter() - t


def shared_scales(probes):
    """``(shared, scales)`` from the drawings' :func:`sequence_probe` (None for a drawing
    that could not be probed): ``shared`` the median of the probed scales, ``scales[i]``
    ``shared`` for a drawing probed within a factor ``SEQUENCE_SCALE_SPREAD`` of it either
    way and None for one drawn at another size or not probed (it is solved at ``'auto'`` on
    its own). The drawings share a scale only when more than half of the probed ones lie
    within that factor of the median and of each other (one size): else ``(None, all
    None)`` — two drawings probed 20% apart, or half wide shots and half close-ups, are not
    one size, and their median is neither's."""
    probed = np.array([p[1] for p in probes if p is not None], float)
    none = (None, [None] * len(probes))
    if not len(probed):
        return none
    shared = float(np.median(probed))
    spread = np.log(SEQUENCE_SCALE_SPREAD)
    inside = np.abs(np.log(probed / shared)) <= spread
    if 2 * inside.sum() <= len(probed) or np.log(probed[inside].max() / probed[inside].min()) > spread:
        return none
    return shared, [shared if p is not None and abs(np.log(p[1] / shared)) <= spread else None
                    for p in probes]


def sequence_scales(skeleton: Skeleton, drawings, graph: JointGraph | None = None):
    """One scale for a storyboard's drawings made at one size, for ``scale='auto'`` with the
    default method: ``(shared, scales, probes)`` (:func:`sequence_probe` of each drawing,
    :func:`shared_scales`). One drawing's probe is a few percent off, a different few for
    each pose; the median of a storyboard's is closer, and one solve at it replaces the
    solve, refine and second solve of ``auto`` per drawing (each is still probed): on five
    clip sequences 35 of 40 drawings pass, against 25 at each drawing's own ``auto`` and 34
    at the true scale (README, *Storyboards*).
    A skeleton without mesh triangles (nothing to probe) gets None for every drawing and
    no probes."""
    graph = graph if graph is not None else build_joint_graph(skeleton)
    drawings = list(drawings)
    if not len(skeleton.triangles) or not drawings:
        return None, [None] * len(drawings), []
    probes = [sequence_probe(skeleton, d, graph) for d in drawings]
    shared, scales = shared_scales(probes)
    return shared, scales, probes


def note_sequence_scale(result: PoseResult, probe) -> PoseResult:
    """Record on ``result`` (solved at a :func:`sequence_scales` scale) its drawing's
    ``probe`` ``(box estimate, probed scale, seconds)``: the energies' ``scale_box``,
    ``scale_probe_factor`` and ``scale_shared_factor`` (the scale used over the box), the
    probe's seconds in ``timings['scale_probe']`` and ``timings['total']``."""
    s_box, s_probe, seconds = probe
    for r in [result, *result.alternatives]:
        r.energy["scale_box"] = float(s_box)
        r.energy["scale_probe_factor"] = float(s_probe / s_box)
        r.energy["scale_shared_factor"] = float(r.scale / s_box)
        r.timings["scale_probe"] = float(seconds)
        r.timings["total"] = r.timings.get("total", 0.0) + float(seconds)
    return result


def check_scale(scale) -> float | None:
    """``None`` for automatic, else a positive finite float (or an input error)."""
    if scale is None or (isinstance(scale, str) and scale.strip().lower() == "auto"):
        return None
    try:
        s = float(scale)
    except (TypeError, ValueError):
        raise Gesture3DInputError(
            f"Scale '{scale}' is not a number: give world units per drawing unit "
            "(e.g. 0.004) or 'auto'.") from None
    if not np.isfinite(s) or s <= 0:
        raise Gesture3DInputError(
            f"Scale {scale} must be a positive number of world units per drawing unit, or 'auto'.")
    return s


def solve_bind_baseline(skeleton: Skeleton, graph: JointGraph, drawing: Drawing, scale: float):
    """The ``bind`` baseline: bind rotations, the figure centred on the drawing's box.

    Returns ``(deltas (B, 3, 3), root_translation (3,), joints_2d (J, 2))`` with the
    drawing at offset (0, 0).
    """
    deltas = np.tile(np.eye(3), (skeleton.n_bones, 1, 1))
    rest_2d = project_to_drawing(graph.positions, scale, (0.0, 0.0))
    lo, hi = drawing.bbox()
    shift_2d = (lo + hi) / 2 - (rest_2d.min(axis=0) + rest_2d.max(axis=0)) / 2
    root_translation = np.array([shift_2d[0] * scale, 0.0, -shift_2d[1] * scale])
    return deltas, root_translation, rest_2d + shift_2d


def place_on_ground(skeleton: Skeleton, graph: JointGraph, deltas, root_translation):
    """Drawing offset ``(tx, tz)`` and the corrected root translation that keep the root
    joint's x and the lowest joint's z where they are in the bind pose (the character
    stays where it stands), for a drawing that has no world placement of its own (SVG)."""
    posed = joint_positions(skeleton, graph, deltas, root_translation)
    root = int(np.flatnonzero(graph.parents < 0)[0])
    dx = graph.positions[root, 0] - posed[root, 0]
    dz = graph.positions[:, 2].min() - posed[:, 2].min()
    offset = np.array([dx, dz])
    return offset, np.asarray(root_translation, float) + np.array([dx, 0.0, dz])


def solve_pose(skeleton: Skeleton, drawing: Drawing, scale=None, method: str = DEFAULT_METHOD,
               graph: JointGraph | None = None, anchor: str = "ground", limits=None,
               n_alternatives: int = 0, start_pose=None, scale_probe=None) -> PoseResult:
    """Pose ``skeleton`` from ``drawing``.

    scale : world units per SVG unit, or None / 'auto' to estimate it
    method : one of :data:`METHODS`
    graph : a precomputed posing skeleton (:func:`build_joint_graph`), reused across drawings
    anchor : ``'ground'`` keeps the character where it stands (SVG drawings);
        ``'drawing'`` keeps the drawing's own placement (offset 0: Grease Pencil strokes
        drawn in the scene)
    limits : the rig's rotation limits (``depth.RigLimits``) or None
    n_alternatives : also lift this many of the matcher's ranked alternative embeddings to
        3D (``PoseResult.alternatives``; left/right and depth flips a user may prefer)
    start_pose : ``(B, 3, 3)`` deltas of a pose the fit also starts from (centred on the
        drawing: ``fitting.pose_start``), or None. A storyboard passes its previous
        drawing's pose: consecutive drawings are often near (five clip sequences: 31 -> 34
        of 40 drawings pass, docs/FIT_NOTES.md). Only the default method uses it.
    scale_probe : at ``scale='auto'``, this drawing's :func:`sequence_probe` ``(box
        estimate, probed scale, seconds)`` when it was probed already (a storyboard's
        drawing at another size than the others), so the probe is not run again; ignored
        when its box estimate is not this skeleton's (another rig, or the rig elsewhere).
    """
    if method not in METHODS:
        raise Gesture3DInputError(f"Unknown method '{method}': use one of {', '.join(METHODS)}.")
    if anchor not in ("ground", "drawing"):
        raise ValueError("anchor must be 'ground' or 'drawing'")
    if not drawing.strokes or len(drawing.points) < 2:
        raise Gesture3DInputError(
            f"The drawing {drawing.source} has no strokes: draw the pose first.")
    if start_pose is not None:
        start_pose = checked_deltas(skeleton, start_pose, "start_pose")
    t0 = time.perf_counter()
    graph = graph if graph is not None else build_joint_graph(skeleton)
    s = check_scale(scale)
    s_auto = estimate_scale(drawing, graph, skeleton)
    if s is None:
        s = s_auto
        if method == "gesture3d_fit" and AUTO_SCALE_PROBE and len(skeleton.triangles):
            return _solve_at_found_scale(skeleton, drawing, s_auto, graph, anchor, limits,
                                         n_alternatives, t0, start_pose, scale_probe)
    elif not (1 / MAX_SCALE_MISMATCH <= s / s_auto <= MAX_SCALE_MISMATCH):
        # at scale s the character spans c_size / s drawing units, the drawing d_size = c_size / s_auto
        factor, larger = max(s / s_auto, s_auto / s), s < s_auto
        raise Gesture3DScaleError(
            f"Scale {s:g} makes the character {f'{factor:.0f} times' if np.isfinite(factor) else 'immeasurably'} "
            f"{'larger' if larger else 'smaller'} than the drawing "
            f"{drawing.source}: check the scale (world units per drawing unit; about {s_auto:.3g} fits) or use 'auto'.",
            factor, larger)
    t1 = time.perf_counter()

    def finish(deltas, root_t, joints_2d, energy, timings, status="ok", match=None):
        if anchor == "ground":
            offset, root_t = place_on_ground(skeleton, graph, deltas, root_t)
        else:
            offset = np.zeros(2)
        heads, tails = forward_kinematics(skeleton, deltas, root_t)
        res = PoseResult(method, s, offset, deltas, root_t, np.asarray(joints_2d, float),
                         heads, tails, timings=timings, energy=energy, status=status)
        if match is not None:
            res.coverage = float(match.coverage)
            res.samples = [np.asarray(q, float) for q in match.samples]
            res.matched_segments = {graph.names[j]: list(segs) for j, segs in match.bone_segments.items() if segs}
        return res

    if method == "bind":
        deltas, root_t, joints_2d = solve_bind_baseline(skeleton, graph, drawing, s)
        t2 = time.perf_counter()
        timings = {"total": t2 - t0, "prepare": t1 - t0, "match_2d": t2 - t1, "depth_3d": 0.0}
        return finish(deltas, root_t, joints_2d, {"baseline": "bind"}, timings)

    from .depth import solve_depth
    from .matching import match_joints
    fit = method == "gesture3d_fit"
    ahead = None
    if fit and len(skeleton.triangles):
        from .fitting import FitAhead, bind_starts
        fit_bind = bind_starts(skeleton, graph, drawing, s, yaws_deg=FIT_BIND_YAWS_DEG)
        fit_restarts = [bind_starts(skeleton, graph, drawing, s, yaws_deg=FIT_RESTART_YAWS_DEG,
                                    centre="skin", top_when_shorter=FIT_RESTART_TOP_WHEN_SHORTER)
                        ] if FIT_SKIN_CENTRED_RESTART else []
        # the fit's work that needs no matcher (the bind poses' limb search, the restart)
        # starts now on the other core (fitting.workers), the same results as after it
        ahead = FitAhead(skeleton, graph, drawing, s, fit_restarts,
                         search_first=fit_bind[max(0, len(fit_bind) - FIT_BIND_SEARCHED_AHEAD):])
        t1 = time.perf_counter()     # (its set-up counts as preparation)
    with ahead if ahead is not None else contextlib.nullcontext():
        n_lift = max(n_alternatives, FIT_ALTERNATIVES if fit else 0, 0)
        match = match_joints(graph, drawing, s, max_alternatives=n_lift)
        t2 = time.perf_counter()

        def lift(joints_2d):
            return solve_depth(skeleton, graph, joints_2d, s, bone_segments=match.bone_segments,
                               samples=match.samples, limits=limits)

        depth = lift(match.joints_2d)
        alt_depths = [lift(a) for a in match.alternatives[:n_lift]]
        t3 = time.perf_counter()
        energy = {"match": float(match.energy), "coverage": float(match.coverage),
                  "feasible_2d": bool(match.feasible)}
        energy.update({f"match_{k}": float(v) for k, v in match.energy_terms.items()
                       if isinstance(v, (int, float, np.floating, bool))})
        energy.update({f"depth_{k}": float(v) for k, v in depth.energy.items()
                       if isinstance(v, (int, float, np.floating))})
        timings = {"total": t3 - t0, "prepare": t1 - t0, "match_2d": t2 - t1, "depth_3d": t3 - t2}
        deltas, root_t, joints_2d = depth.deltas, depth.root_translation, match.joints_2d
        undrawn_bones = []
        if fit and not len(skeleton.triangles):
            energy["fit_skipped"] = "no mesh triangles"  # e.g. a point-cloud skin: nothing to fit
        elif fit:
            from .depth.limits import project_pose
            from .fitting import fit_pose_to_drawing
            starts = [(depth.deltas, depth.root_translation)]
            starts += [(d.deltas, d.root_translation) for d in alt_depths[:FIT_ALTERNATIVES]]
            starts += fit_bind
            if start_pose is not None:
                from .fitting import pose_start
                starts.append(pose_start(skeleton, graph, drawing, s, start_pose))
            fitted = fit_pose_to_drawing(skeleton, graph, drawing, s, starts,
                                         restarts=fit_restarts, ahead=ahead)
            # the rig's locks and limits; and rotations to the last digit (each of the fit's
            # steps makes its deltas rotations again, fit._Problem.apply: before it did, a
            # hand's delta had drifted to |D Dᵀ − I| 2e-3 on the demo drawing, a bone 0.2%
            # longer, which keyed rotations cannot follow)
            deltas = project_pose(skeleton, orthonormalize(fitted.deltas), limits)
            root_t = fitted.root_translation
            joints_2d = project_to_drawing(joint_positions(skeleton, graph, deltas, root_t), s, (0.0, 0.0))
            energy["fit"] = float(fitted.energy)
            energy["fit_start"] = float(getattr(fitted, "best_start", -1))
            energy["fit_group"] = float(fitted.group)
            energy["fit_undrawn_parts"] = float(len(fitted.undrawn))
            undrawn_bones = [skeleton.bone_names[b] for b in fitted.undrawn]
            t4 = time.perf_counter()
            timings["fit_mesh"] = t4 - t3
            timings["total"] = t4 - t0
        result = finish(deltas, root_t, joints_2d, energy, timings, depth.status, match)
        result.undrawn_bones = undrawn_bones
        for alt_2d, d in list(zip(match.alternatives, alt_depths))[: max(n_alternatives, 0)]:
            result.alternatives.append(finish(d.deltas, d.root_translation, alt_2d, dict(energy),
                                              dict(timings), d.status, match))
        return result


def _solve_at_found_scale(skeleton, drawing, s_box, graph, anchor, limits, n_alternatives, t0,
                          start_pose=None, scale_probe=None):
    """:func:`solve_pose` with the default method at ``scale='auto'``: quick fits try the
    box estimate ``s_box`` (``fitting.scale.probe_scale``: it is a few percent off for most
    poses and far off for some views, and the fit is lost beyond a few percent); the pose
    fitted there tries the scale again about its own (``refine_scale``), and where that
    moves it by more than ``AUTO_SCALE_REFINE_MIN`` the drawing is solved once more at the
    refined scale, and that solve is the result: 14 of the benchmark's 31 clean drawings
    pass (the probe alone 11). Keeping the lower fit energy of the two solves passed as many,
    with other drawings lost (a fit at a wrong scale can reach a lower energy by
    foreshortening its limbs; docs/FIT_NOTES.md). ``timings['total']`` covers the probe, the
    refine and both solves; the other stages' times are the returned solve's.
    ``energy['scale_refined_factor']`` is the refine's proposal, used only where it moved
    the scale by more than ``AUTO_SCALE_REFINE_MIN`` (the scale used is ``result.scale``).
    The refits start from the returned pose (the rig's limits applied) and its root.
    ``scale_probe``: the drawing's :func:`sequence_probe` made already (its box estimate
    ``s_box``), whose scale and seconds are used instead of probing again."""
    from .fitting.scale import probe_scale, refine_scale
    if scale_probe is not None and float(scale_probe[0]) == float(s_box):
        s_probe, probe_seconds = float(scale_probe[1]), float(scale_probe[2])
        t0 -= probe_seconds                  # the total counts the probe made before
    else:
        t_probe = time.perf_counter()
        s_probe, _ = probe_scale(skeleton, graph, drawing, s_box)
        probe_seconds = time.perf_counter() - t_probe
    best = solve_pose(skeleton, drawing, s_probe, "gesture3d_fit", graph, anchor, limits, n_alternatives,
                      start_pose)
    s_refined = s_probe
    t_refine = t_refined = time.perf_counter()
    if AUTO_SCALE_REFINE and "fit" in best.energy:
        root_t = np.asarray(best.root_translation, float) - np.array([best.offset[0], 0.0, best.offset[1]])
        s_refined, _ = refine_scale(skeleton, graph, drawing, s_probe, best.deltas, root_t)
        t_refined = time.perf_counter()
        if abs(np.log(s_refined / s_probe)) > AUTO_SCALE_REFINE_MIN:
            best = solve_pose(skeleton, drawing, s_refined, "gesture3d_fit", graph, anchor, limits,
                              n_alternatives, start_pose)
    for r in [best, *best.alternatives]:
        r.energy["scale_box"] = float(s_box)
        r.energy["scale_probe_factor"] = float(s_probe / s_box)
        r.energy["scale_refined_factor"] = float(s_refined / s_box)
        r.timings["scale_probe"] = probe_seconds
        r.timings["scale_refine"] = t_refined - t_refine
        r.timings["total"] = time.perf_counter() - t0
    return best
