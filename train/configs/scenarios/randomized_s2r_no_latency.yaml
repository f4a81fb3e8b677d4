# randomized_s2r without its sensor latency (the rest drawn as in the preset), for
# docs/results/residual-s2r.md: how much of the tuned SMC's settled error the
# latency makes.
base: randomized_s2r
sensors:
  latency: 0.0
  encoder_counts: [512.0, 4096.0]
