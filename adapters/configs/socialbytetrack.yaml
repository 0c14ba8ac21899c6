# SocialTrack ByteTrack for ultralytics: model.track(source, tracker=tracker_yaml("bytetrack"))
# (socialtrack_plugins.adapters.ultralytics.tracker_yaml registers the tracker type first).
# Host keys are ultralytics' bytetrack.yaml defaults.

tracker_type: socialbytetrack # (str) registered by socialtrack_plugins.adapters.ultralytics.register()
track_high_thresh: 0.25 # (float) first-association score threshold (ultralytics default)
track_low_thresh: 0.1 # (float) second-association lower score bound (ultralytics default)
new_track_thresh: 0.25 # (float) score needed to start a track (ultralytics default)
track_buffer: 30 # (int) frames a lost track is kept (ultralytics default; not scaled by fps)
match_thresh: 0.8 # (float) first-association cost threshold (ultralytics default)
fuse_score: True # (bool) fuse detection score into the IoU cost (ultralytics default)
gmc_method: none # (str) SocialTrack+: camera motion from the frames (ultralytics' GMC: sparseOptFlow, orb, sift, ecc; none = off; docs/plus.md)


# SocialTrack plug-ins: any socialtrack_plugins.config.SocialTrackConfig field may be set in this section; a field
# left out (or commented out) takes its SocialTrackConfig default, where its unit and provenance are documented.
socialtrack:
  vackf: true # VACKF replaces the linear Kalman filter (paper §3.C)
  gmcs: true # group motion compensation for tracks unmatched after the first association (§3.D)
  stmp: true # cascade-LSTM fallback where GMCS finds no neighbour (§3.E)
  # accel_threshold:           |a| at or below -> 0 (Eq. 3), px/frame^2
  # accel_decay_rate:          lambda of a*exp(-lambda dt) (Eq. 3), 1/frame
  # std_weight_position:       host position noise weight (1/20)
  # std_weight_velocity:       host velocity noise weight (1/160)
  # std_weight_acceleration:   acceleration process-noise weight
  # gmcs_similarity_threshold: neighbour if S = 1/(D_sim*V_sim) exceeds this (Eq. 7-9)
  # gmcs_min_speed:            px/frame below which a track counts as standing
  # gmcs_min_distance:         floor of D_sim (Eq. 7), in low-track widths
  # gmcs_noise_scale:          GMCS pseudo-update R std multiplier
  # stmp_weights:              shipped STMP weights ("mot17" | "uavdt") or a .pt path
  # stmp_noise_scale:          STMP pseudo-update R std multiplier
  # lowq_max_missed:           frames since the last detection a low track is still compensated (0 = no limit)
  # --- SocialTrack+ (docs/plus.md; all off / neutral by default; `config: plus` preset) ---
  # vackf_accel_with_cmc:         false = VACKF linear on hosts that compensate camera motion
  # stmp_with_cmc:                false = STMP off on hosts that compensate camera motion
  # reupdate:                     OC-SORT observation-centric re-update on re-association (boxmot, ultralytics)
  # reupdate_max_gap:             longest gap re-updated, frames (0 = any)
  # reupdate_with_cmc:            false = no re-update on hosts that compensate camera motion
  # reupdate_hosts:               adapters / hosts the re-update runs on ('' = all); elsewhere resolved off
  # lost_velocity_decay:          per-frame factor on a low track's velocity from its 2nd missed frame, (0, 1]
  # lost_velocity_decay_with_cmc: the decay on hosts that compensate camera motion, (0, 1]; 0 = same
  # std_weight_velocity_hosts:    adapters / hosts a non-default std_weight_velocity applies on ('' = all)
  # std_weight_velocity_with_cmc: Q's velocity weight on hosts that compensate camera motion (0 = std_weight_velocity)
  # measurement_noise_scale:      factor on the detections' measurement noise variances R, [0.01, 100] (1 = host's)
  # frame_shift:                  move the pool by the gated median offset to the detections before association 1
  # frame_shift_min_iou:          IoU a (track, detection) pair needs to vote, (0, 1]
  # frame_shift_min_pairs:        voting pairs needed
  # frame_shift_coherence:        robust spread <= this * |median| (0 = off)
  # frame_shift_significance:     |median| >= this many standard errors (0 = off)
  # frame_shift_rounds:           estimation rounds, >= 1
  # frame_shift_prior:            start each frame's search from the previous frame's shift
  # frame_shift_with_cmc:         false = no frame shift on hosts that compensate camera motion
  # mahalanobis_weight:           first-association bonus for the detection likeliest under the filter, [0, 1]
  #                               (0 = off; boxmot, ultralytics, official)
  # mahalanobis_chi2:             squared Mahalanobis distance at which the bonus reaches 0 (9.4877)
  # mahalanobis_with_cmc:         false = no Mahalanobis bonus on hosts that compensate camera motion
  # mahalanobis_hosts:            adapters / hosts the bonus runs on ('' = all); elsewhere resolved off
  # confidence_weight:            association cost per unit gap between a detection's score and the track's
  #                               expected score, [0, 1] (0 = off; boxmot only)
  # height_modulated_iou:         association IoU times the boxes' height IoU (Hybrid-SORT's HMIoU; boxmot only)
  # association_hosts:            adapters on which confidence_weight, output_detection_box and height_modulated_iou
  #                               apply ("" = all)
  # output_detection_box:         a track updated this frame reports its detection's box (boxmot only)
  # host_own_on:                  hosts ('<adapter>.<class>', comma-separated) that keep their own tracking
