# pid tuned on figure_eight by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_figure_eight.json
feedforward: false
kd: 0.03084669984373785
ki: 57.380335989748595
kp: 3.3168473458578704
outer_ki: 1.8803022049569975
outer_kp: 3.1678108670843654
