"""Stand-in for BoT-SORT's tracker/matching.py (the functions bot_sort uses)."""
from standin_core import bbox_ious, fuse_score, iou_distance, linear_assignment  # noqa: F401
