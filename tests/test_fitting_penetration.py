"""Limbs through the torso (penetration.py, FitOptions.penetration_weight): the torso's
cylinders, how deep limb points go into them, and the charge in the checked energy."""
import numpy as np

from conftest import posed_from_bind
from gesture3d_addon.core.fitting import FitOptions, fit as F
from gesture3d_addon.core.fitting.mesh import render_contour_drawing
from gesture3d_addon.core.fitting.penetration import limb_penetration, posed_heads, torso_cylinders

SCALE = 0.005


def _knight_cylinders(sk, model):
    cyl = torso_cylinders(model, sk)
    names = [sk.bone_names[model.posing_bones[k]] for k in cyl.cylinder_slots]
    return cyl, names


def _deepest(sk, model, cyl, deltas):
    """``(depth, limb point's slot names, cylinder's slot name)`` of the deepest point."""
    depth = limb_penetration(cyl, posed_heads(model, sk, deltas, np.zeros(3)))
    i, j = np.unravel_index(np.argmax(depth), depth.shape)
    name = lambda k: sk.bone_names[model.posing_bones[k]]   # noqa: E731
    return (float(depth[i, j]), tuple(name(k) for k in cyl.point_slots[i]),
            name(cyl.cylinder_slots[j]))


def test_the_torso_is_the_slots_in_no_limb_and_the_bind_pose_is_free(knight_rig):
    sk, g, model = knight_rig
    cyl, names = _knight_cylinders(sk, model)
    assert names == ["hips", "spine", "chest"]
    # the Knight's trunk is about 0.2-0.35 world units thick (its bind mesh)
    assert np.all((cyl.radii > 0.15) & (cyl.radii < 0.4)), cyl.radii
    # every limb joint below the shoulders and hips, and every limb bone's midpoint
    arm, leg = 2 * 3, 2 * 3                          # (upperarm, lowerarm, wrist), ...
    assert len(cyl.point_slots) == 2 * (arm + leg)
    assert _deepest(sk, model, cyl, posed_from_bind(sk, {}))[0] == 0.0


def test_an_arm_swung_through_the_chest_is_deep_and_one_beside_the_body_is_not(knight_rig):
    sk, g, model = knight_rig
    cyl, _ = _knight_cylinders(sk, model)
    # the right arm swung across the body through the chest (half a turn about the view-up axis)
    through = posed_from_bind(sk, {"upperarm.r": [0.0, 0.0, np.pi]})
    depth, point, cylinder = _deepest(sk, model, cyl, through)
    assert depth > 0.8 and point == ("lowerarm.r", "lowerarm.r") and cylinder == "chest"
    # swung toward or away from the viewer, or raised: outside the trunk
    for turn in ([0.0, 0.0, np.radians(90.0)], [0.0, 0.0, np.radians(-90.0)],
                 [0.0, np.radians(80.0), 0.0]):
        assert _deepest(sk, model, cyl, posed_from_bind(sk, {"upperarm.r": turn}))[0] == 0.0


def test_the_checked_energy_charges_the_depth_beyond_the_dead_zone(knight_rig):
    sk, g, model = knight_rig
    through = posed_from_bind(sk, {"upperarm.r": [0.0, 0.0, np.pi]})
    beside = posed_from_bind(sk, {"upperarm.r": [0.0, 0.0, np.radians(90.0)]})
    drawing = render_contour_drawing(sk, beside, np.zeros(3), SCALE)
    t = np.zeros(3)
    plain = F._Problem(sk, model, drawing, SCALE, FitOptions())
    charged = F._Problem(sk, model, drawing, SCALE,
                         FitOptions(penetration_weight=0.3, penetration_dead=0.1))
    assert plain.cylinders is None and plain.penetration_energy(through, t) == 0.0
    depth = limb_penetration(charged.cylinders, posed_heads(model, sk, through, t))
    expected = 0.3 * np.sum(np.maximum(0.0, depth - 0.1) ** 2)
    assert expected > 0.1
    assert np.isclose(charged.energy_at(through, t) - plain.energy_at(through, t), expected)
    # a pose with no limb in the trunk costs the same either way
    assert charged.energy_at(beside, t) == plain.energy_at(beside, t)
