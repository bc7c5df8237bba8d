"""Limbs the drawing does not show: put back at their bind bend instead of hidden.

A drawing may leave a part out (lower legs under grass or cut off by the frame, a forearm
behind a prop: the benchmark's ``occluded`` drawings, the paper's Fig. 19). The contour
fit then hides the undrawn part (a leg folded up behind the body, a forearm pointed at the
viewer), because any visible outline of it lies on empty paper and costs model → drawing
energy. Nothing in the drawing says where such a part is; the paper's answer for joints
without contour evidence (grid candidates at cost 1, §5) is to leave them to the prior,
and viewers complete hidden parts with the simplest interpretation (§3): the bind pose's
bend. So, as the fit's last step, a limb — or the limb below its first bone — that
*explains no strokes* goes back to its bind bend relative to its parent.

"Explains no strokes": few drawing samples have their nearest model sample on the part
within ``2 σ`` (its *support*), compared to how much outline the part shows once put back
(``support_ratio`` × its visible contour length in sample steps). Two more checks keep it a
guess the drawing does not contradict: the drawing → model energy may rise by less than
``max_drawing_rise`` (no stroke loses its explanation), and the whole energy by less than
``max_energy_rise`` (a restored part may not put much outline on empty paper: a limb
hidden behind the body on purpose — CesiumMan's far arm in a three-quarter view — comes
back as a long arm sticking out, and stays hidden).
"""
from __future__ import annotations

import numpy as np

from .hinges import straightened_stubs
from .search import limb_chains, subtree_slots


def part_slots(model, k: int) -> np.ndarray:
    """``(S,) int`` posing slot ``k`` and every slot below it."""
    return np.unique(np.concatenate([[k], subtree_slots(model, k)])).astype(np.int64)


def sample_slots(model, ev) -> np.ndarray:
    """``(M,) int`` the posing slot that moves each model contour sample of ``ev`` most
    (the dominant skin weight of its edge's first vertex)."""
    return np.argmax(model.weights[ev["va"], :model.n_slots], axis=1)


def part_support(problem, ev, slots, sigma: float):
    """``(support, visible_steps)`` of the part made of posing ``slots`` at the evaluated
    pose ``ev`` (:meth:`~.fit._Problem.evaluate`): how many drawing samples have their
    nearest compatible model sample on the part within ``2 sigma`` (H units), and the
    part's visible contour length in drawing sample steps."""
    on_part = np.isin(sample_slots(problem.m, ev), slots)
    j, _, rn, rt = ev["dm"]
    close = (rn ** 2 + rt ** 2) < (2.0 * sigma) ** 2
    support = int(np.count_nonzero(on_part[j] & close))
    visible = float(ev["w"][on_part].sum()) / problem.step
    return support, visible


def restore_undrawn_limbs(problem, deltas, t, *, support_ratio=0.2, max_drawing_rise=0.01,
                          max_energy_rise=0.08):
    """``(deltas (B, 3, 3), energy, restored)``: each limb chain's whole limb, else the limb
    below its first bone, put back at its bind bend to the parent
    (:func:`~.hinges.straightened_stubs`) when it explains no strokes (module docstring);
    ``restored`` the posing slots each restored part starts at; ``energy`` the data energy
    at ``sigma_eval`` plus the hinge term of the returned pose.

    problem : :class:`~.fit._Problem`; deltas (B, 3, 3) world-frame bone rotations;
    t (3,) root translation. Chains are taken in :func:`~.search.limb_chains` order, each
    seen at the pose the earlier ones left."""
    sigma = problem.o.sigma_eval
    drawing_term = problem.drawing_term
    d = np.asarray(deltas, float)
    ev, energy = problem.checked_energy(d, t)
    restored = []
    if ev is None:
        return d, energy, restored
    for chain in limb_chains(problem.m)[0]:
        for i in range(min(2, len(chain))):
            k = int(chain[i])
            slots = part_slots(problem.m, k)
            support, _ = part_support(problem, ev, slots, sigma)
            d2 = straightened_stubs(problem.m, problem.sk, d, chain[i:])
            ev2, energy2 = problem.checked_energy(d2, t)
            if ev2 is None:
                continue
            _, visible2 = part_support(problem, ev2, slots, sigma)
            if (visible2 > 0 and support <= support_ratio * visible2
                    and drawing_term(ev2, sigma) < drawing_term(ev, sigma) + max_drawing_rise
                    and energy2 < energy + max_energy_rise):
                d, ev, energy = d2, ev2, energy2
                restored.append(k)
                break
    return d, energy, restored
