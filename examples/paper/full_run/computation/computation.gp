set terminal pngcairo size 900,550
set output 'results/computation/computation.png'
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set logscale y
set ylabel 'latency per step (ms)'
set grid ytics
set title 'Shielded DT on NPCC: latency per stage (load 4.00 4.01 3.84)'
plot 'results/computation/computation_latency.dat' using 2:xtic(1) title 'median', '' using 3 title 'p99'
