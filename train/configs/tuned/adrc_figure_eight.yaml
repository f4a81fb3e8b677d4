# adrc tuned on figure_eight by mecanum-tune (40 trials);
# validation metrics of the default and of these options: adrc_figure_eight.json
controller_bandwidth: 38.139150365056175
observer_bandwidth: 237.18149167968787
outer_ki: 11.08752151524185
outer_kp: 4.861096226232375
