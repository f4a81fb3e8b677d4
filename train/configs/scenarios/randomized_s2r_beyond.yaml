# randomized_s2r with 30 ms of actuation delay and 30 ms of sensor latency, beyond the preset's
# 0-20 ms of each (lag, Coulomb friction and encoders drawn as in the preset): the out-of-range
# row of docs/results/residual-adaptive.md.
base: randomized_s2r
actuator:
  delay: 0.03
  time_constant: [0.01, 0.05]
  coulomb_friction: [0.0, 3.0]
sensors:
  latency: 0.03
  encoder_counts: [512.0, 4096.0]
