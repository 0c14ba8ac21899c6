# dataset: mot17 (7 seqs) + uavdt (10 seqs, simulated detections) + dancetrack (5 seqs, simulated detections)
# split: train-half
# host: boxmot bytetrack
# note: tuned on training data only
# frames: all
# commit: daeea21
# command: socialtrack tune --dataset mot17 --dataset uavdt --dataset dancetrack --tracker bytetrack --host boxmot --config plus --space socialtrack_plugins/configs/tune_space_plus_bytetrack.yaml --aggregate worst --trials 40 --workers 2 --storage journal:runs/tune/plus2_bt.journal --study plus2-bytetrack --out runs/tune/plus2_bt --exist-ok --no-progress
# study: plus2-bytetrack
# trial: 35
# objective: HOTA
# aggregate: worst
# value: 0.0115
vackf: true
gmcs: false
stmp: false
accel_threshold: 0.1
accel_decay_rate: 0.1
std_weight_position: 0.05
std_weight_velocity: 0.00625
std_weight_acceleration: 0.0006528632105946693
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
lowq_max_missed: 9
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
lost_velocity_decay: 0.9933025323173086
lost_velocity_decay_with_cmc: 0.0
lost_buffer_scale: 1.0
pseudo_gate: 0.0
