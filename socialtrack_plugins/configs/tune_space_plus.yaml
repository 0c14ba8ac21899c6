# Search space of the SocialTrack+ study (`socialtrack tune --config plus --space <this file>`): the continuous
# settings of the plus preset's parts around the values the training-data screens found (docs/plus.md).
# The base config (trial 0) is the `plus` preset; its structural choices stay fixed here. (The first study also
# searched the group compensation's gates; that option is removed: docs/findings.md.)
fixed:
  vackf: true
  gmcs: false
  stmp: true
params:
  stmp_noise_scale: {type: float, low: 1.5, high: 6.0, log: true, unit: "x detection R std"}
  lost_velocity_decay: {type: float, low: 0.85, high: 1.0, unit: "per frame"}
  std_weight_acceleration: {type: float, low: 3.0e-4, high: 6.0e-3, log: true, unit: "fraction of box scale / frame^2"}
