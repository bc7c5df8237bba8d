"""Analysis by synthesis: refine a 3D pose so the posed mesh's projected occluding
contours match the drawing.

Energy (distances in units of the drawing diagonal ``H``, Geman–McClure kernel
``ρ(x) = x²/(1 + x²)`` at scale σ):

* drawing → model: every drawing sample to its nearest normal-compatible *visible* model
  contour sample (anisotropic distance: the full component along the model normal, a
  fraction ``tangent_weight`` along the tangent), mean over drawing samples;
* model → drawing: every visible model contour sample to its nearest normal-compatible
  drawing sample (normal of the drawing), mean over model samples weighted by the 2D
  length each stands for;
* a prior toward the initial pose: ``Σ_k λ_k |log(Q_k)|²`` with ``Q_k`` the change of bone
  k's rotation relative to its parent (root: absolute), plus a small one on the root
  translation.

Parameters: one world-frame rotation vector per posing bone (a left perturbation that
turns the bone's whole subtree about its head), plus the root translation in x and z
(depth y is not observable in an orthographic view). Bone lengths are exact by
construction. Optimisation: Levenberg–Marquardt on the IRLS-reweighted quadratic model,
with correspondences recomputed at every evaluated pose and σ annealed from coarse to
fine.
"""
from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from ..drawing import resample_drawing
from ..kinematics import joint_positions, propagate_deltas
from ..rotations import axis_angle_to_matrix, orthonormalize, perpendicular
from .mesh import (SkinModel, build_skin_model, contour_edges, contour_samples, facing,
                   occluding_triangles, project, skin, slot_transforms)
from .hinges import (folded_hinges, hinge_flips, hinge_pairs, hinge_violation, straightened_stubs,
                     stub_slots)
from .penetration import limb_penetration, posed_heads, torso_cylinders
from .undrawn import restore_undrawn_limbs
from .visibility import OcclusionMap
from .workers import ForkedCalls, default_workers


@dataclass
class FitOptions:
    """Tuning of :func:`fit_pose_to_drawing` (lengths are fractions of the drawing
    diagonal H unless noted)."""

    sample_step: float = 0.01           # drawing / model contour sample spacing
    max_drawing_samples: int = 1000
    max_model_samples: int = 2000
    sigma_start: float = 0.1            # Geman–McClure scale, annealed ...
    sigma_end: float = 0.015            # ... down to this
    sigma_decay: float = 0.9            # per iteration
    sigma_eval: float = 0.02            # scale of the energy that ranks the starts
    tangent_weight: float = 0.3
    w_drawing_to_model: float = 1.0
    w_model_to_drawing: float = 1.0
    normal_cos: float = 0.5             # |cos| of compatible normals
    prior_rotation: float = 2e-3        # λ per posing bone (per rad²)
    prior_root_rotation: float = 5e-4
    prior_translation: float = 1e-2     # per (H)² of root x/z motion
    prior_depth: float = 0.0            # per unit² change of a bone direction's depth (y) component
    iterations: int = 40                # LM iterations per start (full run)
    coarse_iterations: int = 15         # every start runs this many first ...
    keep_starts: int = 3                # ... and the best few continue
    max_step_rad: float = 0.5           # trust bound on one update's rotation per bone
    visibility: bool = True
    coarse_visibility: bool = False     # visibility in the coarse iterations too
    vis_pixels: int = 100               # z-buffer pixels across H
    vis_tol: float = 0.01               # depth tolerance, fraction of the character height
    min_rel_improvement: float = 1e-4
    search: str = "both"                # limb search before LM: 'replace' the start, 'add' it, 'none',
                                        # 'both' (the energy-checked and the plain search, 2 starts each)
    search_dirs: tuple = (48, 14)       # directions tried for a limb's first and second bone
    search_turn_cost: float = 0.5       # search score per radian a limb bone turns
    search_depth_cost: float = 0.0      # search score per unit change of a bone's depth slope
    search_rolls_deg: tuple = (-30, 0, 30)   # in-plane turns of the whole figure tried
    search_max_edges: int = 100000      # edges scored per part (a fixed random subset above; subsets hurt: PCK 0.49 -> 0.34)
    search_visibility: bool = True      # limb contour hidden by the rest of the body is not scored
    search_verify: int = 4              # the search's best proposals per step checked with the data energy (0: none)
    search_sigma: float = 0.03          # Geman–McClure scale of that check
    search_coverage: float = 1.0        # the search's coverage radius, × its tau (5% of H)
    search_beam: int = 8                # first-bone directions searched further (0: all, jointly)
    hop_rounds: int = 2                 # limb search + fit again from the best fit, kept when lower
    hop_swaps: bool = True              # ... after trying left/right limb swaps
    hop_exchanges: int = 10             # ... and left/right limbs that cross over each other
                                        # (search.limb_crossing) aimed at each other's joints
                                        # (search.exchanged_limbs), refitted this many LM
                                        # iterations before the energy decides (0: off)
    hop_depth_flips: bool = True        # ... and each limb mirrored through the picture plane
    hop_grafts: bool = True             # ... and limbs taken over from the other fits and starts
    graft_min_turn_deg: float = 15.0    # a donor limb is tried only when a bone of it differs this much
    hinge_weight: float = 0.02          # energy per radian a knee/elbow folds against the rest pre-bend
                                        # (hinges.py); in the energy that ranks and checks, not in LM steps
    penetration_weight: float = 0.0     # energy per unit² of limb points' depth in the torso beyond
                                        # penetration_dead (shares of the cylinder radius,
                                        # penetration.py); in the energy that ranks and checks (0: off).
                                        # The clean truths go at most 0.15 deep, 5 of 13 failed fits
                                        # 0.23-0.84; but charged, the fits end elsewhere, no better:
                                        # 0.1: clean 0.915 18.8/9.7 0.871 18 -> 0.907 20.1/10.9 0.860 16
                                        # of 31, 0.3: 0.899 20.7/11.1 0.848 15 (session 20): off
    penetration_dead: float = 0.1
    hop_hinge_flips: bool = True        # basin hop: each backward-folded hinge offered its depth flips
    hop_limb_bone_flips: bool = True    # ... and every limb's first joint (elbow, knee) too, folded
                                        # or not: each bone's depth sign on its own
    hop_pair_search: int = 4            # basin hop: left/right limbs searched together, this many
                                        # proposals each (0: off; search.search_limb_pairs)
    stroke_targets: int = 0             # basin hop: each limb's end put on the largest groups of
                                        # drawing samples the pose leaves unexplained, this many
                                        # groups (0: off; targets.py, _stroke_target_move) ...
    target_cost: float = 0.5            # ... a sample is unexplained above this Geman–McClure cost
                                        # (drawing → model, at sigma_eval)
    target_min_samples: int = 5         # ... a group has at least this many samples
    target_refits: int = 2              # ... the best poses per (group, limb) by the energy ...
    target_iterations: int = 10         # ... refitted this many LM iterations before the check.
                                        # 2 groups: PCK@0.05 up on every set (benchmark clean 0.881
                                        # -> 0.907, perturbed 0.798 -> 0.820, held out 0.888 ->
                                        # 0.909 and 0.788 -> 0.803), successes 34 -> 37 of 93 but
                                        # 22 -> 21 of 54 held out, the fit slower (clean median
                                        # 6.92 -> 7.35 s, p90 9.2 -> 11.4 s): off
                                        # (scripts/dev_fitting_eval.py, session 17)
    mirror_copies: int = 2              # after the hops: each limb given its left/right partner's
                                        # bends mirrored (search.mirrored_limb_copies), the best
                                        # this many by the energy refitted target_iterations LM
                                        # iterations; the lowest, when lower, refitted in full and
                                        # kept when lower (0: off; _mirror_copy_fit) ...
    cross_grafts: bool = True           # ... and after the restarts' choice, each limb of the
                                        # winning fit taken over from the other lists' fits when
                                        # the energy is lower, then a full refit, kept when lower
                                        # (_cross_grafted). Both moves only ever lower the energy;
                                        # together (dev eval, session 18, before the Fox's
                                        # mid-plane fix) successes 33 -> 37 of 93 on the
                                        # benchmark, 22 -> 22 of 54 held out, PCK@0.05 up on all
                                        # four sets (held out clean 0.880 -> 0.894, perturbed
                                        # 0.788 -> 0.816); the solve ~11% slower (same-hour A/B
                                        # on the clean drawings)
    stub_tolerance: float = 0.01        # last step: a limb's stub bones (KayKit wrists and hands,
                                        # hinges.stub_slots) go back to their rest bend when the
                                        # energy rises less than this, as they are or else with
                                        # the limb refitted around them (negative: off)
    stub_max_ratio: float = 0.5         # a stub is shorter than this × its limb's first bone
    undrawn_support: float = 0.2        # after the restarts: a limb (or the limb below its first
                                        # bone) that explains fewer drawing samples than this ×
                                        # its visible outline once put back goes back to its
                                        # bind bend (undrawn.py; negative: off) ...
    undrawn_drawing_rise: float = 0.01  # ... when the drawing -> model energy rises less than this
    undrawn_energy_rise: float = 0.08   # ... and the whole energy less than this
    restart_energy: float = 0.0         # fit_pose_to_drawing's restarts run only when the fit
                                        # from the first list of starts ends at or above this
                                        # energy (0: always, on the other core at once). 0.1
                                        # skips half of them (one core: mean solve -21%) but
                                        # costs accuracy on the held-out drawings, and the
                                        # restarts then wait for the first list (slower on 2
                                        # cores; fit_pose_to_drawing's docstring)
    coverage_moves: int = 4             # after the hops (0: off): the limb search's proposals
                                        # at a tight coverage radius (coverage_move_radius ×
                                        # tau; an unexplained drawing sample costs its length
                                        # in radii) for every limb, this many of least energy
                                        # refitted (target_iterations), the best refitted in
                                        # full and kept when lower: KayKit arms whose hand is
                                        # drawn in front of the body, which the search's own
                                        # radius lets hide behind it. Dev eval (session 19):
                                        # clean successes 18 -> 18 of 31, angle mean 20.4 ->
                                        # 18.8, held out 12 -> 13 of 18
    coverage_move_radius: float = 0.33
    flip_moves: int = 0                 # last move: each limb's and each hinge's depth flips, this
                                        # many of least energy refitted (0: off; _flip_move_fit).
                                        # 4: clean successes 18 -> 18 of 31 (cesiumman f004
                                        # gained, knight_hit lost at a lower energy, 0.068 ->
                                        # 0.053); with last_move_rounds=3, 19 -> 17 of the
                                        # first 29 (session 20): off
    last_move_rounds: int = 3           # the last moves (coverage, mirror copies, flips, turns) again
                                        # from the pose they reached while a round lowers the
                                        # energy, at most this many rounds. Dev eval (session
                                        # 20), 1 -> 3: clean 0.915 18.8/9.7 0.871 18 -> 0.922
                                        # 17.9/9.1 0.876 20 of 31 (knight_death, knight_throw
                                        # gained; energy lower in 9, higher in 1), held out
                                        # clean 0.882 19.5/7.1 0.848 13 -> 0.901 19.6/6.7 0.858
                                        # 12 of 18 (barbarian_death_b lost at a lower energy,
                                        # 0.083 -> 0.063, PCK 0.90 -> 1.00, 18.1 -> 23.4 deg)
    coverage_move_beam: int = 8         # the move's search beam (0: both bones jointly)
    turn_moves: int = 1                 # last move: the whole figure turned about its torso's long
                                        # axis, the vertical and the picture's horizontal by
                                        # turn_move_deg, this many of least energy refitted
                                        # (0: off; _turn_move_fit). Dev eval (session 21), 0 ->
                                        # 3: clean 0.922 18.3/9.2 0.871 19 -> 0.928 17.7/9.0
                                        # 0.879 20 of 31 (mage_spawn_air 0.304 -> 0.075 gained),
                                        # held out clean 0.893 20.1/6.8 0.838 12 -> 0.901
                                        # 20.2/6.7 0.848 12 of 18, the solve ~16% slower (same-
                                        # hour A/B, the benchmark's clean 31: median 8.47 ->
                                        # 9.73 s); 1: 0.929 17.8/9.0 0.873 20 of 31 (the same
                                        # successes; both benchmarks re-run, session 22: the
                                        # same successes as 3); same-hour benchmark A/B on the
                                        # clean 31, 0 / 3 / 1: solve median 6.25 / 7.45 /
                                        # 6.28 s, per-drawing ratio to 0 1.06 and 0.94
    turn_move_deg: tuple = (-50.0, -25.0, 25.0, 50.0)
    turn_move_chains: bool = False      # ... and each limb chain without a left/right partner
                                        # (head, neck, tail) turned about its first bone's own
                                        # axis and two across it: energies lower in 11 of 31
                                        # clean drawings (higher in 1), cesiumman f004 gained,
                                        # mage_spawn_air lost (21.4 deg at 0.052 against 16.7
                                        # at 0.075), 20 of 31 and 12 of 18 as without, the fit
                                        # ~19% slower (dev-eval A/B): off
    hop_search_coverage: float | None = None   # the hops' limb and pair searches' coverage
                                        # radius (None: search_coverage)
    restart_search_coverage: float | None = None   # search_coverage of the restarts' fits
                                        # (None: the same): funnels whose searches count
                                        # coverage differently reach different basins


@dataclass
class FitResult:
    """deltas (B, 3, 3), root_translation (3,) (offset-0 drawing frame), joints_3d (J, 3),
    energy (data energy at ``sigma_eval`` plus the hinge term of the returned pose, after the
    stub and undrawn-limb steps; ``per_start`` holds each run's before them), per_start
    (list of dicts: start index, initial and final energy, iterations, whether it returned
    to its start, whether it is a basin hop), timings (seconds), best_start; of the winning
    list of starts when :func:`fit_pose_to_drawing` had restarts: group (its index, 0 for
    the initial poses) and group_energies (the final energy of every list that ran: the
    restarts run only when the first list's ends at or above ``restart_energy``); undrawn: the bone
    indices where a part that explains no strokes went back to its bind bend
    (:mod:`.undrawn`)."""

    deltas: np.ndarray
    root_translation: np.ndarray
    joints_3d: np.ndarray
    energy: float
    per_start: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    best_start: int = 0
    group: int = 0
    group_energies: list = field(default_factory=list)
    undrawn: list = field(default_factory=list)


_MODEL_CACHE: dict = {}


def skin_model_for(skeleton) -> SkinModel:
    """The (cached) :class:`SkinModel` of ``skeleton``."""
    key = id(skeleton)
    hit = _MODEL_CACHE.get(key)
    if hit is not None and hit[0] is skeleton and hit[1] is skeleton.vertices and \
            np.array_equal(hit[2], skeleton.posing):
        return hit[3]
    model = build_skin_model(skeleton)
    if len(_MODEL_CACHE) > 8:
        _MODEL_CACHE.clear()
    _MODEL_CACHE[key] = (skeleton, skeleton.vertices, skeleton.posing.copy(), model)
    return model


def drawing_samples(drawing, step: float, max_samples: int):
    """``(points (N, 2), normals (N, 2))`` of the drawing resampled at ``step``."""
    total = drawing.total_length()
    if total / step > max_samples:
        step = total / max_samples
    rs = resample_drawing(drawing, step)
    pts, nrm = [], []
    for s, c in zip(rs.strokes, rs.closed):
        if len(s) < 2:
            continue
        if c and len(s) >= 3:
            d = np.roll(s, -1, axis=0) - np.roll(s, 1, axis=0)
        else:
            d = np.gradient(s, axis=0)
        ln = np.linalg.norm(d, axis=1, keepdims=True)
        d = d / np.maximum(ln, 1e-12)
        pts.append(s)
        nrm.append(np.column_stack([-d[:, 1], d[:, 0]]))
    return np.concatenate(pts), np.concatenate(nrm)


def nearest_compatible(tree, x, x_normals, y_normals, cos_min, k=6):
    """``(N,) int``: for each point of ``x (N, 2)``, the nearest of the tree's points whose
    normal is compatible (``|cos| >= cos_min``) among its ``k`` nearest, else the nearest.

    tree : cKDTree over the points ``y``; x_normals (N, 2), y_normals (M, 2) unit.
    Most points' nearest neighbour is compatible: only the others are queried for ``k``
    (the same picks as one ``k``-query up to the order of equidistant points)."""
    k = min(k, tree.n)
    _, near = tree.query(x, k=1)
    near = np.asarray(near, dtype=np.int64).reshape(len(x))
    bad = np.flatnonzero(np.abs((x_normals * y_normals[near]).sum(axis=1)) < cos_min)
    if len(bad) and k > 1:
        _, ii = tree.query(x[bad], k=k)
        ii = ii.reshape(len(bad), k)
        ok = np.abs((x_normals[bad, None, :] * y_normals[ii]).sum(axis=2)) >= cos_min
        pick = np.where(ok.any(axis=1), np.argmax(ok, axis=1), 0)
        near[bad] = ii[np.arange(len(bad)), pick]
    return near


class _Problem:
    """One drawing against one skinned skeleton."""

    def __init__(self, skeleton, model: SkinModel, drawing, scale: float, opts: FitOptions):
        self.sk, self.m, self.s, self.o = skeleton, model, float(scale), opts
        self.H = drawing.diagonal()
        self.step = opts.sample_step * self.H
        self.q, self.qn = drawing_samples(drawing, self.step, opts.max_drawing_samples)
        self.qtree = cKDTree(self.q)
        P = model.n_slots
        self.P = P
        self.n_params = 3 * P + 2
        self.hinges = hinge_pairs(model, skeleton)
        self.cylinders = (torso_cylinders(model, skeleton) if opts.penetration_weight > 0
                          else None)
        # a fit evaluates the same pose again and again: an LM step's accepted trial pose
        # at once with the Jacobian, the searches' and hops' energy checks the current
        # pose and the starts (a quarter of a fit's evaluations). Both memos give the very
        # values a new evaluation would (evaluate is a function of its arguments)
        self._recent_evaluations = OrderedDict()   # (pose key, visibility) -> ev, the last few
        self._checked_energies = {}                # (pose key, sigma) -> checked energy

    #: evaluations :meth:`evaluate` keeps (with their Jacobians, ~2 MB each)
    RECENT_EVALUATIONS = 4
    #: checked energies :meth:`energy_at` keeps (a fit makes ~1000)
    CHECKED_ENERGIES = 20000

    @staticmethod
    def pose_key(deltas, t) -> bytes:
        """The exact bytes of a pose ``(deltas (B, 3, 3), t (3,))``, a memo key."""
        return (np.ascontiguousarray(deltas, dtype=float).tobytes()
                + np.ascontiguousarray(t, dtype=float).tobytes())

    def hinge_energy(self, deltas) -> float:
        """``hinge_weight`` × the backward fold of knees and elbows (radians, hinges.py)."""
        if self.o.hinge_weight <= 0:
            return 0.0
        return self.o.hinge_weight * hinge_violation(deltas, self.hinges)

    def penetration_energy(self, deltas, t) -> float:
        """``penetration_weight`` × the squared depth of limb points in the torso beyond
        ``penetration_dead`` (penetration.py; 0 when off)."""
        if self.cylinders is None:
            return 0.0
        depth = limb_penetration(self.cylinders, posed_heads(self.m, self.sk, deltas, t))
        excess = np.maximum(0.0, depth - self.o.penetration_dead)
        return self.o.penetration_weight * float(np.sum(excess ** 2))

    # -- pose state --------------------------------------------------------------
    def evaluate(self, deltas, t, need_jac=False, occlusion=None, visibility=None):
        """Everything at one pose: correspondences, distances, and (optionally) the
        Jacobian pieces. ``occlusion``: an :class:`OcclusionMap` to reuse (trial steps
        reuse the last accepted pose's); None computes one when visibility is on.
        Without ``occlusion`` the last few results are kept: a pose evaluated again
        returns the kept (shared, read-only) dict, its Jacobian added when asked."""
        use_vis = self.o.visibility if visibility is None else visibility
        key = None
        if occlusion is None:
            key = (self.pose_key(deltas, t), bool(use_vis))
            recent = self._recent_evaluations
            if key in recent:
                recent.move_to_end(key)
                ev = recent[key]
                if ev is not None and need_jac and "Ju" not in ev:
                    ev["Ju"], ev["Jv"] = self._sample_jacobian(ev)
                return ev
        ev = self._evaluate(deltas, t, need_jac, occlusion, use_vis)
        if key is not None:
            recent[key] = ev
            while len(recent) > self.RECENT_EVALUATIONS:
                recent.popitem(last=False)
        return ev

    def _evaluate(self, deltas, t, need_jac, occlusion, use_vis):
        m, s, o = self.m, self.s, self.o
        R, T, heads = slot_transforms(m, self.sk, deltas, t)
        posed = skin(m, R, T)
        faces = facing(m, posed)
        edges = contour_edges(m, posed, faces)
        pts, nrm, va, vb, tt, wgt = contour_samples(m, posed, s, self.step, edges,
                                                    o.max_model_samples)
        if len(pts) == 0:
            return None
        occ = None
        if use_vis:
            occ = occlusion
            if occ is None:
                # back faces of closed parts are not drawn (culling every back face changed
                # 3 of 27563 contour samples' visibility on benchmark poses, ~40% less time)
                occ = OcclusionMap(project(posed, s), posed[:, 1],
                                   occluding_triangles(m, faces[0]), self.H / o.vis_pixels)
            dep = (1 - tt) * posed[va, 1] + tt * posed[vb, 1]
            vis = occ.visible(pts, dep, o.vis_tol * m.height)
            if vis.sum() >= 10:
                pts, nrm, va, vb, tt, wgt = pts[vis], nrm[vis], va[vis], vb[vis], tt[vis], wgt[vis]
        ev = {"pts": pts, "nrm": nrm, "va": va, "vb": vb, "t": tt, "w": wgt,
              "R": R, "T": T, "heads": heads, "occ": occ}
        H, cosmin, beta = self.H, o.normal_cos, o.tangent_weight
        # drawing -> model
        j_dm = nearest_compatible(cKDTree(pts), self.q, self.qn, nrm, cosmin)
        diff = (pts[j_dm] - self.q) / H                       # model − drawing
        n = nrm[j_dm]
        rn = (diff * n).sum(axis=1)
        rt = beta * (diff[:, 0] * -n[:, 1] + diff[:, 1] * n[:, 0])
        ev["dm"] = (j_dm, n, rn, rt)
        # model -> drawing
        i_md = nearest_compatible(self.qtree, pts, nrm, self.qn, cosmin)
        diff2 = (pts - self.q[i_md]) / H
        n2 = self.qn[i_md]
        rn2 = (diff2 * n2).sum(axis=1)
        rt2 = beta * (diff2[:, 0] * -n2[:, 1] + diff2[:, 1] * n2[:, 0])
        ev["md"] = (n2, rn2, rt2)
        if need_jac:
            ev["Ju"], ev["Jv"] = self._sample_jacobian(ev)
        return ev

    def _sample_jacobian(self, ev):
        """d(u, v)/d params of every model sample, each (M, 3P + 2), in H units."""
        m, s, P = self.m, self.s, self.P
        va, vb, tt = ev["va"], ev["vb"], ev["t"]
        uv, inv = np.unique(np.concatenate([va, vb]), return_inverse=True)
        X = m.vertices[uv]
        W = m.weights[uv, :P]                                          # (n, P)
        Pvb = np.tensordot(X, ev["R"][:P], axes=([1], [2])) + ev["T"][None, :P]   # (n, P, 3)
        C = W[:, :, None] * Pvb
        S = np.tensordot(C, m.subtree, axes=([1], [1])).transpose(0, 2, 1)  # (n, P, 3)
        Wsub = W @ m.subtree.T                                         # (n, P)
        A = S - Wsub[:, :, None] * ev["heads"][None]                   # (n, P, 3)
        M = len(va)
        a = (1 - tt)[:, None, None] * A[inv[:M]] + tt[:, None, None] * A[inv[M:]]
        # u = x/s: d/dδ_k = a_k × e_x / s ; v = −z/s: a_k × (−e_z) / s
        Ju = np.zeros((M, 3 * P + 2))
        Jv = np.zeros((M, 3 * P + 2))
        # a × e_x = (0, a_z, −a_y); a × (−e_z) = (−a_y, a_x, 0)
        Ju[:, 0:3 * P:3] = 0.0
        Ju[:, 1:3 * P:3] = a[:, :, 2]
        Ju[:, 2:3 * P:3] = -a[:, :, 1]
        Jv[:, 0:3 * P:3] = -a[:, :, 1]
        Jv[:, 1:3 * P:3] = a[:, :, 0]
        k = 1.0 / (s * self.H)
        Ju *= k
        Jv *= k
        Ju[:, 3 * P] = 1.0            # translation params are in units of s·H
        Jv[:, 3 * P + 1] = -1.0
        return Ju, Jv

    # -- energy --------------------------------------------------------------------
    @staticmethod
    def drawing_costs(ev, sigma):
        """``(N,) float``: each drawing sample's Geman–McClure cost in [0, 1) at ``sigma``
        (its distance to the nearest compatible visible model sample)."""
        _, _, rn, rt = ev["dm"]
        x2 = (rn ** 2 + rt ** 2) / sigma ** 2
        return x2 / (1 + x2)

    @staticmethod
    def drawing_term(ev, sigma):
        """The drawing → model term of :meth:`data_energy`, unweighted: the mean
        Geman–McClure cost over the drawing samples."""
        return np.mean(_Problem.drawing_costs(ev, sigma))

    def data_energy(self, ev, sigma):
        o = self.o
        e_dm = self.drawing_term(ev, sigma)
        _, rn2, rt2 = ev["md"]
        x2b = (rn2 ** 2 + rt2 ** 2) / sigma ** 2
        w = ev["w"] / ev["w"].sum()
        e_md = np.sum(w * x2b / (1 + x2b))
        return o.w_drawing_to_model * e_dm + o.w_model_to_drawing * e_md

    def checked_energy(self, deltas, t, sigma=None):
        """``(ev, energy)`` at a pose, with visibility: the data energy at ``sigma``
        (None: ``sigma_eval``) plus the hinge term — the energy that ranks the starts and
        checks discrete moves; ``(None, inf)`` when no contour sample is visible."""
        ev = self.evaluate(deltas, t, visibility=self.o.visibility)
        if ev is None:
            return None, float("inf")
        sigma = self.o.sigma_eval if sigma is None else sigma
        return ev, (float(self.data_energy(ev, sigma)) + self.hinge_energy(deltas)
                    + self.penetration_energy(deltas, t))

    def energy_at(self, deltas, t, sigma=None) -> float:
        """The energy of :meth:`checked_energy`, kept per pose and σ (the same value)."""
        sigma = self.o.sigma_eval if sigma is None else float(sigma)
        key = (self.pose_key(deltas, t), sigma)
        e = self._checked_energies.get(key)
        if e is None:
            e = self.checked_energy(deltas, t, sigma)[1]
            if len(self._checked_energies) < self.CHECKED_ENERGIES:
                self._checked_energies[key] = e
        return e

    def prior_residuals(self, deltas, t, init):
        """(θ (P, 3) relative rotation vectors vs the initial pose, λ (P,), dt (2,) in H)."""
        d0, t0, loc0 = init
        pb, ps = self.m.posing_bones, self.m.parent_slot
        # Q_k = Δ_k · L0_kᵀ · Δ_parentᵀ (a root's L0 is its initial delta, its parent I)
        parent = np.where((ps >= 0)[:, None, None], deltas[pb[np.maximum(ps, 0)]], np.eye(3))
        Q = deltas[pb] @ loc0.transpose(0, 2, 1) @ parent.transpose(0, 2, 1)
        theta = Rotation.from_matrix(Q).as_rotvec()
        lam = np.full(self.P, self.o.prior_rotation)
        lam[ps < 0] = self.o.prior_root_rotation
        dt = (np.asarray(t)[[0, 2]] - np.asarray(t0)[[0, 2]]) / (self.s * self.H)
        return theta, lam, dt

    def depth_residuals(self, deltas, init, need_jac=False):
        """Depth prior: ``r_k = dir_y − dir0_y`` of each posing bone's unit tail direction
        (the silhouette hardly tells a limb's depth sign; this keeps the start's depth
        slopes unless the contours ask otherwise). With ``need_jac``, also ``(P, n)``."""
        sk, pb = self.sk, self.m.posing_bones
        rest = sk.rest_tails[pb] - sk.rest_heads[pb]
        rest = rest / np.maximum(np.linalg.norm(rest, axis=1, keepdims=True), 1e-12)
        d = (deltas[pb] * rest[:, None, :]).sum(axis=2)
        d0 = (init[0][pb] * rest[:, None, :]).sum(axis=2)
        r = d[:, 1] - d0[:, 1]
        if not need_jac:
            return r, None
        J = np.zeros((self.P, self.n_params))
        anc = self.m.subtree.T                      # anc[b, k] = 1: k is b or above b
        for c, comp in ((0, -d[:, 2]), (2, d[:, 0])):
            J[:, c:3 * self.P:3] = anc * comp[:, None]
        return r, J

    def prior_energy(self, deltas, t, init):
        theta, lam, dt = self.prior_residuals(deltas, t, init)
        e = float(np.sum(lam * np.sum(theta ** 2, axis=1)) + self.o.prior_translation * dt @ dt)
        if self.o.prior_depth > 0:
            r, _ = self.depth_residuals(deltas, init)
            e += self.o.prior_depth * float(r @ r)
        return e

    # -- updates ---------------------------------------------------------------------
    def apply(self, deltas, t, delta):
        """``(deltas (B, 3, 3), t (3,))`` moved by the LM step ``delta (3P + 2,)``: each
        posing bone turned by its rotation vector on top of its parent's new delta (the
        local rotations kept), the root translated. The posing bones' new deltas are made
        rotations again (nearest, polar): the composition takes a parent's transpose for its
        inverse, so without it the rounding error of one step is carried into the next one's
        children, and a fit's thousands of steps let it grow (3e-3 of ``|δᵀδ − I|``, bones
        0.1% stretched, on a benchmark drawing; after 500 random steps no rotation is left)."""
        pb, ps, P = self.m.posing_bones, self.m.parent_slot, self.P
        rv = delta[:3 * P].reshape(P, 3)
        E = axis_angle_to_matrix(rv)
        new = deltas.copy()
        for k in range(P):
            b = pb[k]
            if ps[k] < 0:
                new[b] = E[k] @ deltas[b]
            else:
                pbk = pb[ps[k]]
                new[b] = E[k] @ new[pbk] @ deltas[pbk].T @ deltas[b]
        new[pb] = orthonormalize(new[pb])
        new = propagate_deltas(self.sk, new)
        t2 = np.asarray(t, float).copy()
        t2[0] += delta[3 * P] * self.s * self.H
        t2[2] += delta[3 * P + 1] * self.s * self.H
        return new, t2

    def normal_equations(self, ev, sigma, deltas, t, init):
        """Gauss–Newton system ``(A, g)`` of the IRLS-reweighted energy at ``ev``.

        Every pair (model sample j, drawing sample i) contributes ``w · dᵀ M d`` with
        ``d`` the 2D difference and ``M = n nᵀ + β² t tᵀ``; the 2×2 coefficients are summed
        per model sample so the products run over the model samples only."""
        o = self.o
        Ju, Jv = ev["Ju"], ev["Jv"]
        Mn = len(ev["pts"])
        beta2 = o.tangent_weight ** 2
        c00 = np.zeros(Mn)
        c01 = np.zeros(Mn)
        c11 = np.zeros(Mn)
        bu = np.zeros(Mn)
        bv = np.zeros(Mn)

        def add(j, n, rn, rt, w):
            tx, ty = -n[:, 1], n[:, 0]
            m00 = n[:, 0] ** 2 + beta2 * tx ** 2
            m01 = n[:, 0] * n[:, 1] + beta2 * tx * ty
            m11 = n[:, 1] ** 2 + beta2 * ty ** 2
            # M d = n (n·d) + β² t (t·d) = n rn + β t rt
            mdu = n[:, 0] * rn + o.tangent_weight * tx * rt
            mdv = n[:, 1] * rn + o.tangent_weight * ty * rt
            c00[:] += np.bincount(j, w * m00, Mn)
            c01[:] += np.bincount(j, w * m01, Mn)
            c11[:] += np.bincount(j, w * m11, Mn)
            bu[:] += np.bincount(j, w * mdu, Mn)
            bv[:] += np.bincount(j, w * mdv, Mn)

        j_dm, n, rn, rt = ev["dm"]
        x2 = (rn ** 2 + rt ** 2) / sigma ** 2
        add(j_dm, n, rn, rt, o.w_drawing_to_model / len(rn) / (1 + x2) ** 2 / sigma ** 2)
        n2, rn2, rt2 = ev["md"]
        x2b = (rn2 ** 2 + rt2 ** 2) / sigma ** 2
        wm = ev["w"] / ev["w"].sum()
        add(np.arange(Mn), n2, rn2, rt2, o.w_model_to_drawing * wm / (1 + x2b) ** 2 / sigma ** 2)
        cross = Ju.T @ (c01[:, None] * Jv)
        A = Ju.T @ (c00[:, None] * Ju) + cross + cross.T + Jv.T @ (c11[:, None] * Jv)
        g = Ju.T @ bu + Jv.T @ bv
        theta, lam, dt = self.prior_residuals(deltas, t, init)
        P = self.P
        idx = np.arange(3 * P)
        A[idx, idx] += np.repeat(lam, 3)
        g[:3 * P] += np.repeat(lam, 3) * theta.reshape(-1)
        A[3 * P:, 3 * P:] += o.prior_translation * np.eye(2)
        g[3 * P:] += o.prior_translation * dt
        if o.prior_depth > 0:
            r, J = self.depth_residuals(deltas, init, need_jac=True)
            A += o.prior_depth * (J.T @ J)
            g += o.prior_depth * (J.T @ r)
        return A, g

    def total(self, ev, sigma, deltas, t, init):
        return self.data_energy(ev, sigma) + self.prior_energy(deltas, t, init)


def _init_state(problem: _Problem, deltas, t):
    d = propagate_deltas(problem.sk, np.asarray(deltas, float))
    pb, ps = problem.m.posing_bones, problem.m.parent_slot
    loc0 = np.empty((problem.P, 3, 3))
    for k in range(problem.P):
        loc0[k] = d[pb[k]] if ps[k] < 0 else d[pb[ps[k]]].T @ d[pb[k]]
    return d, np.asarray(t, float).copy(), loc0


class _Run:
    """LM state of one start.

    free_slots : None (every parameter moves), or the posing slots whose rotations alone
        the LM moves (every other rotation and the root translation are held)"""

    def __init__(self, problem: _Problem, deltas, t, free_slots=None):
        self.p = problem
        self.fixed = None
        if free_slots is not None:
            free = np.zeros(problem.n_params, dtype=bool)
            for k in free_slots:
                free[3 * k:3 * k + 3] = True
            self.fixed = np.flatnonzero(~free)
        self.init = _init_state(problem, deltas, t)
        self.d, self.t = self.init[0].copy(), self.init[1].copy()
        self.sigma = problem.o.sigma_start
        self.mu = 1e-3
        self.vis = False if problem.o.coarse_visibility is False else problem.o.visibility
        self.ev = problem.evaluate(self.d, self.t, need_jac=True, visibility=self.vis)
        self.iterations = 0
        self.reverted = False
        self.done = self.ev is None
        self.e0 = self.eval_energy()

    def set_visibility(self, on):
        if on != self.vis and not self.done:
            self.vis = on
            self.ev = self.p.evaluate(self.d, self.t, need_jac=True, visibility=on)

    def eval_energy(self):
        """Data energy at ``sigma_eval`` with visibility (the ranking of starts)."""
        if self.ev is None:
            return float("inf")
        return self.p.energy_at(self.d, self.t)

    def settle(self):
        """Return to the start when the fit ended above it (at ``sigma_eval``, with
        visibility): annealing from a coarse σ can leave a start that was already right."""
        if self.done and self.ev is None:
            return
        if self.e0 < self.eval_energy():
            self.d, self.t = self.init[0].copy(), self.init[1].copy()
            self.ev = self.p.evaluate(self.d, self.t, need_jac=True, visibility=self.vis)
            self.reverted = True

    def iterate(self, n):
        p, o = self.p, self.p.o
        for _ in range(n):
            if self.done:
                return
            self.iterations += 1
            e_cur = p.total(self.ev, self.sigma, self.d, self.t, self.init)
            A, g = p.normal_equations(self.ev, self.sigma, self.d, self.t, self.init)
            if self.fixed is not None:
                A[self.fixed, :] = 0.0
                A[:, self.fixed] = 0.0
                A[self.fixed, self.fixed] = 1.0
                g[self.fixed] = 0.0
            diag = np.diag(A).copy()
            accepted = False
            for _try in range(5):
                Ad = A + self.mu * np.diag(diag + 1e-9 * max(diag.max(), 1e-12))
                try:
                    step = -np.linalg.solve(Ad, g)
                except np.linalg.LinAlgError:
                    self.mu *= 10
                    continue
                rot = step[:3 * p.P].reshape(p.P, 3)
                mx = np.linalg.norm(rot, axis=1).max()
                if mx > o.max_step_rad:
                    step *= o.max_step_rad / mx
                d2, t2 = p.apply(self.d, self.t, step)
                ev2 = p.evaluate(d2, t2, need_jac=False, occlusion=self.ev["occ"],
                                 visibility=self.vis)
                if ev2 is None:
                    self.mu *= 4
                    continue
                e_new = p.total(ev2, self.sigma, d2, t2, self.init)
                if e_new < e_cur:
                    accepted = True
                    self.d, self.t = d2, t2
                    self.mu = max(self.mu / 3, 1e-7)
                    rel = (e_cur - e_new) / max(e_cur, 1e-12)
                    break
                self.mu *= 4
            if accepted:
                self.ev = p.evaluate(self.d, self.t, need_jac=True, visibility=self.vis)
            annealing = self.sigma > o.sigma_end * 1.0001
            self.sigma = max(o.sigma_end, self.sigma * o.sigma_decay)
            if not accepted and not annealing:
                self.done = True
            elif accepted and not annealing and rel < o.min_rel_improvement:
                self.done = True


#: Processes a fit runs on: above 1, :class:`FitAhead` puts the restarts (and the limb
#: search of the starts it is given) on a forked child while the first list of starts is
#: fitted here (:mod:`.workers`). ``GESTURE3D_FIT_WORKERS`` if set, else the available
#: cores up to 2 on Linux, 1 elsewhere. The results are the same on any number. Threads
#: were tried first and were no faster (the fit holds the GIL: five clean drawings
#: 51.96 s on two threads, 50.84 s on one).
FIT_WORKERS = default_workers()


class FitAhead:
    """The work of a :func:`fit_pose_to_drawing` call that needs no matcher, started on a
    forked child (:mod:`.workers`) before the call: the limb search of ``search_first``
    (starts the call will be given, such as the bind poses) and then the fit from each
    list of ``restarts`` (unless ``restart_energy`` > 0 makes them wait for the first
    list's energy). Pass it as ``fit_pose_to_drawing(..., ahead=...)`` with the same
    skeleton, drawing, scale, restarts and options; the results are those of the call
    without it. With ``workers`` ≤ 1 (None: :data:`FIT_WORKERS`) or no fork, the work is
    done here when the call asks for it. Close it (or use ``with``) when done: a child
    still running is stopped."""

    def __init__(self, skeleton, graph, drawing, scale, restarts=(), search_first=(),
                 options=None, workers=None):
        from .threads import single_blas_thread
        opts = _options(options)
        n_workers = FIT_WORKERS if workers is None else int(workers)
        self._for = (skeleton, drawing, float(scale), opts)
        self.restarts = [[(np.asarray(d, float), np.asarray(t, float)) for d, t in g]
                         for g in restarts]
        self.n_restart_fits = len(self.restarts) if not opts.restart_energy > 0 else 0
        first = [(np.asarray(d, float), np.asarray(t, float)) for d, t in search_first]
        self._first_keys = {_Problem.pose_key(d, t) for d, t in first}
        skin_model_for(skeleton)    # built before the fork: the child inherits it

        def searches():
            with single_blas_thread():
                return search_starts(skeleton, drawing, scale, first, opts)

        def restart_fit(starts):
            with single_blas_thread():
                return _fit(skeleton, graph, drawing, scale, starts, _restart_options(opts))
        calls = [searches] + [(lambda g=g: restart_fit(g))
                              for g in self.restarts[:self.n_restart_fits]]
        self._calls = ForkedCalls(calls, fork=n_workers > 1 and (len(calls) > 1 or len(first) > 0))

    def check(self, skeleton, drawing, scale, restarts, opts):
        """Raise ValueError unless this was started for these arguments."""
        sk, dr, sc, o = self._for
        same = (sk is skeleton and dr is drawing and sc == float(scale) and o == opts
                and len(restarts) == len(self.restarts)
                and all(len(g) == len(h) and all(_Problem.pose_key(*a) == _Problem.pose_key(*b)
                                                  for a, b in zip(g, h))
                        for g, h in zip(restarts, self.restarts)))
        if not same:
            raise ValueError("FitAhead was started for another skeleton, drawing, scale, "
                             "restarts or options")

    def searched(self, key):
        """The searched start of ``search_first`` whose :meth:`_Problem.pose_key` is
        ``key`` (waiting for the child), or None for another start."""
        if key not in self._first_keys:
            return None
        return self._calls.result(0).get(key)

    def restart_fit(self, i: int) -> FitResult:
        """The fit from ``restarts[i]`` (i < ``n_restart_fits``)."""
        return self._calls.result(1 + i)

    def close(self):
        self._calls.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def fit_pose_to_drawing(skeleton, graph, drawing, scale, initial_poses, *, options=None,
                        restarts=(), workers=None, ahead=None) -> FitResult:
    """The fit of :func:`_fit` from ``initial_poses`` and then, when its energy is not
    below ``FitOptions.restart_energy``, each on its own, from every list of starts in
    ``restarts`` (its own limb search, coarse runs, continuation and basin hops); the
    lowest final energy wins (the first on a tie). ``FitResult.group`` says which list
    (0: ``initial_poses``), ``group_energies`` the final energy of each one that ran;
    ``timings`` add up over the lists (``wall``: the whole call). With ``workers`` > 1
    (None: :data:`FIT_WORKERS`) and ``restart_energy`` ≤ 0, the restarts run on a forked
    child process while this one fits ``initial_poses`` (the same results; 1: one after
    the other here). ``ahead``: a :class:`FitAhead` started earlier for this call (its
    child may have searched some of ``initial_poses`` and fitted the restarts already).
    Last, on the winning fit only, limbs that explain no strokes go back to their bind
    bend (:func:`~.undrawn.restore_undrawn_limbs`, ``FitOptions.undrawn_*``;
    ``FitResult.undrawn``).

    Why restarts: a fit is a greedy funnel (the coarse ranking picks the runs that go on,
    the hops start from the best of them), so slightly different starts end in different
    basins, and a second funnel's lower energy is usually the better pose (dev eval: the
    lower of two funnels whose bind poses were centred on the drawing by the joints' and
    by the skin's box: clean PCK@0.05 0.859 / 0.857 alone, 0.880 together). Skipping the
    restart when the first fit ends below ``restart_energy`` = 0.1 (it seems to explain the
    drawing then) halved the one-core solve time of half the drawings (benchmark median
    13.1 -> 8.6 s, before the restarts ran on the other core; with ``restart_energy`` > 0
    they must wait for the first list), but the restart's lower energy was the better pose
    in 18 of the 27 drawings where the choice changed (bone angles): on the benchmark
    clean PCK@0.05 0.889 -> 0.892, perturbed 0.808 -> 0.809, on the held-out drawings
    clean 0.869 -> 0.858 (barbarian_use_item 0.95 -> 0.71), success 0.667 -> 0.611 -- so
    the default is 0, always."""
    from .threads import single_blas_thread
    opts = _options(options)
    t0 = time.perf_counter()
    own = ahead is None
    if own:
        ahead = FitAhead(skeleton, graph, drawing, scale, restarts, options=opts, workers=workers)
    else:
        ahead.check(skeleton, drawing, scale, restarts, opts)
    try:
        with single_blas_thread():
            results = [_fit(skeleton, graph, drawing, scale, initial_poses, opts,
                            searched=ahead.searched)]
            if ahead.n_restart_fits:
                # the restarts did not wait for the first list's energy
                results += [ahead.restart_fit(i) for i in range(ahead.n_restart_fits)]
            elif not results[0].energy < opts.restart_energy:
                results += [_fit(skeleton, graph, drawing, scale, g, _restart_options(opts))
                            for g in restarts]
    finally:
        if own:
            ahead.close()
    energies = [r.energy for r in results]
    k = int(np.argmin(energies))
    best = results[k]
    best.group, best.group_energies = k, energies
    for r in results:
        if r is not best:
            for key, v in r.timings.items():
                best.timings[key] = best.timings.get(key, 0.0) + v
    cross = opts.cross_grafts and len(results) > 1
    if cross or opts.undrawn_support >= 0:
        # the steps after the choice share one problem (and its kept energies)
        problem = _Problem(skeleton, skin_model_for(skeleton), drawing, scale, opts)
    if cross:
        # the funnels often get different limbs right: the winner takes the others' limbs
        t_c = time.perf_counter()
        _cross_grafted(problem, graph, best, [r.deltas for r in results if r is not best])
        best.timings["cross"] = time.perf_counter() - t_c
        best.timings["total"] = best.timings.get("total", 0.0) + best.timings["cross"]
    if opts.undrawn_support >= 0:
        # after the choice between the lists: restoring a part adds outline on empty paper,
        # which must not count against the list whose fit hid it
        t_u = time.perf_counter()
        d, e, restored = restore_undrawn_limbs(
            problem, best.deltas, best.root_translation, support_ratio=opts.undrawn_support,
            max_drawing_rise=opts.undrawn_drawing_rise, max_energy_rise=opts.undrawn_energy_rise)
        if restored:
            best.deltas, best.energy = d, e
            best.undrawn = [int(b) for b in problem.m.posing_bones[restored]]
            best.joints_3d = joint_positions(skeleton, graph, d, best.root_translation)
        best.timings["undrawn"] = time.perf_counter() - t_u
        best.timings["total"] = best.timings.get("total", 0.0) + best.timings["undrawn"]
    if restarts or opts.undrawn_support >= 0:
        best.timings["wall"] = time.perf_counter() - t0
    return best


def _restart_options(opts: FitOptions) -> FitOptions:
    """The options of the restarts' fits: ``opts`` with ``restart_search_coverage``."""
    if opts.restart_search_coverage is None:
        return opts
    return replace(opts, search_coverage=opts.restart_search_coverage)


def _options(options) -> FitOptions:
    """:class:`FitOptions` from an instance, a dict of its fields or None (the defaults)."""
    if options is None:
        return FitOptions()
    if isinstance(options, dict):
        return FitOptions(**options)
    return options


def _start_search(problem: _Problem, drawing, opts: FitOptions):
    """``(field, energy, search)`` of the limb search that moves the starts and the basin
    hops: the drawing's distance field, the energy check (None without ``search_verify``)
    and ``search(d, t, verified=True, rolls_deg=...) -> (d, t)``; all None without a
    search."""
    if opts.search == "none":
        return None, None, None
    from .search import DistanceField, search_limbs
    field = DistanceField(drawing)
    energy = None
    if opts.search_verify > 0:
        def energy(d, t):
            return problem.energy_at(d, t, opts.search_sigma)

    def search(d, t, verified=True, rolls_deg=opts.search_rolls_deg, coverage=opts.search_coverage):
        return search_limbs(problem, d, t, field, *opts.search_dirs,
                            turn_cost=opts.search_turn_cost, depth_cost=opts.search_depth_cost,
                            rolls_deg=rolls_deg, max_edges=opts.search_max_edges,
                            visibility=opts.search_visibility and verified,
                            energy=energy if verified else None,
                            n_verify=max(opts.search_verify, 1), beam=opts.search_beam,
                            coverage=coverage)
    return field, energy, search


def search_starts(skeleton, drawing, scale, starts, options=None) -> dict:
    """The limb search :func:`_fit` makes of each start, made ahead: ``{pose key:
    (energy-checked, plain)}`` (plain None unless ``search='both'``; empty without a
    search). ``_fit(searched=...)`` takes them instead of searching those starts again
    (the same moves: the search is a function of the pose, drawing and options)."""
    opts = _options(options)
    out = {}
    if not len(starts) or opts.search == "none":
        return out
    problem = _Problem(skeleton, skin_model_for(skeleton), drawing, scale, opts)
    _, _, search = _start_search(problem, drawing, opts)
    for d, t in starts:
        d, t = np.asarray(d, float), np.asarray(t, float)
        out[_Problem.pose_key(d, t)] = _searched_pair(search, d, t, opts)
    return out


def _searched_pair(search, d, t, opts: FitOptions):
    """``(energy-checked, plain)`` limb search of one start (plain None unless
    ``search='both'``); ``search`` from :func:`_start_search`."""
    return search(d, t, True), search(d, t, False) if opts.search == "both" else None


def _fit(skeleton, graph, drawing, scale, initial_poses, options, searched=None) -> FitResult:
    """Refine poses so the posed mesh's visible occluding contours match ``drawing``.

    skeleton : :class:`~..skeleton.Skeleton` with ``vertices``, ``weights``, ``triangles``
    graph : its :class:`~..skeleton.JointGraph`
    drawing : :class:`~..drawing.Drawing` (SVG units)
    scale : world units per SVG unit; the drawing frame is taken at offset 0
        (``u = x/s``, ``v = −z/s``)
    initial_poses : list of ``(deltas (B, 3, 3), root_translation (3,))`` starts
    options : :class:`FitOptions`, a dict of its fields, or None
    searched : None, or ``lookup(pose key) -> (energy-checked, plain) or None``: a start's
        limb search done ahead (:func:`search_starts`, :meth:`FitAhead.searched`), asked
        for in the order of the starts; the others are searched here

    Every start is first moved by the limb search (``search``: 'both' gives two starts, the
    energy-checked and the plain search); every start runs ``coarse_iterations`` LM
    iterations; the ``keep_starts`` best (by the data energy at ``sigma_eval``) continue to
    ``iterations``; a run that ends above its start returns to it. Then ``hop_rounds``
    basin hops from the best: limb grafts, swaps, exchanges of crossed-over limbs (after a
    short refit) and depth flips checked with the energy, left and right limbs searched
    together (and with ``stroke_targets``, limb ends put on drawn strokes the pose leaves
    unexplained, :func:`_stroke_target_move`), the limb search, a full refit, kept while it
    lowers the energy. With ``coverage_moves``, the limb search's proposals at a tighter
    coverage radius are refitted from the best pose (:func:`_coverage_move_fit`). With
    ``mirror_copies``, each limb bent as its left/right partner, mirrored, is tried from
    the best pose (:func:`_mirror_copy_fit`); with ``flip_moves``, each limb's and hinge's
    depth flips (:func:`_flip_move_fit`); with ``turn_moves``, the whole figure turned about
    its torso's long axis and two others (:func:`_turn_move_fit`). These last moves go
    again from the pose they reached while a round lowers the energy, up to
    ``last_move_rounds``. The lowest energy
    wins; last, its stub bones (wrists, hands) go back to their rest bend where the energy
    allows, as they are or with the limb refitted (:func:`_straighten_stubs`).
    """
    t0 = time.perf_counter()
    opts = _options(options)
    if not initial_poses:
        raise ValueError("fit_pose_to_drawing needs at least one initial pose")
    model = skin_model_for(skeleton)
    problem = _Problem(skeleton, model, drawing, scale, opts)
    t1 = time.perf_counter()
    starts = [(np.asarray(d, float), np.asarray(t, float)) for d, t in initial_poses]
    from .search import (depth_flipped_limb, exchanged_limbs, grafted_limbs, least_energy,
                         limb_chains, limb_crossing, limb_directions, mirror_chain_pairs,
                         search_limb_pairs, swapped_limbs)
    field, energy, search = _start_search(problem, drawing, opts)
    if search is not None:
        def searched_pair(d, t):
            """(energy-checked, plain or None) moves of one start: done ahead, or here"""
            pair = searched(_Problem.pose_key(d, t)) if searched is not None else None
            return pair if pair is not None else _searched_pair(search, d, t, opts)
        checked, plain = zip(*[searched_pair(d, t) for d, t in starts])
        if opts.search == "both":
            # the energy-checked search and the plain one reach different basins; the fit
            # keeps whichever ends lowest
            starts = list(checked) + list(plain)
        else:
            starts = list(checked) if opts.search == "replace" else starts + list(checked)
    t_search = time.perf_counter()
    runs = [_Run(problem, d, t) for d, t in starts]
    for r in runs:
        r.iterate(opts.coarse_iterations)
    t2 = time.perf_counter()
    order = sorted(range(len(runs)), key=lambda i: runs[i].eval_energy())
    for i in order[: max(1, opts.keep_starts)]:
        runs[i].set_visibility(opts.visibility)
        runs[i].iterate(opts.iterations - opts.coarse_iterations)
    t3 = time.perf_counter()
    for r in runs:
        r.settle()
    energies = [r.eval_energy() for r in runs]
    best = int(np.argmin(energies))
    if opts.search != "none":
        # basin hopping: the best fit has the torso in place; a limb the fit left on the
        # wrong strokes is searched again from there, and the refit is kept when lower
        partner_chains = mirror_chain_pairs(model, skeleton)
        pairs = partner_chains if opts.hop_swaps else []
        chains = limb_chains(model)[0]
        hop_coverage = (opts.search_coverage if opts.hop_search_coverage is None
                        else opts.hop_search_coverage)

        def hop_round(pool, best, with_exchanges):
            """One basin hop from ``pool[best]`` (the other runs of ``pool`` lend limbs):
            ``(refitted run, whether a left/right exchange was taken)``."""
            br = pool[best]
            d, t = br.d, br.t
            e_cur = None
            if opts.hop_grafts and energy is not None:
                # limbs taken over from the other fits and the searched starts, limb by limb
                # (fits from different starts often get different limbs right); a donor limb
                # is tried when it differs from the current one and from those tried
                donors = [r.d for i, r in enumerate(pool) if i != best and r.ev is not None]
                donors += [r.init[0] for r in runs[:len(starts)]]
                cos_min = np.cos(np.radians(opts.graft_min_turn_deg))
                for ch in chains:
                    seen = [limb_directions(model, skeleton, d, ch)]
                    cands = []
                    for dn in donors:
                        g = grafted_limbs(model, skeleton, d, dn, [ch])
                        dirs = limb_directions(model, skeleton, g, ch)
                        if all(np.min(np.sum(dirs * s, axis=1)) < cos_min for s in seen):
                            seen.append(dirs)
                            cands.append((g, t))
                    if cands:
                        (d, t), e_cur = least_energy([(d, t)] + cands, energy, e_cur)
            if pairs and energy is not None:
                swaps = [swapped_limbs(model, skeleton, d, [p]) for p in pairs]
                if len(pairs) > 1:
                    swaps.append(swapped_limbs(model, skeleton, d, pairs))
                (d, t), e_cur = least_energy([(d, t)] + [(sw, t) for sw in swaps], energy, e_cur)
            exchanged = False
            if pairs and energy is not None and opts.hop_exchanges > 0 and with_exchanges:
                # legs seen from the side: the hips nearly coincide in the picture and the
                # legs can exchange strokes; the exchanged pose is only near the strokes
                # until refitted, so a short refit comes before the energy check. Only an
                # exchange that uncrosses the limbs is tried (the energy alone lets stubby
                # legs cross over each other)
                for p in pairs:
                    crossing = limb_crossing(model, skeleton, d, p)
                    if crossing <= 0:
                        continue
                    x = _Run(problem, exchanged_limbs(model, skeleton, d, [p]), t)
                    x.sigma = opts.search_sigma
                    x.set_visibility(opts.visibility)
                    x.iterate(opts.hop_exchanges)
                    if limb_crossing(model, skeleton, x.d, p) < crossing:
                        (d, t), e_cur = least_energy([(d, t), (x.d, x.t)], energy, e_cur)
                        exchanged |= d is x.d
            if opts.hop_depth_flips and energy is not None:
                for ch in chains:
                    (d, t), e_cur = least_energy(
                        [(d, t), (depth_flipped_limb(model, skeleton, d, ch), t)], energy, e_cur)
            if opts.hop_hinge_flips and energy is not None:
                # a knee or elbow folded backwards: its depth flips (the silhouette hardly
                # changes) with the hinge term in the energy
                flip_at = list(folded_hinges(d, problem.hinges))
                if opts.hop_limb_bone_flips:
                    firsts = {ch[0] for ch in chains}
                    flip_at += [i for i in range(len(problem.hinges))
                                if problem.hinges.upper_slot[i] in firsts and i not in flip_at]
                for i in flip_at:
                    flips = hinge_flips(model, skeleton, d, problem.hinges, i)
                    (d, t), e_cur = least_energy([(d, t)] + [(f, t) for f in flips], energy, e_cur)
            if opts.stroke_targets > 0 and energy is not None:
                # drawn strokes the pose leaves unexplained (a hand drawn in front of the
                # body): each limb's end put on them, refitted, kept when lower
                d, t, e_cur = _stroke_target_move(problem, d, t, e_cur, chains, energy, opts)
            if opts.hop_pair_search > 0 and energy is not None:
                # left and right limbs searched together: either may take the strokes
                # the other covers now
                d, t = search_limb_pairs(problem, d, t, field, partner_chains,
                                         energy, n_keep=opts.hop_pair_search,
                                         n_dir1=opts.search_dirs[0], n_dir2=opts.search_dirs[1],
                                         turn_cost=opts.search_turn_cost,
                                         depth_cost=opts.search_depth_cost,
                                         max_edges=opts.search_max_edges,
                                         visibility=opts.search_visibility, beam=opts.search_beam,
                                         coverage=hop_coverage)
            d, t = search(d, t, rolls_deg=(0.0,), coverage=hop_coverage)
            return _full_refit(problem, d, t), exchanged

        def hop_rounds(with_exchanges):
            """Up to ``hop_rounds`` hops from the best fit, each kept while it lowers the
            energy: ``(kept, took)``, kept the ``(run, energy)`` of each kept hop, took
            whether a left/right exchange was taken."""
            pool, values, cur = list(runs), list(energies), best
            kept, took = [], False
            for _ in range(opts.hop_rounds):
                hop, exchanged = hop_round(pool, cur, with_exchanges)
                took |= exchanged
                e = hop.eval_energy()
                if not e < values[cur] - 1e-9:
                    break
                pool.append(hop)
                values.append(e)
                cur = len(pool) - 1
                kept.append((hop, e))
            return kept, took

        kept, took = hop_rounds(True)
        if took:
            # an exchange changes the path of the later moves and rounds: the hops also
            # run without exchanges and the lower end is kept (rare: only limbs that cross
            # over each other are exchanged)
            plain, _ = hop_rounds(False)
            last = kept[-1][1] if kept else energies[best]
            if plain and plain[-1][1] < last:
                kept = plain
        for hop, e in kept:
            runs.append(hop)
            energies.append(e)
            best = len(runs) - 1
        # the last moves, from the best fit, each kept when its refit ends lower. After the
        # hops, not in them: a move inside a hop changes the path of the later moves and rounds
        last_moves = []
        if opts.coverage_moves > 0 and energy is not None:
            last_moves.append(lambda d, t, e: _coverage_move_fit(problem, field, d, t, e,
                                                                 energy, opts))
        if opts.mirror_copies > 0 and partner_chains and energy is not None:
            # each limb bent as its partner, mirrored (poses are often near-symmetric, paper
            # §7, and a partner on its strokes shows where the other goes)
            last_moves.append(lambda d, t, e: _mirror_copy_fit(problem, d, t, e, partner_chains,
                                                               energy, opts))
        if opts.flip_moves > 0 and energy is not None:
            last_moves.append(lambda d, t, e: _flip_move_fit(problem, d, t, e, chains, energy,
                                                             opts))
        if opts.turn_moves > 0 and energy is not None:
            paired = [ch for pair in partner_chains for ch in pair]
            unpaired = [ch for ch in chains if ch not in paired]    # head, neck, tail
            last_moves.append(lambda d, t, e: _turn_move_fit(problem, d, t, e, unpaired,
                                                             energy, opts))
        for _ in range(max(1, opts.last_move_rounds) if last_moves else 0):
            e_round = energies[best]
            for move in last_moves:
                run = move(runs[best].d, runs[best].t, energies[best])
                if run is not None:
                    runs.append(run)
                    energies.append(run.eval_energy())
                    best = len(runs) - 1
            if not energies[best] < e_round - 1e-9:
                break
    t_hop = time.perf_counter()
    br = runs[best]
    final_d, final_t, final_e = _straighten_stubs(problem, br.d, br.t, energies[best])
    per_start = [{"start": i, "energy_initial": r.e0, "energy": energies[i],
                  "iterations": r.iterations, "continued": i in order[: max(1, opts.keep_starts)],
                  "reverted": r.reverted, "hop": i >= len(starts)}
                 for i, r in enumerate(runs)]
    joints = joint_positions(skeleton, graph, final_d, final_t)
    t4 = time.perf_counter()
    timings = {"total": t4 - t0, "prepare": t1 - t0, "search": t_search - t1,
               "coarse": t2 - t_search, "fine": t3 - t2, "hop": t_hop - t3}
    return FitResult(final_d, final_t, joints, float(final_e), per_start, timings, best)


def _stroke_target_move(problem: _Problem, deltas, t, e_cur, chains, energy, opts: FitOptions):
    """``(deltas, t, energy)``: the basin hop's stroke-target move (:mod:`.targets`). For
    each of the ``stroke_targets`` largest groups of drawing samples that the pose
    leaves unexplained, and each limb chain, the chain's end is put on the group
    (:func:`.targets.limb_end_poses`); the ``target_refits`` of least ``energy`` per
    (group, chain) get ``target_iterations`` LM iterations at ``search_sigma``, and the
    lowest refitted pose replaces the current one when its ``energy`` is lower.
    ``e_cur``: the current pose's ``energy`` (None: computed here)."""
    from .targets import limb_end_poses, unexplained_clusters

    if e_cur is None:
        e_cur = energy(deltas, t)
    ev = problem.evaluate(deltas, t, visibility=opts.visibility)
    if ev is None:
        return deltas, t, e_cur
    targets = unexplained_clusters(problem.q, problem.drawing_costs(ev, opts.sigma_eval),
                                   1.6 * problem.step, opts.target_cost,
                                   opts.target_min_samples, opts.stroke_targets)
    posed = (skin(problem.m, ev["R"], ev["T"]), ev["heads"])   # the pose, skinned once
    best = None
    for target in targets:
        for ch in chains:
            poses = limb_end_poses(problem.m, problem.sk, deltas, t, problem.s, ch, target,
                                   posed)
            best = _refit_best(problem, poses, t, energy, opts.target_refits, e_cur, best, opts)
    if best is None:
        return deltas, t, e_cur
    return best[1], best[2], best[0]


def _refit_best(problem: _Problem, poses, t, energy, n_refits, e_cur, best, opts: FitOptions):
    """``best``, or ``(energy, deltas, t)`` of a lower refitted pose: the ``n_refits`` of
    ``poses`` (a list of deltas at translation ``t``) of least ``energy`` each get
    ``target_iterations`` LM iterations at ``search_sigma``; a refit counts when its
    ``energy`` is below ``e_cur`` and below ``best``'s (None: no refit yet)."""
    if not poses:
        return best
    values = [energy(p, t) for p in poses]
    for i in np.argsort(values, kind="stable")[:n_refits]:
        run = _Run(problem, poses[i], t)
        run.sigma = opts.search_sigma
        run.set_visibility(opts.visibility)
        run.iterate(opts.target_iterations)
        e = energy(run.d, run.t)
        if e < e_cur - 1e-9 and (best is None or e < best[0]):
            best = (e, run.d, run.t)
    return best


def _cross_grafted(problem: _Problem, graph, best: FitResult, donors):
    """Update ``best`` (the winning list's fit) in place when limbs of the other lists'
    fits lower its energy: each limb chain in turn is taken over from each of ``donors``
    (deltas (B, 3, 3); :func:`.search.grafted_limbs`, relative to its parent) and kept
    when the search energy (``search_sigma``) is lower; a changed pose is refitted
    (:func:`_full_refit`), its stubs straightened (:func:`_straighten_stubs`), and it
    replaces ``best`` when its energy is below ``best.energy``."""
    from .search import grafted_limbs, least_energy, limb_chains

    model, skeleton, sigma = problem.m, problem.sk, problem.o.search_sigma

    def energy(d, t):
        return problem.energy_at(d, t, sigma)

    d, t, e_cur = best.deltas, best.root_translation, None
    for ch in limb_chains(model)[0]:
        poses = [(d, t)] + [(grafted_limbs(model, skeleton, d, dn, [ch]), t) for dn in donors]
        (d, t), e_cur = least_energy(poses, energy, e_cur)
    if d is best.deltas:
        return
    run = _full_refit(problem, d, t)
    d, t, e = _straighten_stubs(problem, run.d, run.t, run.eval_energy())
    if e < best.energy - 1e-9:
        best.deltas, best.root_translation, best.energy = d, t, float(e)
        best.joints_3d = joint_positions(skeleton, graph, d, t)


def _coverage_move_fit(problem: _Problem, field, deltas, t, e_best, energy, opts: FitOptions):
    """A refitted :class:`_Run` whose energy (``sigma_eval``) is below ``e_best``, or None:
    each limb of ``(deltas, t)`` turned to the limb search's best proposals when its
    coverage term counts a drawn stroke as explained only by contour within
    ``coverage_move_radius`` × tau (:func:`.search.limb_proposals`; the search's own radius
    lets a limb hide behind the body next to the strokes of a hand drawn in front of it);
    the ``coverage_moves`` of least ``energy`` refitted (:func:`_refit_best`), and the
    lowest of them, when below the pose's ``energy``, refitted in full."""
    from .search import limb_proposals

    poses = limb_proposals(problem, deltas, t, field, n_per_chain=max(opts.search_verify, 1),
                           n_dir1=opts.search_dirs[0], n_dir2=opts.search_dirs[1],
                           turn_cost=opts.search_turn_cost, depth_cost=opts.search_depth_cost,
                           max_edges=opts.search_max_edges, visibility=opts.search_visibility,
                           beam=opts.coverage_move_beam, coverage=opts.coverage_move_radius)
    return _refitted_below(problem, poses, t, energy, opts.coverage_moves, deltas, e_best, opts)


def _flip_move_fit(problem: _Problem, deltas, t, e_best, chains, energy, opts: FitOptions):
    """A refitted :class:`_Run` whose energy (``sigma_eval``) is below ``e_best``, or None:
    the pose ``(deltas, t)`` with each limb chain mirrored through the picture plane
    (:func:`.search.depth_flipped_limb`) and each hinge's depth flips
    (:func:`.hinges.hinge_flips`); the ``flip_moves`` of least ``energy`` refitted, as the
    other last moves (:func:`_refitted_below`): a flip the raw energy rejects can end lower
    once refitted."""
    from .search import depth_flipped_limb

    poses = [depth_flipped_limb(problem.m, problem.sk, deltas, ch) for ch in chains]
    for i in range(len(problem.hinges)):
        poses += hinge_flips(problem.m, problem.sk, deltas, problem.hinges, i)
    return _refitted_below(problem, poses, t, energy, opts.flip_moves, deltas, e_best, opts)


def torso_turn_axes(model, heads) -> np.ndarray:
    """``(A, 3) float`` unit world axes to turn the whole figure about: the torso's long
    axis (the posing root's head to the farthest head of the torso,
    :func:`.search.torso_slots`), then the vertical z and the picture's horizontal x where
    they are more than 25° from it (a humanoid's long axis is near z, a quadruped's near
    the picture plane). heads : (P, 3) float, the posed slot heads
    (:func:`.penetration.posed_heads`)."""
    from .search import torso_slots

    torso = torso_slots(model)
    root = int(np.flatnonzero(np.asarray(model.parent_slot) < 0)[0])
    reach = np.linalg.norm(heads[torso] - heads[root], axis=1)
    axes = []
    if reach.max() > 0:
        axes.append((heads[torso[int(np.argmax(reach))]] - heads[root]) / reach.max())
    for a in (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])):
        if all(abs(a @ b) < np.cos(np.radians(25.0)) for b in axes):
            axes.append(a)
    return np.array(axes)


def _turn_move_fit(problem: _Problem, deltas, t, e_best, unpaired, energy, opts: FitOptions):
    """A refitted :class:`_Run` whose energy (``sigma_eval``) is below ``e_best``, or None:
    the pose ``(deltas, t)`` turned whole about its root's head (:func:`.search.turned_body`)
    by each of ``turn_move_deg`` about each of :func:`torso_turn_axes` and, with
    ``turn_move_chains``, each chain of ``unpaired`` (lists of slots) turned about its
    first bone's head, about that bone's axis and two across it; the ``turn_moves`` of
    least ``energy`` refitted, as the other last moves (:func:`_refitted_below`): a figure
    seen from the side barely shows how far it is rolled about its own length, a hat or a
    head how far it is turned about the neck."""
    from .search import _turn_chain, turned_body

    m, sk = problem.m, problem.sk
    angles = np.radians(np.asarray(opts.turn_move_deg, float))
    heads = posed_heads(m, sk, deltas, t)
    poses = [turned_body(m, sk, deltas, axis * a)
             for axis in torso_turn_axes(m, heads) for a in angles]
    if opts.turn_move_chains and unpaired:
        for ch in unpaired:
            k = ch[0]
            if len(ch) > 1:
                own = heads[ch[1]] - heads[k]
            else:
                b = int(m.posing_bones[k])
                own = deltas[b] @ (sk.rest_tails[b] - sk.rest_heads[b])
            if np.linalg.norm(own) < 1e-12:
                continue
            own = own / np.linalg.norm(own)
            across = perpendicular(own, (0.0, 1.0, 0.0), (1.0, 0.0, 0.0))
            for axis in (own, across, np.cross(own, across)):
                poses += [_turn_chain(m, sk, deltas, k, None, axis_angle_to_matrix(axis * a),
                                      None) for a in angles]
    return _refitted_below(problem, poses, t, energy, opts.turn_moves, deltas, e_best, opts)


def _mirror_copy_fit(problem: _Problem, deltas, t, e_best, pairs, energy, opts: FitOptions):
    """A refitted :class:`_Run` whose energy (``sigma_eval``) is below ``e_best``, or None:
    the pose ``(deltas, t)`` with each limb of ``pairs`` (:func:`.search.mirror_chain_pairs`)
    bent as its partner, mirrored (:func:`.search.mirrored_limb_copies`); the
    ``mirror_copies`` of least ``energy`` refitted (:func:`_refit_best`), and the lowest of
    them, when below the pose's ``energy``, refitted ``iterations`` LM iterations."""
    from .search import mirrored_limb_copies

    copies = mirrored_limb_copies(problem.m, problem.sk, deltas, pairs)
    return _refitted_below(problem, copies, t, energy, opts.mirror_copies, deltas, e_best, opts)


def _refitted_below(problem: _Problem, poses, t, energy, n_refits, deltas, e_best,
                    opts: FitOptions):
    """The last moves' refit: the ``n_refits`` of ``poses`` (deltas at ``t``) of least
    ``energy`` refitted (:func:`_refit_best`), the lowest of them, when below the energy of
    ``(deltas, t)``, refitted in full (:func:`_full_refit`); that :class:`_Run` when its
    energy (``sigma_eval``) is below ``e_best``, else None."""
    moved = _refit_best(problem, poses, t, energy, n_refits, energy(deltas, t), None, opts)
    if moved is None:
        return None
    run = _full_refit(problem, moved[1], moved[2])
    return run if run.eval_energy() < e_best - 1e-9 else None


def _full_refit(problem: _Problem, deltas, t, free_slots=None) -> _Run:
    """The :class:`_Run` from ``(deltas, t)`` after ``iterations`` LM iterations with
    visibility, returned to its start when it ended above it (a basin hop's refit);
    ``free_slots`` as :class:`_Run`'s."""
    run = _Run(problem, deltas, t, free_slots)
    run.set_visibility(problem.o.visibility)
    run.iterate(problem.o.iterations)
    run.settle()
    return run


def _straighten_stubs(problem: _Problem, deltas, t, e_best):
    """``(deltas, t, energy)``: each limb's stub bones (hinges.stub_slots) put back at their
    rest bend to the parent when the energy (``sigma_eval``, visibility, hinge term) rises
    by less than ``stub_tolerance``: a ball of a hand barely shows which way the wrist
    turns, and the fit's turn there fits noise (clean dev eval: depth order 0.799 -> 0.813,
    success 0.32 -> 0.35; CesiumMan's shoes, long parts on short bones, rarely pass it).

    A limb whose stubs stay bent is then tried once more: straightened, its other bones
    refitted with the rest of the pose held (:func:`_full_refit` with ``free_slots``), kept
    on the same tolerance. A wrist folded back onto the forearm can have taken the arm's
    strokes, so the arm has to move when the hand is straightened. (knight_hit's fit: wrists
    159° and 68° off; straightened as they stand +0.0117 and +0.0112, with the arm refitted
    -0.0003 and +0.0073. Benchmark clean successes 20 -> 22 of 31: knight_hit and
    cesiumman f004, whose shoes are stubs too.) Refitting the whole pose instead also
    moved knight_hit's right leg (lowerleg.r 7° -> 41°)."""
    o = problem.o
    if o.stub_tolerance < 0:
        return deltas, t, e_best
    from .search import limb_chains
    stubs = set(stub_slots(problem.m, problem.sk, o.stub_max_ratio).tolist())
    d, e = deltas, e_best
    bent = []
    for chain in limb_chains(problem.m)[0]:
        ks = [k for k in chain if k in stubs]
        if not ks:
            continue
        d2 = straightened_stubs(problem.m, problem.sk, d, ks)
        e2 = problem.energy_at(d2, t)
        if e2 < e + o.stub_tolerance:
            d, e = d2, e2
        elif not np.allclose(d2, d, rtol=0.0, atol=1e-12):
            bent.append((ks, [k for k in chain if k not in stubs]))
    for ks, limb in bent:
        run = _full_refit(problem, straightened_stubs(problem.m, problem.sk, d, ks), t, limb)
        e2 = run.eval_energy()
        if e2 < e + o.stub_tolerance:
            d, t, e = run.d, run.t, e2
    return d, t, e
