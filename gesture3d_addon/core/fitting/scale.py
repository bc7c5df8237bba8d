"""The drawing's scale from quick mesh fits, for ``--scale auto``.

The box estimate (:func:`..pipeline.estimate_scale`: the drawing's larger side against the
bind pose's) is off wherever the pose or the view changes the figure's box: on the
benchmark's 31 clean drawings it is 0.56–0.71 of the true scale for the Fox seen from the
side (its front-view box is not its side view) and 0.96–1.24 for the humanoids (a crouch, a
raised arm). The mesh fit is lost beyond a few percent: posed at the box estimate, 9 of the
31 pass against 22 at the true scale. So ``auto`` tries the scale: a quick fit of the bind
pose turned three ways (no limb search, no hops: 10 Levenberg–Marquardt iterations) at each
of a ladder of factors of the box estimate, and the factor whose fit ends lowest, refined by
a parabola through it and its neighbours, wins (the energy is in units of the drawing's
diagonal, the same at every scale). On those 31 drawings it gives 0.82–1.01 of the truth
for the Fox and 0.90–1.07 for the humanoids (scripts/benchmark.py --scale-auto).

Then the pipeline fits the drawing at the probed scale and tries the scale again about
the pose it reached (:func:`refine_scale`: the same quick fit, from that pose, at factors
±15% of the probed scale): a median 0.7% from the truth where the probe is 2.2% (p90 5.9%
against 11%), and the drawing is solved again at it (``pipeline._solve_at_found_scale``).
"""
from __future__ import annotations

import numpy as np

from . import fit as _fit
from .fit import FitOptions, fit_pose_to_drawing, skin_model_for
from .starts import bind_starts
from .workers import ForkedCalls

#: factors of the box estimate tried (a ladder, equal steps of log factor)
PROBE_FACTORS = tuple(float(f) for f in np.exp(np.linspace(np.log(0.55), np.log(1.8), 9)))
#: the bind pose's turns about the vertical, degrees
PROBE_YAWS_DEG = (-40.0, 0.0, 40.0)
#: Levenberg–Marquardt iterations of each quick fit
PROBE_ITERATIONS = 10
#: factors of the probed scale tried about the pose fitted there (equal log steps, ±15%)
REFINE_FACTORS = tuple(float(f) for f in np.exp(np.linspace(np.log(0.85), np.log(1 / 0.85), 9)))


def probe_options(iterations: int = PROBE_ITERATIONS) -> FitOptions:
    """:class:`FitOptions` of a quick fit: the LM alone, from the starts as given."""
    return FitOptions(search="none", hop_rounds=0, coverage_moves=0, mirror_copies=0,
                      turn_moves=0, last_move_rounds=0, iterations=int(iterations),
                      coarse_iterations=int(iterations), keep_starts=1, undrawn_support=-1.0,
                      cross_grafts=False, stub_tolerance=-1.0)


def probe_energy(skeleton, graph, drawing, scale: float, yaws_deg=PROBE_YAWS_DEG,
                 iterations: int = PROBE_ITERATIONS) -> float:
    """The final energy of a quick fit at ``scale`` from the bind pose turned by each of
    ``yaws_deg``, its skin's box centred on the drawing's."""
    starts = bind_starts(skeleton, graph, drawing, scale, tuple(yaws_deg), centre="skin")
    fit = fit_pose_to_drawing(skeleton, graph, drawing, scale, starts,
                              options=probe_options(iterations), workers=1)
    return float(fit.energy)


def best_factor(factors, energies) -> float:
    """The factor of least energy, moved to the vertex of the parabola through it and its
    two neighbours in log factor (by at most half a step; the ladder's ends as they are).

    factors : (K,) float, equal steps of log factor, increasing; energies : (K,) float."""
    f = np.asarray(factors, float)
    e = np.asarray(energies, float)
    if f.ndim != 1 or f.shape != e.shape or len(f) == 0:
        raise ValueError("factors and energies must be two (K,) arrays, K >= 1")
    i = int(np.argmin(e))
    if not 0 < i < len(f) - 1 or not np.all(np.isfinite(e[i - 1:i + 2])):
        return float(f[i])
    y0, y1, y2 = e[i - 1:i + 2]
    curvature = y0 - 2.0 * y1 + y2
    shift = 0.5 * (y0 - y2) / curvature if curvature > 0 else 0.0
    step = np.log(f[i + 1]) - np.log(f[i])
    return float(np.exp(np.log(f[i]) + np.clip(shift, -0.5, 0.5) * step))


def _ladder(skeleton, scale: float, factors, energy_at, workers) -> tuple:
    """``(scale × best factor, energies (K,))`` of ``energy_at(scale × f)`` over ``factors``;
    with ``workers`` > 1 (None: the fit's default) the second half of the ladder runs on a
    forked child while this process does the first (the same values: each fit is a function
    of its arguments)."""
    if not len(skeleton.triangles):
        raise ValueError("the scale ladder needs a skinned mesh")
    scales = [float(scale) * float(f) for f in factors]
    n_workers = _fit.FIT_WORKERS if workers is None else int(workers)
    skin_model_for(skeleton)    # built before the fork: the child inherits it
    split = len(scales) // 2 if n_workers > 1 else len(scales)
    later = [(lambda s=s: energy_at(s)) for s in scales[split:]]
    with ForkedCalls(later, fork=n_workers > 1) as child:
        energies = [energy_at(s) for s in scales[:split]]
        energies += [child.result(i) for i in range(len(later))]
    energies = np.asarray(energies, float)
    return float(scale) * best_factor(factors, energies), energies


def probe_scale(skeleton, graph, drawing, scale: float, factors=PROBE_FACTORS,
                yaws_deg=PROBE_YAWS_DEG, iterations: int = PROBE_ITERATIONS, workers=None):
    """``(scale × best factor, energies (K,))``: the scale of ``drawing`` (world units per
    SVG unit) whose quick fit (:func:`probe_energy`) ends lowest among ``scale × factors``.

    scale : the box estimate; factors : (K,) increasing, equal log steps; workers: see
    :func:`_ladder`."""
    return _ladder(skeleton, scale, factors,
                   lambda s: probe_energy(skeleton, graph, drawing, s, yaws_deg, iterations), workers)


def root_kept_translation(skeleton, root_translation, factor: float) -> np.ndarray:
    """``(3,)``: the root translation that draws the root's head where ``root_translation``
    did at offset 0 once the scale is ``factor`` times larger (its x and z, the drawing's
    axes, times ``factor``; its depth as it is)."""
    root = int(np.flatnonzero(np.asarray(skeleton.parents) < 0)[0])
    head = np.asarray(skeleton.rest_heads[root], float) + np.asarray(root_translation, float)
    return head * np.array([factor, 1.0, factor]) - np.asarray(skeleton.rest_heads[root], float)


def refit_energy(skeleton, graph, drawing, scale: float, factor: float, deltas, root_translation,
                 iterations: int = PROBE_ITERATIONS) -> float:
    """The final energy of a quick fit at ``scale × factor`` from a pose fitted at ``scale``
    (``deltas (B, 3, 3)``, ``root_translation (3,)`` at offset 0), shrunk or grown about its
    root so that the root stays where it is drawn: the root's head ``rest_head + t`` (view
    frame, where the rig stands) goes to ``factor ×`` it across the view."""
    t = root_kept_translation(skeleton, root_translation, factor)
    fit = fit_pose_to_drawing(skeleton, graph, drawing, scale * factor, [(deltas, t)],
                              options=probe_options(iterations), workers=1)
    return float(fit.energy)


def refine_scale(skeleton, graph, drawing, scale: float, deltas, root_translation,
                 factors=REFINE_FACTORS, iterations: int = PROBE_ITERATIONS, workers=None):
    """``(scale × best factor, energies (K,))``: the scale about ``scale`` at which the pose
    fitted there (``deltas (B, 3, 3)``, ``root_translation (3,)``, offset 0), refitted
    quickly (:func:`refit_energy`), ends lowest. Closer than :func:`probe_scale`, whose quick
    fits start from the bind pose: on the benchmark's 31 clean drawings the probe's scale is
    a median 2.2% from the truth (p90 11%, 14 within 2%), this one's 0.7% (p90 5.9%, 22
    within 2%)."""
    return _ladder(skeleton, scale, factors,
                   lambda s: refit_energy(skeleton, graph, drawing, scale, s / scale, deltas,
                                          root_translation, iterations), workers)
