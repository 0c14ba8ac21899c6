# SocialTrack BoT-SORT for ultralytics: model.track(source, tracker=tracker_yaml("botsort"))
# (socialtrack_plugins.adapters.ultralytics.tracker_yaml registers the tracker type first).
# Host keys are ultralytics' botsort.yaml defaults.

tracker_type: socialbotsort # (str) registered by socialtrack_plugins.adapters.ultralytics.register()
track_high_thresh: 0.25 # (float) first-association score threshold (ultralytics default)
track_low_thresh: 0.1 # (float) second-association lower score bound (ultralytics default)
new_track_thresh: 0.25 # (float) score needed to start a track (ultralytics default)
track_buffer: 30 # (int) frames a lost track is kept (ultralytics default; not scaled by fps)
match_thresh: 0.8 # (float) first-association cost threshold (ultralytics default)
fuse_score: True # (bool) fuse detection score into the IoU cost (ultralytics default)

# BoT-SORT specifics (ultralytics defaults)
gmc_method: sparseOptFlow # (str) camera motion: sparseOptFlow|orb|sift|ecc|none (applied to 9-state means)
proximity_thresh: 0.5 # (float) min IoU for the ReID gate
appearance_thresh: 0.8 # (float) min appearance similarity for ReID
with_reid: False # (bool) ReID; note model: auto feature hook is wired by ultralytics only for its own names
model: auto # (str) ReID model

# SocialTrack plug-ins (socialtrack_plugins.config.SocialTrackConfig; every key, defaults as shipped).
# Units and provenance of each value: see the SocialTrackConfig field docstrings.
socialtrack:
  vackf: true # VACKF replaces the linear Kalman filter (paper §3.C)
  gmcs: true # group motion compensation for tracks unmatched after the first association (§3.D)
  stmp: true # cascade-LSTM fallback where GMCS finds no neighbour (§3.E)
  accel_threshold: 0.1 # |a| at or below -> 0 (Eq. 3), px/frame^2
  accel_decay_rate: 0.1 # lambda of a*exp(-lambda dt) (Eq. 3), 1/frame
  std_weight_position: 0.05 # host position noise weight (1/20)
  std_weight_velocity: 0.00625 # host velocity noise weight (1/160)
  std_weight_acceleration: 0.00625 # acceleration process noise weight
  gmcs_similarity_threshold: 0.5 # neighbour if S = 1/(D_sim*V_sim) exceeds this (Eq. 7-9)
  gmcs_min_speed: 0.5 # px/frame below which a track counts as standing
  gmcs_min_distance: 0.01 # floor of D_sim (Eq. 7), in low-track widths (numerical guard)
  gmcs_velocity: kalman # GMCS velocity change: "kalman" (filter gain only) | "group" (Eq. 9 group velocity)
  gmcs_noise_scale: 2.0 # pseudo-update R std multiplier (GMCS)
  stmp_weights: mot17 # shipped STMP weights ("mot17" | "uavdt") or a .pt path
  stmp_noise_scale: 3.0 # pseudo-update R std multiplier (STMP)
  lowq_max_missed: 0 # frames since the last detection a low track is still compensated (0 = no limit, Alg. 1)
  pseudo_update_covariance: kalman # "kalman" (posterior, Alg. 1) | "keep" (predicted covariance kept)
  ordering: before_second # pseudo-updates before ("before_second") or after ("after_second") the 2nd association
