# Suspension spring stiffness ks from half to one and a half times Table 1's 18000 N/m, on the step road,
# for every controller preset: how much of the ride the controller buys back from a softer or harder spring.
name: stiffness
description: >
  Suspension stiffness ks 9000..27000 N/m (Table 1: 18000) on the 5 cm step, passive/P/PI/PID.
profile: step
controllers: [passive, p, pi, pid]
duration: 5.0
grid:
  suspension_stiffness: [9000.0, 13500.0, 18000.0, 22500.0, 27000.0]
plot:
  x: suspension_stiffness
  metrics: [peak_body_displacement_m, rms_body_accel_mps2, max_suspension_travel_m, settling_time_s]
