"""Global initialisation for the contour fit: a distance transform of the drawing and a
discrete search over each limb's first two bone directions.

A local fit (ICP/LM) from the bind pose stalls when a limb is far from its strokes. Here
each *limb chain* (a run of posing bones below a branching bone, e.g. upper arm → forearm
→ hand) is searched on its own: the first bone's direction over a sphere of directions,
the second's over a coarser one, the rest of the chain following rigidly. A candidate is
scored by how close its own occluding contour (from the limb's triangles only, at the
current pose's skinning) lies to the drawing: the mean truncated distance-transform value
along the contour (contour hidden behind the rest of the body is not scored). The torso
(the bones above the limbs) is placed first by a 2D translation and roll search with the
same score.

The distance-field score only proposes: with an ``energy`` (the fit's own data energy,
two-sided, with visibility) the best few proposals of every step are checked and the pose
of least energy is kept, the current one included. On the benchmark the unchecked score
moved even the true pose of the Mage (hat and cape) away; the checked search keeps it.
Besides directions, two discrete moves the silhouette hardly tells apart are offered to
the energy: left/right limb swaps (:func:`swapped_limbs`) and a limb mirrored through the
picture plane (:func:`depth_flipped_limb`); and a limb can be taken over from another fit
(:func:`grafted_limbs`).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.ndimage import distance_transform_edt
from scipy.spatial import cKDTree

from ..drawing import resample_drawing
from ..kinematics import forward_kinematics, propagate_deltas
from ..rotations import axis_angle_to_matrix, perpendicular, rotation_between
from .visibility import OcclusionMap
from .mesh import drawing_uv


class DistanceField:
    """Distance (drawing units) from any point to the nearest drawing stroke, on a raster."""

    def __init__(self, drawing, pixels: int = 256, margin: float = 0.5):
        lo, hi = drawing.bbox()
        H = float(np.linalg.norm(hi - lo))
        self.pixel = H / pixels
        self.lo = lo - margin * H
        size = np.ceil((hi - lo + 2 * margin * H) / self.pixel).astype(int) + 1
        self.w, self.h = int(size[0]), int(size[1])
        pts = resample_drawing(drawing, self.pixel * 0.5).points
        ij = np.floor((pts - self.lo) / self.pixel).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < self.w) & (ij[:, 1] >= 0) & (ij[:, 1] < self.h)
        occ = np.ones((self.h, self.w), dtype=bool)
        occ[ij[ok, 1], ij[ok, 0]] = False
        self.dt = distance_transform_edt(occ) * self.pixel
        self.far = float(self.dt.max())
        padded = np.full((self.h + 2, self.w + 2), self.far)
        padded[1:-1, 1:-1] = self.dt
        self._padded = padded.ravel()

    def __call__(self, p2: np.ndarray) -> np.ndarray:
        # pixel index + 1 into a raster padded by a ring of ``far``: points outside read it
        x = np.clip((p2[..., 0] - self.lo[0]) * (1.0 / self.pixel) + 1.0, 0, self.w + 1).astype(np.int64)
        y = np.clip((p2[..., 1] - self.lo[1]) * (1.0 / self.pixel) + 1.0, 0, self.h + 1).astype(np.int64)
        return self._padded[y * (self.w + 2) + x]


def fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    th = np.pi * (1 + 5 ** 0.5) * k
    return np.column_stack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)])


def rotations_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Smallest rotations taking unit ``a (3,)`` onto each unit ``b (N, 3)``: (N, 3, 3)."""
    axis = np.cross(a[None], b)
    s = np.linalg.norm(axis, axis=1)
    c = b @ a
    perp = perpendicular(a)
    k = np.where(s[:, None] > 1e-9, axis / np.maximum(s, 1e-12)[:, None], perp[None])
    ang = np.arctan2(s, c)
    K = np.zeros((len(b), 3, 3))
    K[:, 0, 1], K[:, 0, 2] = -k[:, 2], k[:, 1]
    K[:, 1, 0], K[:, 1, 2] = k[:, 2], -k[:, 0]
    K[:, 2, 0], K[:, 2, 1] = -k[:, 1], k[:, 0]
    sa, ca = np.sin(ang)[:, None, None], np.cos(ang)[:, None, None]
    return np.eye(3)[None] + sa * K + (1 - ca) * (K @ K)


class _Part:
    """Triangles whose three vertices are dominated by a set of slots, with their own
    edge incidence (edges cut by the part's border are not contours). At most
    ``max_edges`` edges (a fixed random subset, each standing for the skipped ones) are
    scored, and only the triangles next to them are kept."""

    def __init__(self, model, slots, dominant, max_edges=400):
        from .mesh import _edge_keys
        vmask = np.isin(dominant, slots)
        tmask = vmask[model.triangles].all(axis=1)
        self.tri_mask = tmask
        inc = model.incidence[:, np.flatnonzero(tmask)].tocsr()
        cnt_part = np.asarray(inc.sum(axis=1)).ravel()
        keep = (cnt_part > 0) & ~((cnt_part == 1) & (model.edge_count > 1))
        ids = np.flatnonzero(keep)
        self.edge_scale = 1.0
        if len(ids) > max_edges:
            frac = max_edges / len(ids)
            ids = ids[_edge_keys(model)[ids] < frac]
            self.edge_scale = 1.0 / frac
        inc = inc[ids].tocsc()
        used = np.flatnonzero(np.asarray(inc.sum(axis=0)).ravel() > 0)
        self.inc = inc[:, used].tocsr()
        self.tris = model.triangles[np.flatnonzero(tmask)[used]]
        self.verts = np.unique(self.tris) if len(self.tris) else np.zeros(0, np.int64)
        remap = -np.ones(len(model.vertices), dtype=np.int64)
        remap[self.verts] = np.arange(len(self.verts))
        self.ltris = remap[self.tris]
        self.edges = remap[model.edges[ids]]
        self.boundary = cnt_part[ids] == 1
        self.vslot = dominant[self.verts]


def _part_scores(part, Y, scale, field, tau, alpha=0.5, coverage=None, occlusion=None):
    """Scores (lower is better) of candidate vertex sets ``Y (C, n, 3)`` of a part, in
    units of tau: along the contour (by 2D length), ``min(d/tau, 1) − alpha·(1 − min(d/tau, 1))``
    summed — unexplained contour costs, contour lying on strokes earns (so a limb turned
    end-on, with a tiny contour, does not win). Returns ``(scores (C,), contour length
    (C,))``, both in units of tau.

    occlusion : ``(OcclusionMap of the rest of the body, depth tolerance)`` or None; a
    candidate's contour behind the rest of the body is not drawn, so it neither costs nor
    earns (an arm behind the torso is not pulled onto other strokes).

    Only the contour edges of each candidate (a small share of the part's edges) are
    measured: they are gathered as (candidate, edge) pairs."""
    C, n = Y.shape[:2]
    tri = part.ltris
    # vertex-major (n, C) columns: a triangle's corners are whole rows (fast gathers), and
    # (T, C) face signs are what the incidence product takes
    x, z = Y[..., 0].T.copy(), Y[..., 2].T.copy()                # (n, C)
    xa, xb, xc = x[tri[:, 0]], x[tri[:, 1]], x[tri[:, 2]]
    za, zb, zc = z[tri[:, 0]], z[tri[:, 1]], z[tri[:, 2]]
    ny = (zb - za) * (xc - xa) - (xb - xa) * (zc - za)          # (T, C) view-axis normal
    nf = part.inc @ (ny < 0).astype(float)                      # (E, C) front faces per edge
    nb = part.inc @ (ny > 0).astype(float)
    contour = ((nf > 0) & (nb > 0)) | part.boundary[:, None]   # (E, C)
    ce, cc = np.nonzero(contour)                                # (K,) edge, candidate
    fa = cc * n + part.edges[ce, 0]                             # flat (candidate, vertex) of
    fb = cc * n + part.edges[ce, 1]                             # each contour edge's ends
    u, v = (c.ravel() for c in drawing_uv(Y, scale))
    ua, va, ub, vb = u[fa], v[fa], u[fb], v[fb]
    du, dv = ub - ua, vb - va
    ln = np.sqrt(du * du + dv * dv)
    mid = np.column_stack([(ua + ub) / 2, (va + vb) / 2])
    d = np.minimum(field(mid), tau) / tau
    wgt = ln * (part.edge_scale / tau)
    drawn = np.ones(len(ce), dtype=bool)
    if occlusion is not None:
        occ, tol = occlusion
        y = Y[..., 1].ravel()
        drawn = occ.visible(mid, (y[fa] + y[fb]) / 2, tol)
        wgt = wgt * drawn
    tot = np.bincount(cc, wgt, C)
    if coverage is None:
        return np.bincount(cc, wgt * (d - alpha * (1 - d)), C), tot
    # two-sided: model contour off the strokes costs; drawing samples that no other part
    # explains cost unless this candidate's contour passes within tau
    q, q_w, lo, cell, shape = coverage
    grid = np.zeros((C, shape[0], shape[1]), dtype=bool)
    ij = np.floor((mid - lo) / cell).astype(np.int64)
    ok = drawn & (ij[:, 0] >= 0) & (ij[:, 0] < shape[1]) & (ij[:, 1] >= 0) & (ij[:, 1] < shape[0])
    grid[cc[ok], ij[ok, 1], ij[ok, 0]] = True
    grid[:, 1:] |= grid[:, :-1].copy()          # 3×3 dilation (separable)
    grid[:, :-1] |= grid[:, 1:].copy()
    grid[:, :, 1:] |= grid[:, :, :-1].copy()
    grid[:, :, :-1] |= grid[:, :, 1:].copy()
    qij = np.floor((q - lo) / cell).astype(np.int64)
    qok = (qij[:, 0] >= 0) & (qij[:, 0] < shape[1]) & (qij[:, 1] >= 0) & (qij[:, 1] < shape[0])
    covered = np.zeros((C, len(q)), dtype=bool)
    covered[:, qok] = grid[:, qij[qok, 1], qij[qok, 0]]
    miss = ((~covered) * q_w[None]).sum(axis=1)
    return np.bincount(cc, wgt * d, C) + miss, tot


def limb_chains(model):
    """Limb chains as lists of slots: runs of single-child slots that start below a slot
    with two or more children (the root's run is the torso and is not a limb)."""
    P = model.n_slots
    children = [[] for _ in range(P)]
    for k in range(P):
        if model.parent_slot[k] >= 0:
            children[model.parent_slot[k]].append(k)
    chains = []
    for k in range(P):
        p = model.parent_slot[k]
        if p < 0 or len(children[p]) < 2:
            continue
        chain = [k]
        while len(children[chain[-1]]) == 1:
            chain.append(children[chain[-1]][0])
        if not children[chain[-1]]:          # a true limb: the chain ends in a leaf
            chains.append(chain)
    return chains, children


def least_energy(poses, energy, known=None):
    """``((deltas, t), value)``: the pose of ``poses`` with the least ``energy``, and that
    energy. ``known``: the energy of ``poses[0]`` when already computed (not recomputed)."""
    values = [known if i == 0 and known is not None else energy(d, t)
              for i, (d, t) in enumerate(poses)]
    i = int(np.argmin(values))
    return poses[i], values[i]


def turned_body(model, skeleton, deltas, rotvec):
    """Deltas with the whole figure turned by the world-frame rotation vector ``rotvec
    (3,)`` (radians) about the posing root's head; FK keeps that head where it is, so the
    root translation is unchanged. About the view axis y it is an in-plane roll, about
    the vertical z a yaw, about x a pitch toward or away from the viewer."""
    G = axis_angle_to_matrix(np.asarray(rotvec, float))
    new = np.array(deltas, float)
    for b in model.posing_bones:
        new[b] = G @ new[b]
    return propagate_deltas(skeleton, new)


def _turn_chain(m, sk, deltas, k1, k2, g1, g2):
    """Deltas with slot ``k1``'s subtree turned by ``g1 (3, 3)`` about its head and then
    slot ``k2``'s subtree (if ``g2`` is given) by ``g2``."""
    pb = m.posing_bones
    new = deltas.copy()
    for k in subtree_slots(m, k1):
        new[pb[k]] = g1 @ deltas[pb[k]]
    if g2 is not None:
        for k in subtree_slots(m, k2):
            new[pb[k]] = g2 @ new[pb[k]]
    return propagate_deltas(sk, new)


def subtree_slots(model, k):
    return np.flatnonzero(model.subtree[k] > 0)


def torso_slots(model, chains=None) -> list:
    """The posing slots outside every limb chain's subtree, in slot order: the torso (the
    root's run and the branching bones). ``chains``: :func:`limb_chains`'s, when at hand."""
    if chains is None:
        chains = limb_chains(model)[0]
    limb = set()
    for ch in chains:
        limb.update(subtree_slots(model, ch[0]).tolist())
    return [k for k in range(model.n_slots) if k not in limb]


def _search_parts(problem, max_edges):
    """``(chains, parts, torso_part)`` of the limb search, cached on ``problem``: the limb
    chains, a :class:`_Part` per chain (keyed by its first slot) and the torso's."""
    m = problem.m
    if getattr(problem, "_search_cache_key", None) != max_edges:
        problem._search_cache_key = max_edges
        dominant = np.argmax(m.weights, axis=1)
        dominant[dominant == m.n_slots] = -1
        chains, _ = limb_chains(m)
        torso = torso_slots(m, chains)
        parts = {}
        for ch in chains:
            parts[ch[0]] = _Part(m, subtree_slots(m, ch[0]), dominant, max_edges)
        problem._search_cache = (chains, parts, _Part(m, torso + [-1], dominant, max_edges))
    return problem._search_cache


def _coverage_grid(problem, tau, radius=None):
    """``(q (N, 2), weights (N,), lower corner (2,), cell, (rows, cols))``: the drawing
    samples, each weighing its length in units of ``radius`` (None: tau) — what leaving it
    unexplained costs —, and the raster the search's coverage term counts them on, cells
    of ``radius / 2``: a sample is covered by contour passing within about ``radius``."""
    q = problem.q
    q_w = np.full(len(q), problem.step / (tau if radius is None else radius))
    cell = (tau if radius is None else radius) / 2
    qlo = q.min(axis=0) - 2 * tau
    shape = (int(np.ceil((q[:, 1].max() + 2 * tau - qlo[1]) / cell)) + 1,
             int(np.ceil((q[:, 0].max() + 2 * tau - qlo[0]) / cell)) + 1)
    return q, q_w, qlo, cell, shape


def _chain_proposals(problem, part, ch, posed, heads, R, field, tau, grid, dirs, turn_cost,
                     depth_cost, beam, n_verify, visibility, two_sided, free=None,
                     only_better=True):
    """The limb search's best ``n_verify`` proposals for chain ``ch`` (slots) at the posed
    mesh ``posed (V, 3)``: ``[(g1 (3, 3), g2 (3, 3) or None), ...]``, best first, only those
    scoring better than the current directions (the :func:`_turn_chain` arguments; with
    ``only_better`` False every candidate, for measuring where one ranks).

    free : another :class:`_Part` whose contour and triangles are left out of the rest of
        the body too (a partner limb searched jointly), or None."""
    from .mesh import contour_samples, project

    m, sk, s, H = problem.m, problem.sk, problem.s, problem.H
    q, q_w, qlo, cell, shape = grid
    dirs1, dirs2 = dirs
    pb = m.posing_bones
    cov = None
    occ = None
    if visibility:
        mask = part.tri_mask if free is None else part.tri_mask | free.tri_mask
        rest_tris = m.triangles[~mask]
        p2 = project(posed, s)
        occ = (OcclusionMap(p2, posed[:, 1], rest_tris, H / problem.o.vis_pixels),
               problem.o.vis_tol * m.height)
    if two_sided:
        pts, _, va, vb, _, _ = contour_samples(m, posed, s, problem.step)
        in_part = np.zeros(len(m.vertices), dtype=bool)
        in_part[part.verts] = True
        if free is not None:
            in_part[free.verts] = True
        rest = ~(in_part[va] & in_part[vb])
        if rest.any():
            d_rest, _ = cKDTree(pts[rest]).query(q)
        else:
            d_rest = np.full(len(q), np.inf)
        un = d_rest > 2 * cell          # samples the rest leaves beyond the coverage radius
        cov = (q[un], q_w[un], qlo, cell, shape)
    Y = posed[part.verts]                                   # (n, 3)
    k1 = ch[0]
    h1 = heads[k1]
    # direction of bone 1: to the next chain joint if any, else its own tail axis
    if len(ch) >= 2:
        k2 = ch[1]
        d1 = heads[k2] - h1
    else:
        k2 = None
        d1 = R[k1] @ (sk.rest_tails[pb[k1]] - sk.rest_heads[pb[k1]])
    if np.linalg.norm(d1) < 1e-9:
        return []
    d1 = d1 / np.linalg.norm(d1)
    cand1 = np.vstack([d1, dirs1])
    G1 = rotations_between(d1, cand1)                       # (C1, 3, 3)
    ang1 = np.arccos(np.clip(cand1 @ d1, -1, 1)) + depth_cost / max(turn_cost, 1e-9) * np.abs(cand1[:, 1] - d1[1])
    Z1 = np.matmul((Y - h1)[None], G1.transpose(0, 2, 1)) + h1  # (C1, n, 3)
    if k2 is not None and 0 < beam < len(G1):
        # first bone alone (the rest of the chain following rigidly), then the second
        # bone only below the ``beam`` best first-bone directions (and the current one)
        sc1, _ = _part_scores(part, Z1, s, field, tau, coverage=cov, occlusion=occ)
        keep = np.unique(np.concatenate([[0], np.argsort(sc1 + turn_cost * ang1)[:beam]]))
        G1, Z1, ang1 = G1[keep], Z1[keep], ang1[keep]
    if k2 is not None:
        in2 = np.isin(part.vslot, subtree_slots(m, k2))
        if len(ch) >= 3:
            d2 = heads[ch[2]] - heads[k2]
        else:
            d2 = R[k2] @ (sk.rest_tails[pb[k2]] - sk.rest_heads[pb[k2]])
        d2 = d2 / max(np.linalg.norm(d2), 1e-12)
        h2 = np.einsum("cij,j->ci", G1, heads[k2] - h1) + h1  # (C1, 3)
        d2c = np.einsum("cij,j->ci", G1, d2)                  # (C1, 3)
        cand2 = [np.vstack([d2c[c], dirs2]) for c in range(len(G1))]
        G2s = np.stack([rotations_between(d2c[c], cand2[c]) for c in range(len(G1))])
        C1, C2 = G2s.shape[:2]
        Z = np.repeat(Z1[:, None], C2, axis=1)                   # (C1, C2, n, 3)
        local = Z1[:, in2] - h2[:, None, :]                        # (C1, n2, 3)
        Z[:, :, in2] = np.matmul(local[:, None], G2s.transpose(0, 1, 3, 2)) + h2[:, None, None, :]
        scores, _ = _part_scores(part, Z.reshape(C1 * C2, -1, 3), s, field, tau, coverage=cov,
                                 occlusion=occ)
        scores = scores.reshape(C1, C2)
        c2d = np.stack(cand2)                                      # (C1, C2, 3)
        ang2 = np.arccos(np.clip(np.einsum("abi,ai->ab", c2d, d2c), -1, 1))
        ang2 = ang2 + depth_cost / max(turn_cost, 1e-9) * np.abs(c2d[..., 1] - d2c[:, None, 1])
        scores = scores + turn_cost * (ang1[:, None] + ang2)
        order = np.argsort(scores, axis=None)[:n_verify]
        picks = [(G1[c1], G2s[c1, c2]) for c1, c2 in zip(*np.unravel_index(order, scores.shape))
                 if not only_better or scores[c1, c2] < scores[0, 0] - 1e-6]
    else:
        sc, _ = _part_scores(part, Z1, s, field, tau, coverage=cov, occlusion=occ)
        sc = sc + turn_cost * ang1
        picks = [(G1[c1], None) for c1 in np.argsort(sc)[:n_verify]
                 if not only_better or sc[c1] < sc[0] - 1e-6]
    return picks


def _limb_search_setup(problem, tau_frac, max_edges, coverage, n_dir1, n_dir2):
    """``(tau, chains, parts, coverage grid, (first-bone, second-bone) directions)`` of a
    limb search (:func:`_search_parts`, :func:`_coverage_grid` at ``coverage`` × tau)."""
    tau = tau_frac * problem.H
    chains, parts, _ = _search_parts(problem, max_edges)
    grid = _coverage_grid(problem, tau, coverage * tau)
    return tau, chains, parts, grid, (fibonacci_sphere(n_dir1), fibonacci_sphere(n_dir2))


def search_limbs(problem, deltas, t, field, n_dir1=48, n_dir2=14, tau_frac=0.05,
                 two_sided=True, translate=True, turn_cost=0.5, passes=2, depth_cost=0.0,
                 rolls_deg=(-90, -60, -30, 0, 30, 60, 90), max_edges=400, visibility=True,
                 energy=None, n_verify=6, beam=0, coverage=1.0):
    """Improve the pose ``(deltas, t)`` limb by limb (see module doc). Returns new
    ``(deltas, t)``.

    visibility : a limb candidate's contour hidden behind the rest of the body (at the
        current pose) is left out of its score
    energy : None, or a callable ``(deltas, t) -> float`` (the fit's data energy): the
        search's ``n_verify`` best proposals per step are checked with it and the pose of
        least energy is kept — the current one included, so a step never makes it worse
    beam : 0 searches a limb's first two bones jointly (``n_dir1 × n_dir2`` candidates);
        else the first bone alone, then both below its ``beam`` best directions
    coverage : the coverage radius in units of tau: a drawing sample the rest of the body
        leaves farther than this is unexplained, and costs unless the candidate's contour
        passes about as near
    """
    from .mesh import skin, slot_transforms

    m, sk, s = problem.m, problem.sk, problem.s
    H = problem.H
    tau, chains, parts, grid, dirs = _limb_search_setup(problem, tau_frac, max_edges, coverage,
                                                        n_dir1, n_dir2)
    torso_part = _search_parts(problem, max_edges)[2]
    deltas = np.array(deltas, float)
    t = np.array(t, float)
    e_cur = None                     # energy of the current pose, once computed

    # Torso placement: 2D translation grid, two-sided score against all drawing samples.
    R, T, heads = slot_transforms(m, sk, deltas, t)
    posed = skin(m, R, T)
    if translate and len(torso_part.verts):
        Y = posed[torso_part.verts]
        h0 = heads[0]
        offs = np.linspace(-0.15, 0.15, 7) * H
        shifts = np.array([[du * s, 0.0, -dv * s] for du in offs for dv in offs])
        shift_cost = 2.0 * np.linalg.norm(shifts[:, [0, 2]], axis=1) / (s * tau)
        cands = []                                   # (score, roll, shift index)
        for roll in np.radians(np.asarray(rolls_deg, float)):
            G = axis_angle_to_matrix(np.array([0.0, roll, 0.0]))
            Yr = (Y - h0) @ G.T + h0
            sc, _ = _part_scores(torso_part, Yr[None] + shifts[:, None, :], s, field, tau,
                                 coverage=grid)
            sc = sc + shift_cost + turn_cost * abs(roll)
            cands += [(float(sc[i]), roll, int(i)) for i in np.argsort(sc)[:n_verify]]
        cands.sort(key=lambda c: c[0])

        def torso_pose(roll, i):
            d = turned_body(m, sk, deltas, np.array([0.0, roll, 0.0])) if roll != 0.0 else deltas
            return d, t + shifts[i]

        if energy is None:
            deltas, t = torso_pose(*cands[0][1:])
        else:
            proposals = [torso_pose(r, i) for _, r, i in cands[:n_verify]]
            (deltas, t), e_cur = least_energy([(deltas, t)] + proposals, energy, e_cur)
        R, T, heads = slot_transforms(m, sk, deltas, t)
        posed = skin(m, R, T)

    for ch in chains * passes:
        part = parts[ch[0]]
        if len(part.verts) == 0:
            continue
        picks = _chain_proposals(problem, part, ch, posed, heads, R, field, tau, grid, dirs,
                                 turn_cost, depth_cost, beam, n_verify, visibility, two_sided)
        k1, k2 = ch[0], (ch[1] if len(ch) >= 2 else None)
        if not picks:
            continue
        if energy is None:
            deltas = _turn_chain(m, sk, deltas, k1, k2, *picks[0])
        else:
            proposals = [(_turn_chain(m, sk, deltas, k1, k2, g1, g2), t) for g1, g2 in picks]
            (deltas, _), e_cur = least_energy([(deltas, t)] + proposals, energy, e_cur)
        R, T, heads = slot_transforms(m, sk, deltas, t)
        posed = skin(m, R, T)
    return deltas, t


def limb_proposals(problem, deltas, t, field, n_per_chain=4, n_dir1=48, n_dir2=14,
                   tau_frac=0.05, turn_cost=0.5, depth_cost=0.0, max_edges=100000,
                   visibility=True, beam=8, coverage=1.0):
    """``[deltas (B, 3, 3), ...]``: the pose ``(deltas, t)`` with one limb chain turned to
    each of the search's ``n_per_chain`` best proposals for it (:func:`search_limbs`'
    score at this pose, the other limbs as they are; arguments as there), chain by chain.
    Unchecked: for a caller that refits them (a proposal is often only near its basin)."""
    from .mesh import skin, slot_transforms

    m, sk = problem.m, problem.sk
    tau, chains, parts, grid, dirs = _limb_search_setup(problem, tau_frac, max_edges, coverage,
                                                        n_dir1, n_dir2)
    deltas = np.array(deltas, float)
    R, T, heads = slot_transforms(m, sk, deltas, t)
    posed = skin(m, R, T)
    out = []
    for ch in chains:
        part = parts[ch[0]]
        if len(part.verts) == 0:
            continue
        picks = _chain_proposals(problem, part, ch, posed, heads, R, field, tau, grid, dirs,
                                 turn_cost, depth_cost, beam, n_per_chain, visibility, True)
        k2 = ch[1] if len(ch) >= 2 else None
        out += [_turn_chain(m, sk, deltas, ch[0], k2, g1, g2) for g1, g2 in picks]
    return out


def search_limb_pairs(problem, deltas, t, field, pairs, energy, n_keep=4, n_dir1=48, n_dir2=14,
                      tau_frac=0.05, turn_cost=0.5, depth_cost=0.0, max_edges=100000,
                      visibility=True, beam=8, coverage=1.0):
    """Mirror-paired limbs searched together (the two limbs' strokes assigned jointly): each
    limb's ``n_keep`` best proposals are scored with *both* limbs left out of the rest of
    the body, so either may take strokes the other covers now, and every combination
    (each limb kept or moved) is checked with ``energy``; the least is kept, the current
    pose included. Returns ``(deltas, t)``.

    In the one-limb search a stroke the partner covers earns nothing (only drawing samples
    the rest of the body leaves unexplained count), so a limb is not drawn onto it; here
    both limbs are free at once.

    pairs : ``[(chain_a, chain_b), ...]`` (:func:`mirror_chain_pairs`); coverage as in
    :func:`search_limbs`"""
    from .mesh import skin, slot_transforms

    m, sk = problem.m, problem.sk
    tau, _, parts, grid, dirs = _limb_search_setup(problem, tau_frac, max_edges, coverage,
                                                   n_dir1, n_dir2)
    deltas = np.array(deltas, float)
    e_cur = None
    for ch_a, ch_b in pairs:
        part_a, part_b = parts[ch_a[0]], parts[ch_b[0]]
        if len(part_a.verts) == 0 or len(part_b.verts) == 0:
            continue
        R, T, heads = slot_transforms(m, sk, deltas, t)
        posed = skin(m, R, T)
        picks = [[None] + _chain_proposals(problem, part, ch, posed, heads, R, field, tau, grid,
                                           dirs, turn_cost, depth_cost, beam, n_keep,
                                           visibility, True, free=other)
                 for part, ch, other in ((part_a, ch_a, part_b), (part_b, ch_b, part_a))]
        poses = [(deltas, t)]
        for pa in picks[0]:
            for pb in picks[1]:
                if pa is None and pb is None:
                    continue
                d = deltas
                for ch, pk in ((ch_a, pa), (ch_b, pb)):
                    if pk is not None:
                        d = _turn_chain(m, sk, d, ch[0], ch[1] if len(ch) >= 2 else None, *pk)
                poses.append((d, t))
        (deltas, t), e_cur = least_energy(poses, energy, e_cur)
    return deltas, t


def mirror_chain_pairs(model, skeleton):
    """Pairs of limb chains ``(chain_a, chain_b)`` (lists of slots) whose first bones are
    left/right partners (``skeleton.mirror``); slot ``chain_a[i]`` mirrors ``chain_b[i]``."""
    chains, _ = limb_chains(model)
    first = {int(model.posing_bones[ch[0]]): ch for ch in chains}
    pairs = []
    for b, ch in first.items():
        partner = int(skeleton.mirror[b]) if skeleton.mirror is not None else -1
        other = first.get(partner)
        if other is not None and b < partner and len(other) == len(ch):
            pairs.append((ch, other))
    return pairs


def swapped_limbs(model, skeleton, deltas, pairs):
    """Deltas with every pair's chains trading their bone directions: each bone of chain a
    turns (smallest rotation) to point where its partner in chain b points, and back.

    Left/right swaps keep much of the silhouette (crossed legs, an arm seen through the
    other's place): the fit's own energy decides between them (with visibility)."""
    pb = model.posing_bones
    rest = skeleton.rest_segments()
    new = np.array(deltas, float)
    for ch_a, ch_b in pairs:
        for ka, kb in zip(ch_a, ch_b):
            a, b = pb[ka], pb[kb]
            da, db = deltas[a] @ rest[a], deltas[b] @ rest[b]
            new[a] = rotation_between(da, db) @ deltas[a]
            new[b] = rotation_between(db, da) @ deltas[b]
    return propagate_deltas(skeleton, new)


def mid_plane_normal(model, skeleton, pairs) -> np.ndarray:
    """``(3,)`` unit normal of the character's left/right mid-plane in its rest pose: the
    mean offset between the rest heads of each pair's first bones (:func:`mirror_chain_pairs`),
    each taken in the sense of the first pair's (a pair lists the lower bone index first,
    which is the left limb of one pair and the right of another)."""
    pb = model.posing_bones
    heads = skeleton.rest_heads
    offsets = [heads[pb[a[0]]] - heads[pb[b[0]]] for a, b in pairs]
    side = np.sum([o if o @ offsets[0] >= 0 else -o for o in offsets], axis=0)
    return side / max(np.linalg.norm(side), 1e-12)


def mirrored_limb_copies(model, skeleton, deltas, pairs):
    """``[deltas, ...]``: for each pair ``(chain_a, chain_b)`` of :func:`mirror_chain_pairs`,
    the pose with chain b bent as chain a, mirrored, and the one with a bent as b. Each
    bone of the copied chain takes its partner's rotation relative to the parent,
    reflected through the character's mid-plane (the rest heads' left/right plane), so a
    symmetric pose is exactly symmetric; the bones below the chain keep theirs."""
    if not pairs:
        return []
    pb = model.posing_bones
    n = mid_plane_normal(model, skeleton, pairs)
    reflect = np.eye(3) - 2.0 * np.outer(n, n)
    out = []
    for ch_a, ch_b in pairs:
        for src, dst in ((ch_a, ch_b), (ch_b, ch_a)):
            new = np.array(deltas, float)
            for ks, kd in zip(src, dst):
                bs, bd = pb[ks], pb[kd]
                local = deltas[skeleton.parents[bs]].T @ deltas[bs]
                new[bd] = new[skeleton.parents[bd]] @ reflect @ local @ reflect
            out.append(propagate_deltas(skeleton, new))
    return out


def exchanged_limbs(model, skeleton, deltas, pairs):
    """Deltas with every pair's chains trading places: each bone of chain a turns (smallest
    rotation, the bones below it following) to point from its posed head at the posed end
    of its partner in chain b, top down, and b likewise at a's (both from ``deltas``).

    Unlike :func:`swapped_limbs` (the partners trade directions, so each limb keeps its own
    side), the limbs cross over to each other's joints: seen from the side the hips almost
    coincide in the picture, so two legs can exchange their strokes with the silhouette kept
    and only the occlusions (which leg is nearer) tell them apart."""
    pb = model.posing_bones
    seg = skeleton.rest_segments()
    zero = np.zeros(3)
    h0, _ = forward_kinematics(skeleton, deltas, zero)
    new = propagate_deltas(skeleton, np.array(deltas, float))
    for ch_a, ch_b in pairs:
        for ch, other in ((ch_a, ch_b), (ch_b, ch_a)):
            goals = _segment_ends(model, seg, deltas, h0, other)
            for k, goal in zip(ch, goals):
                b = pb[k]
                heads, _ = forward_kinematics(skeleton, new, zero)
                want = goal - heads[b]
                if np.linalg.norm(want) < 1e-9:
                    continue
                new = _turn_chain(model, skeleton, new, k, None,
                                  rotation_between(new[b] @ seg[b], want), None)
    return new


def _segment_ends(model, seg, deltas, heads, chain):
    """``(n, 3)``: where each bone of ``chain`` (slots) ends, its posed head plus its rest
    segment ``seg (B, 3)`` (:meth:`Skeleton.rest_segments`) turned by its delta."""
    return np.array([heads[b] + deltas[b] @ seg[b] for b in model.posing_bones[list(chain)]])


def limb_crossing(model, skeleton, deltas, pair) -> float:
    """How far a pair's limbs cross over each other: the sum, over the chains' joints (the
    ends of their bones), of how far limb a's joint lies past limb b's along the left-right
    axis the parent carries (rest: from b's first head to a's), in a's chain lengths; 0 when
    no joint crosses.

    On the benchmark's 31 clean poses it is 0 for all 62 pairs of arms and legs (the Fox's
    included); a fit whose legs took each other's strokes has it above 0."""
    pb, ps = model.posing_bones, model.parent_slot
    ch_a, ch_b = pair
    seg = skeleton.rest_segments()
    heads, _ = forward_kinematics(skeleton, deltas, np.zeros(3))
    a0, b0 = pb[ch_a[0]], pb[ch_b[0]]
    axis = skeleton.rest_heads[a0] - skeleton.rest_heads[b0]
    if ps[ch_a[0]] >= 0:
        axis = deltas[pb[ps[ch_a[0]]]] @ axis
    axis = axis / max(np.linalg.norm(axis), 1e-12)
    sep = (_segment_ends(model, seg, deltas, heads, ch_a)
           - _segment_ends(model, seg, deltas, heads, ch_b)) @ axis
    length = sum(np.linalg.norm(seg[pb[k]]) for k in ch_a)
    return float(np.maximum(-sep, 0.0).sum() / max(length, 1e-12))


def grafted_limbs(model, skeleton, deltas, donor, chains):
    """Deltas with each limb of ``chains`` (the subtree of its first slot) posed as in
    ``donor`` relative to the limb's parent slot: ``new_b = Δ_parent · donor_parentᵀ ·
    donor_b`` (chains parents first).

    Fits from different starts often get different limbs right; moving limbs over from
    another fit (checked with the energy) recombines them."""
    pb = model.posing_bones
    new = np.array(deltas, float)
    for chain in chains:
        par = pb[model.parent_slot[chain[0]]]
        rel = new[par] @ donor[par].T
        for k in subtree_slots(model, chain[0]):
            new[pb[k]] = rel @ donor[pb[k]]
    return propagate_deltas(skeleton, new)


def limb_directions(model, skeleton, deltas, chain):
    """(n, 3) unit directions of the posing bones below ``chain[0]`` (view frame)."""
    pb = model.posing_bones[subtree_slots(model, chain[0])]
    rest = skeleton.rest_segments()[pb]
    d = np.einsum("bij,bj->bi", deltas[pb], rest)
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)


def depth_flipped_limb(model, skeleton, deltas, chain):
    """Deltas with one limb chain mirrored through the picture plane: every bone of the
    chain turns (smallest rotation) from direction ``(x, y, z)`` to ``(x, −y, z)``.

    An orthographic silhouette hardly tells whether a limb points toward the viewer or
    away; what the limb hides (or what hides it) does, so the fit's energy with visibility
    decides between the two."""
    pb = model.posing_bones
    rest = skeleton.rest_segments()
    new = np.array(deltas, float)
    flip = np.array([1.0, -1.0, 1.0])
    for k in chain:
        b = pb[k]
        u = deltas[b] @ rest[b]
        if abs(u[1]) > 1e-6 * np.linalg.norm(u):
            new[b] = rotation_between(u, u * flip) @ deltas[b]
    return propagate_deltas(skeleton, new)
