set terminal pngcairo size 1100,800
set output 'results/npcc_eigen/physical-inertia/eig_base.png'
set datafile separator ','
set title 'NPCC 140-bus eigenvalues: base case'
set xlabel 'Re (1/s)'
set ylabel 'Im (rad/s)'
set grid
set xrange [-10:1]
set yrange [-20:20]
set key off
plot 'results/npcc_eigen/physical-inertia/eig_base.csv' every ::1 using 1:2 with points pt 2 ps 1.2, for [z in '0.05 0.1'] (x<0 ? -x*sqrt(1-z**2)/z : 1/0) with lines dt 2 lc 'gray'
