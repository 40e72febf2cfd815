set terminal pngcairo size 900,550
set output 'examples/paper/full_run/computation/computation.png'
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set logscale y
set ylabel 'latency per step (ms)'
set grid ytics
set title 'Shielded DTs on NPCC: latency per stage (load 0.74 0.94 1.20)'
plot 'examples/paper/full_run/computation/computation_latency.dat' using 2:xtic(1) title 'delta DT, median', '' using 3 title 'delta DT, p99', '' using 4 title 'residual DT, median', '' using 5 title 'residual DT, p99'
