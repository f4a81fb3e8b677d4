# pid tuned on randomized by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_randomized.json
feedforward: false
kd: 0.00040724831176471455
ki: 104.52289329672044
kp: 3.366087065018846
outer_ki: 1.7772376888471886
outer_kp: 2.1053619148351816
