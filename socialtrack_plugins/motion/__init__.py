"""Motion models: the batched cubature rule, VACKF (paper §3.C, Eq. 3-6) and camera-motion compensation."""
from socialtrack_plugins.motion.cubature import (
    cubature_measurement_update,
    cubature_points,
    cubature_time_update,
    cubature_transform,
    linear_measurement_update,
    robust_cholesky,
)
from socialtrack_plugins.motion.cmc import aabb_camera_motion, camera_motion, normalise_warp, warp_tracks
from socialtrack_plugins.motion.vackf import VACKF

__all__ = [
    "VACKF",
    "aabb_camera_motion",
    "camera_motion",
    "normalise_warp",
    "warp_tracks",
    "cubature_points",
    "cubature_transform",
    "cubature_time_update",
    "cubature_measurement_update",
    "linear_measurement_update",
    "robust_cholesky",
]
