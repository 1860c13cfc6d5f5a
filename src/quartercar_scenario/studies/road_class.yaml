# Random roads: ISO 8608 classes A (very good) to D (poor) at 10 m/s, three realizations (seeds) each.
# The plot's line is the mean over the seeds and its band their min..max: a road class, not one road.
name: road_class
description: >
  ISO 8608 random roads, classes A..D at 10 m/s, seeds 1..3, passive/skyhook/LQR: ride comfort,
  suspension travel and dynamic tire load.
profile: iso8608
controllers: [passive, skyhook, lqr]
duration: 5.0
grid:
  road_class: [A, B, C, D]
  seed: [1, 2, 3]
plot:
  x: road_class
  metrics: [weighted_rms_body_accel_mps2, max_suspension_travel_m, rms_dynamic_tire_load_pct]
