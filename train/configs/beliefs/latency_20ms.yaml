# A controller told of a 20 ms sensor latency (docs: Controllers > Delay and beliefs); any controller takes it.
model_latency: 0.02
