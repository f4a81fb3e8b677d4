# mpc tuned on figure_eight by mecanum-tune (40 trials);
# validation metrics of the default and of these options: mpc_figure_eight.json
angle_weight: 185731.98445898344
disturbance_noise: 9.292760259734504
horizon: 10
outer_ki: 12.5735800101826
outer_kp: 7.750615603327964
speed_noise: 0.016403229794937052
speed_weight: 998.9652492095787
