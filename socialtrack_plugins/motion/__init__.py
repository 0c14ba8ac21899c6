"""Motion models: the batched cubature rule and VACKF (paper §3.C, Eq. 3-6)."""
from socialtrack_plugins.motion.cubature import (
    cubature_measurement_update,
    cubature_points,
    cubature_time_update,
    cubature_transform,
    linear_measurement_update,
    robust_cholesky,
)
from socialtrack_plugins.motion.vackf import VACKF, camera_motion

__all__ = [
    "VACKF",
    "camera_motion",
    "cubature_points",
    "cubature_transform",
    "cubature_time_update",
    "cubature_measurement_update",
    "linear_measurement_update",
    "robust_cholesky",
]
