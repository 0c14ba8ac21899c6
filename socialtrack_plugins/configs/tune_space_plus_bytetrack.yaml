# Search space of the second SocialTrack+ study (`socialtrack tune --config plus --aggregate worst --space <this>`):
# every part of the plus preset is a toggle (VACKF, STMP; the paper's GMCS stays off), with its
# continuous settings sampled only when it is on, and the lost-track velocity decay may be (close to) 1 = off. (The
# study also toggled the group compensation, since removed: docs/findings.md.)
# The objective is the worst training dataset's change against the unpatched host, so a part that loses on any
# of MOT17 train half / UAVDT train / DanceTrack train does not win. Settings of hosts that compensate camera
# motion (*_with_cmc) are left to tune_space_plus_botsort.yaml.
fixed:
  gmcs: false
params:
  vackf: {type: bool}
  std_weight_acceleration: {type: float, low: 3.0e-4, high: 6.0e-3, log: true, when: vackf,
                            unit: "fraction of box scale / frame^2"}
  stmp: {type: bool}
  stmp_noise_scale: {type: float, low: 1.5, high: 6.0, log: true, when: stmp, unit: "x detection R std"}
  lost_velocity_decay: {type: float, low: 0.85, high: 1.0, unit: "per frame (1 = off)"}
  lowq_max_missed: {type: int, low: 0, high: 30, unit: "frames since the last detection (0 = no limit)"}
