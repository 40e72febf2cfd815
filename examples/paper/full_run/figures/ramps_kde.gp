set terminal pngcairo size 900,550
set output 'results/figures/ramps_kde.png'
set datafile separator ','
set key autotitle columnhead
set xlabel 'setpoint change per step (MW; budget ±300 MW)'
set ylabel 'density (per unit of the budget)'
set grid
set title 'KDE of per-unit ramps, zoomed to ±10 MW'
plot 'results/figures/ramps_kde_dataset.csv' using 2:3 with lines lw 2 title 'dataset (PID + OU behaviour)', 'results/figures/ramps_kde_dt.csv' using 2:3 with lines lw 2 title 'shielded delta DT (executed)'
