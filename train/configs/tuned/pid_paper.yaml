# pid tuned on paper by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_paper.json
feedforward: false
kd: 0.04005051174325464
ki: 173.33966793138518
kp: 7.360059502241479
outer_ki: 5.129007131502319
outer_kp: 3.6307349235385953
