set terminal pngcairo size 1100,800
set output 'examples/paper/full_run/damping_table/eig_as-given_base.png'
set datafile separator ','
set title 'NPCC sampled closed loop, as-given, base: modes 0.1-2.5 Hz'
set xlabel 'Re {/Symbol l} (1/s)'
set ylabel 'Im {/Symbol l} (rad/s)'
set grid
set xrange [-3:0.5]
set yrange [0:16.5]
set key top left
band(f) = (f >= 0.1 && f <= 2.5)
plot 'examples/paper/full_run/damping_table/eig_as-given_base.csv' using ((strcol(1) eq 'open loop' && band($4)) ? $2 : 1/0):3 with points pt 6 ps 1.6 title 'open loop', '' using ((strcol(1) eq 'PID/AGC' && band($4)) ? $2 : 1/0):3 with points pt 2 ps 1.3 title 'AGC (paper gains)', '' using ((strcol(1) eq 'AGC' && band($4)) ? $2 : 1/0):3 with points pt 8 ps 1.2 title 'AGC (tuned)', '' using ((strcol(1) eq 'LQR' && band($4)) ? $2 : 1/0):3 with points pt 4 ps 1.1 title 'LQR', for [z in '0.05 0.1'] (x<0 ? -x*sqrt(1-z**2)/z : 1/0) with lines dt 2 lc 'gray' notitle
