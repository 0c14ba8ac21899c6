# Default search space of `socialtrack tune` over SocialTrackConfig fields (see socialtrack_plugins/evaluation/tune.py).
# Ranges bracket each field's documented default; `when:` samples a field only when its module is on.
params:
  vackf: {type: bool}
  gmcs: {type: bool}
  stmp: {type: bool}
  # VACKF (paper Eq. 3): acceleration dead zone, decay, and process noise
  accel_threshold: {type: float, low: 0.0, high: 1.0, when: vackf, unit: "px / frame^2"}
  accel_decay_rate: {type: float, low: 0.0, high: 1.0, when: vackf, unit: "1 / frame"}
  std_weight_acceleration: {type: float, low: 1.0e-4, high: 1.0e-2, log: true, when: vackf, unit: "fraction of box scale / frame^2"}
  # GMCS (paper Eq. 7-9)
  gmcs_similarity_threshold: {type: float, low: 0.1, high: 3.0, log: true, when: gmcs, unit: "unitless"}
  gmcs_noise_scale: {type: float, low: 0.5, high: 8.0, log: true, when: gmcs, unit: "x detection R std"}
  # STMP (paper 3.E)
  stmp_noise_scale: {type: float, low: 0.5, high: 8.0, log: true, when: stmp, unit: "x detection R std"}
  # handler
  lowq_max_missed: {type: int, low: 0, high: 30, unit: "frames (0 = no limit)"}
