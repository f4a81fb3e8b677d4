# randomized_s2r without its actuation delay and sensor latency (lag, Coulomb friction and
# encoders drawn as in the preset): a plant with effects but nothing late, on which a residual
# agent must do no harm (docs/results/residual-adaptive.md).
base: randomized_s2r
actuator:
  delay: 0.0
  time_constant: [0.01, 0.05]
  coulomb_friction: [0.0, 3.0]
sensors:
  latency: 0.0
  encoder_counts: [512.0, 4096.0]
