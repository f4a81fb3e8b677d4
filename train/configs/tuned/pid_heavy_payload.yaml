# pid tuned on heavy_payload by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_heavy_payload.json
feedforward: false
kd: 0.01959387785718223
ki: 81.12715119354804
kp: 3.6413677948162775
outer_ki: 5.470598931675117
outer_kp: 3.7952680272720603
