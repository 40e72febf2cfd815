set terminal pngcairo size 900,550
set output 'results/figures/ramps_cdf.png'
set datafile separator ','
set key autotitle columnhead
set logscale x
set xlabel '|setpoint change| per step (MW)'
set ylabel 'CDF'
set yrange [0:1.02]
set grid
set key left top
set arrow from 300,0 to 300,1.02 nohead dt 2 lc 'red'
set title 'CDF of |per-unit ramp| (dashed: ramp budget)'
plot 'results/figures/ramps_cdf_dataset.csv' using 2:3 with lines lw 2 title 'dataset (PID + OU behaviour)', 'results/figures/ramps_cdf_dt.csv' using 2:3 with lines lw 2 title 'shielded delta DT (executed)'
