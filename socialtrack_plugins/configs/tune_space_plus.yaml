# Search space for tuning the plus preset on your data (`socialtrack tune --config plus --space <this file>`): the
# continuous settings of plus's parts around the preset's values (docs/plus.md). Trial 0 is the base config; the
# parts plus leaves on or off stay so.
fixed: {}
params:
  lost_velocity_decay: {type: float, low: 0.95, high: 1.0, unit: "per frame (1 = off)"}
  std_weight_acceleration: {type: float, low: 3.0e-4, high: 6.0e-3, log: true, unit: "fraction of box scale / frame^2"}
  std_weight_velocity: {type: float, low: 7.8125e-4, high: 6.25e-3, log: true, unit: "fraction of box size / frame"}
  mahalanobis_weight: {type: float, low: 0.0, high: 0.5, unit: "cost at zero distance"}
  confidence_weight: {type: float, low: 0.0, high: 1.0, unit: "cost per unit of score difference"}
  measurement_noise_scale: {type: float, low: 0.05, high: 1.0, log: true, unit: "factor on R's variances"}
