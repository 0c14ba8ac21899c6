"""Stand-in for BoT-SORT's tracker/kalman_filter.py: 8-state xywh KF (official noise formulas)."""
from standin_core import LinearKF


class KalmanFilter(LinearKF):
    def __init__(self):
        super().__init__("xywh")
