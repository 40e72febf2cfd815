set terminal pngcairo size 1000,700
set output 'results/figures/eigenvalues.png'
set datafile separator ','
set key autotitle columnhead
set xlabel 'Re λ (1/s)'
set ylabel 'Im λ (rad/s)'
set grid
set key left top
set title 'Open-loop electromechanical eigenvalues (0.1-2.5 Hz)'
plot 'results/figures/eigenvalues.csv' using ((strcol(1) eq 'base' && $6 == 1) ? $2 : 1/0):3 with points pt 1 ps 1.3 title 'base case', 'results/figures/eigenvalues.csv' using ((strcol(1) eq 'low_inertia_30' && $6 == 1) ? $2 : 1/0):3 with points pt 6 ps 1.3 title '30 % low inertia', for [z in '0.02 0.05 0.1'] (x<0 ? -x*sqrt(1-z**2)/z : 1/0) with lines dt 2 lc 'gray' notitle
