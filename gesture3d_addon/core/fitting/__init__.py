"""Optional refinement stage: fit the posed skinned mesh's occluding contours to the
drawing (analysis by synthesis), starting from one or more initial poses.

Pure numpy/scipy; see :mod:`.fit` for the energy and :mod:`.mesh` for skinning and
contours.
"""
from .fit import FitAhead, FitOptions, FitResult, fit_pose_to_drawing, search_starts, skin_model_for
from .starts import DEFAULT_YAWS_DEG, bind_starts, pose_start, starts_from_pose_result
from .mesh import SkinModel, build_skin_model, contour_edges, contour_samples, skin, slot_transforms

__all__ = ["FitAhead", "search_starts", "bind_starts", "pose_start", "starts_from_pose_result", "DEFAULT_YAWS_DEG", "FitOptions", "FitResult", "fit_pose_to_drawing", "skin_model_for", "SkinModel",
           "build_skin_model", "contour_edges", "contour_samples", "skin", "slot_transforms"]
