"""Dev: where does the limb search rank the true direction of a limb the fit got wrong?

For every drawing with a saved fit (``dev_fitting_eval.py --save DIR``), each limb chain
whose first two bones are more than ``--tol`` degrees off the ground truth's (from the
case's joints, ``dev_fitting_eval.truth_start``) is searched again at the fit's pose, as
the basin hops search it, and every candidate is ranked by the search's score
(``search._chain_proposals``, all candidates). Reported: the best rank of a candidate
whose two bones are both within ``--tol`` of the truth, per coverage radius
(``--coverage``, × tau) and beam (``--beam``, 0: both bones jointly), and how many the
search then checks with the energy (``FitOptions.search_verify``). A limb whose true
direction ranks far down is one the search cannot propose, whatever the energy says.

Seconds per drawing instead of a whole fit: a quick measure of a change to the score.

    .venv/bin/python scripts/dev_fitting_eval.py --pert clean --starts pipeline+bind \\
        --yaws=-40,0,40 --restart skin --restart-yaws=-50,-10,30 --save /tmp/fits
    .venv/bin/python scripts/dev_fit_proposals.py --fits /tmp/fits [--coverage 1,0.33]
        [--beam 8,0] [--tol 30] [--filter knight] [--set benchmark|holdout]

Measured 2026-12-17 (session 19) at the benchmark's fits of the clean 31 (b9094da): see
the session-19 section of ``dev_fitting_eval.py``; at coverage 1 the true arms of
knight_use_item, mage_interact, mage_use_item and barbarian_interact rank 416th-662nd of
735 (beam 0) and are not among the beam-8 candidates at all.
"""
import argparse
import glob
import json
import os
import pickle

import numpy as np

from dev_fitting_common import _set_dir, load_character
from dev_fitting_eval import truth_start
from gesture3d_addon.core.fitting import FitOptions
from gesture3d_addon.core.fitting import search as S
from gesture3d_addon.core.fitting.fit import _Problem, skin_model_for
from gesture3d_addon.core.fitting.mesh import skin, slot_transforms
from gesture3d_addon.core.svg_reader import read_svg


def direction_errors(model, sk, deltas, truth, chain):
    """(2,) degrees between the first two bones' directions of ``chain`` in two poses."""
    a = S.limb_directions(model, sk, deltas, chain)[:2]
    b = S.limb_directions(model, sk, truth, chain)[:2]
    return np.degrees(np.arccos(np.clip((a * b).sum(axis=1), -1, 1)))


def candidate_ranks(problem, deltas, t, truth, chain, field, coverage, beam, tol, opts):
    """``(best rank or None, candidates)``: where the search's score puts the first
    candidate within ``tol`` of ``truth`` for ``chain`` at the pose ``(deltas, t)``."""
    m, sk = problem.m, problem.sk
    tau, _, parts, grid, dirs = S._limb_search_setup(problem, 0.05, opts.search_max_edges,
                                                     coverage, *opts.search_dirs)
    R, T, heads = slot_transforms(m, sk, deltas, t)
    posed = skin(m, R, T)
    picks = S._chain_proposals(problem, parts[chain[0]], chain, posed, heads, R, field, tau,
                               grid, dirs, opts.search_turn_cost, opts.search_depth_cost,
                               beam, 10 ** 6, opts.search_visibility, True, only_better=False)
    k2 = chain[1] if len(chain) >= 2 else None
    for rank, (g1, g2) in enumerate(picks):
        moved = S._turn_chain(m, sk, deltas, chain[0], k2, g1, g2)
        if direction_errors(m, sk, moved, truth, chain).max() < tol:
            return rank, len(picks)
    return None, len(picks)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fits", required=True)
    ap.add_argument("--coverage", default="1,0.33")
    ap.add_argument("--beam", default=f"{FitOptions().search_beam},0")
    ap.add_argument("--tol", type=float, default=30.0)
    ap.add_argument("--filter", default="")
    ap.add_argument("--set", default="benchmark", choices=("benchmark", "holdout"))
    a = ap.parse_args()
    coverages = [float(x) for x in a.coverage.split(",")]
    beams = [int(x) for x in a.beam.split(",")]
    opts = FitOptions()
    cases_dir = os.path.join(_set_dir(a.set), "cases")
    ranks = {(c, b): [] for c in coverages for b in beams}
    for path in sorted(glob.glob(os.path.join(a.fits, "*.pkl"))):
        name = os.path.basename(path)[:-4]
        case = os.path.join(cases_dir, name + ".json")
        if a.filter not in name or not os.path.exists(case):
            continue
        c = json.load(open(case))
        sk, g = load_character(os.path.normpath(os.path.join(cases_dir, c["character"])))
        fit = pickle.load(open(path, "rb"))
        truth, _ = truth_start(sk, c)
        drawing = read_svg(case[:-5] + ".svg")
        model = skin_model_for(sk)
        problem = _Problem(sk, model, drawing, c["scale"], opts)
        field = S.DistanceField(drawing)
        for chain in S.limb_chains(model)[0]:
            err = direction_errors(model, sk, fit["deltas"], truth, chain)
            if err.max() < a.tol:
                continue
            cells = []
            for cov in coverages:
                for beam in beams:
                    r, n = candidate_ranks(problem, fit["deltas"], fit["t"], truth, chain, field,
                                           cov, beam, a.tol, opts)
                    ranks[(cov, beam)].append(r)
                    cells.append(f"cov {cov:g} beam {beam}: {'-' if r is None else r}/{n}")
            print(f"{name:36s} {sk.bone_names[model.posing_bones[chain[0]]]:24s} off "
                  f"{err.round(0)}  " + "  ".join(cells))
    print(f"\nlimbs off by more than {a.tol:g} deg: {len(next(iter(ranks.values())))}; the search "
          f"checks its best {opts.search_verify} with the energy")
    for (cov, beam), rs in ranks.items():
        found = [r for r in rs if r is not None]
        within = sum(r < opts.search_verify for r in found)
        print(f"coverage {cov:g} x tau, beam {beam}: a true candidate among them for {len(found)}, "
              f"within the checked {opts.search_verify} for {within}, median rank "
              f"{np.median(found) if found else float('nan'):.0f}")


if __name__ == "__main__":
    main()
