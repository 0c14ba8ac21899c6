# study: plus2-botsort
# trial: 3
# chosen by: python benchmarks/plus_confirm.py (choice rule), table confirm_botsort.md
# worst overall dHOTA: +0.1839
# commit: daeea21
vackf: true
gmcs: false
stmp: false
accel_threshold: 0.1
accel_decay_rate: 0.1
std_weight_position: 0.05
std_weight_velocity: 0.00625
std_weight_acceleration: 0.0007286946773107187
vackf_heading: mean
vackf_acc_moments: cubature
gmcs_similarity_threshold: 0.5
gmcs_min_speed: 0.5
gmcs_noise_scale: 2.0
gmcs_min_distance: 0.01
gmcs_anchor: prediction
gmcs_velocity: kalman
stmp_weights: mot17
stmp_noise_scale: 3.878238429938152
ordering: before_second
lowq_max_missed: 10
pseudo_update_covariance: keep
group_comp: false
group_comp_neighbours: all
group_comp_k: 8
group_comp_distance_scale: 2.515167086419769
group_comp_min_neighbours: 6
group_comp_coherence: 0.6647861789041173
group_comp_max_spread: 0.0
group_comp_significance: 2.3806048453840196
group_comp_velocity: 0.0
vackf_accel_with_cmc: false
stmp_with_cmc: false
reupdate: false
reupdate_max_gap: 0
lost_velocity_decay: 0.9904573982065339
lost_velocity_decay_with_cmc: 0.89002409126543
lost_buffer_scale: 1.0
pseudo_gate: 0.0
