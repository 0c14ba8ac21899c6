"""MOTChallenge / UAVDT text I/O and the half-split rule."""
from socialtrack_plugins.data.mot import (
    MOT17_VAL_SEQUENCES,
    SeqInfo,
    iter_frames,
    read_detections,
    read_gmc,
    read_gt,
    read_seqinfo,
    split_half,
    to_tracker_input,
    val_half_offset,
    write_results,
)

__all__ = [
    "MOT17_VAL_SEQUENCES",
    "SeqInfo",
    "iter_frames",
    "read_detections",
    "read_gmc",
    "read_gt",
    "read_seqinfo",
    "split_half",
    "to_tracker_input",
    "val_half_offset",
    "write_results",
]
