# pid tuned on paper_s2r by mecanum-tune (40 trials);
# validation metrics of the default and of these options: pid_paper_s2r.json
feedforward: true
kd: 0.044691706816107665
ki: 27.67940628080841
kp: 5.653049327307075
outer_ki: 14.469196381682808
outer_kp: 5.006006132800349
