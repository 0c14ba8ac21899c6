"""Stand-in for ByteTrack's yolox/tracker/kalman_filter.py: 8-state xyah KF (official noise formulas)."""
from standin_core import LinearKF


class KalmanFilter(LinearKF):
    def __init__(self):
        super().__init__("xyah")
