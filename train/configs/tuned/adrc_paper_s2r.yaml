# adrc tuned on paper_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_paper_s2r.json
controller_bandwidth: 6.404658458251323
model_coulomb_friction: 0.8906456082118406
model_delay: 0.01
model_latency: 0.0
model_time_constant: 0.025939230713263237
observer_bandwidth: 43.29729112523401
outer_ki: 0.38560984933169845
outer_kp: 1.7978051656739096
