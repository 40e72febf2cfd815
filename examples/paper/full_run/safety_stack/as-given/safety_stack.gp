set terminal pngcairo size 1100,600
set output 'results/safety_stack/as-given/safety_stack.png'
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set ylabel 'share of control steps (%)'
set yrange [0:105]
set key outside right top
set xtics rotate by -15
set grid ytics
set title 'Safety stack: raw-proposal violations and stage decisions'
plot 'results/safety_stack/as-given/safety_stack_rates.dat' using 2:xtic(1) title 'ramp viol.', '' using 3 title 'capacity viol.', '' using 4 title 'line overload', '' using 5 title 'voltage viol.', '' using 6 title 'CVU reject', '' using 7 title 'twin reject', '' using 8 title 'fallback'
