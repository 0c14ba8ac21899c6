"""Bundled evaluation data (MOT17 halves, UAVDT and DanceTrack subsets), installed as package data; see README.md."""
