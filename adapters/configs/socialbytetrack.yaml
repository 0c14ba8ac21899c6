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


# SocialTrack plug-ins: a preset name ("plus", the default; "paper", the paper's three modules; "crossing", for
# crossing, non-linear motion), or a mapping of socialtrack_plugins.config.SocialTrackConfig fields (docs/config.md:
# every field with its unit; a field left out takes its default). What a preset means on this host, with and without
# camera motion (gmc_method): docs/adapters.md.
socialtrack: plus
