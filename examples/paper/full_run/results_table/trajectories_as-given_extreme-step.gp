set terminal pngcairo size 1100,1200
set output 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.png'
set datafile separator ','
set datafile missing 'nan'
set grid
set key outside right
set multiplot layout 3,1 title 'as-given data, extreme-step'
set ylabel 'f_{coi} (Hz)'
unset xlabel
plot 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:2 with lines lw 1.5 title 'AGC (paper gains)', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:5 with lines lw 1.5 title 'AGC (tuned)', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:8 with lines lw 1.5 title 'LQR', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:11 with lines lw 1.5 title 'MPC', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:14 with lines lw 1.5 title 'LQR + shield', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:17 with lines lw 1.5 title 'DT alone', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:20 with lines lw 1.5 title 'DT + shield'
set ylabel 'f_{NYISO} - f_{NEPOOL} (Hz)'
unset xlabel
plot 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:3 with lines lw 1.5 title 'AGC (paper gains)', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:6 with lines lw 1.5 title 'AGC (tuned)', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:9 with lines lw 1.5 title 'LQR', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:12 with lines lw 1.5 title 'MPC', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:15 with lines lw 1.5 title 'LQR + shield', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:18 with lines lw 1.5 title 'DT alone', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:21 with lines lw 1.5 title 'DT + shield'
set ylabel 'NYISO -> NEPOOL (MW)'
set xlabel 't (s)'
plot 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:4 with lines lw 1.5 title 'AGC (paper gains)', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:7 with lines lw 1.5 title 'AGC (tuned)', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:10 with lines lw 1.5 title 'LQR', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:13 with lines lw 1.5 title 'MPC', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:16 with lines lw 1.5 title 'LQR + shield', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:19 with lines lw 1.5 title 'DT alone', 'examples/paper/full_run/results_table/trajectories_as-given_extreme-step.csv' every ::1 using 1:22 with lines lw 1.5 title 'DT + shield'
unset multiplot
