# Search space of the SocialTrack+ study on a host that compensates camera motion (boxmot BoT-SORT with BoT-SORT's
# MOT17 camera-motion files; `socialtrack tune --dataset mot17 --tracker botsort --config <the ByteTrack study's
# best.yaml> --aggregate worst --space <this>`): only the camera-aware settings, which act on such hosts alone, so
# the ByteTrack study's choices stay as they are.
fixed: {}
params:
  vackf_accel_with_cmc: {type: bool, note: "false = VACKF linear (9-state) on camera-motion hosts"}
  stmp_with_cmc: {type: bool, note: "false = STMP off on camera-motion hosts"}
  lost_velocity_decay_with_cmc: {type: float, low: 0.85, high: 1.0, unit: "per frame (1 = off)"}
