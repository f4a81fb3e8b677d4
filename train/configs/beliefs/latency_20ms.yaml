# A controller told of a 20 ms sensor latency (baselines/README.md, beliefs); any controller takes it.
model_latency: 0.02
