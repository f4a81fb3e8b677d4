# paper with a pure 20 ms sensor latency (nothing else wrong), for the docs page Controllers > Delay
# and beliefs: what a correct model_latency gives back.
base: paper
sensors:
  latency: 0.02
