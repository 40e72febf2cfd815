set terminal pngcairo size 1400,900
set output 'results/n1_closed_loop/n1_closed_loop.png'
set multiplot layout 2,1
set style data histograms
set style histogram cluster gap 1
set style fill solid 0.8
set xtics rotate by -60 font ',8'
set grid y
set key top right
set yrange [0:*]
set title 'Closed-loop N-1: frequency nadir depth (A = as given, P = physical inertia)'
set ylabel '60 Hz - nadir (mHz)'
plot 'results/n1_closed_loop/n1_closed_loop.dat' using 2:xtic(1) title 'PID', '' using 3 title 'DT + shield'
set title 'Shielded DT intervention rate per outage'
set ylabel 'intervention (%)'
plot 'results/n1_closed_loop/n1_closed_loop.dat' using 4:xtic(1) title 'DT + shield' lc 2
unset multiplot
