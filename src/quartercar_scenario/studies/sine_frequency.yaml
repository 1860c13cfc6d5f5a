# The sine road's frequency, a road parameter swept like any other: the body's steady amplitude over
# the road's (x1/x3) traces the closed loop's transmissibility, one curve per controller.
name: sine_frequency
description: >
  Sine road (5 cm) at 0.5..8 Hz, passive/P/PI/PID: steady amplitude ratio x1/x3 and body acceleration.
profile: sine
controllers: [passive, p, pi, pid]
duration: 8.0
grid:
  frequency: [0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0]
plot:
  x: frequency
  metrics: [steady_amplitude_ratio, rms_body_accel_mps2]
