# mpc tuned on paper_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_paper_s2r.json
angle_weight: 3932.5370577447884
disturbance_noise: 3.9030797695719675
horizon: 10
model_coulomb_friction: 1.2473276146046928
model_delay: 0.01
model_latency: 0.01
model_time_constant: 0.02149259889407876
outer_ki: 7.738623359392499
outer_kp: 4.392071626514104
speed_noise: 0.472630759499051
speed_weight: 44.10391689607678
