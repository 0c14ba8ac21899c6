"""Stand-in for ByteTrack's yolox/tracker/matching.py (the functions byte_tracker uses)."""
from standin_core import bbox_ious, fuse_score, iou_distance, linear_assignment  # noqa: F401
