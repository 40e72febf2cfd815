set terminal pngcairo size 1000,600
set output 'results/ablations/ablations_inertia.png'
set datafile separator ','
set title 'Ablation: inertia level (mean ACE integral over episodes)'
set ylabel 'ACE integral (MW s)'
set style data histograms
set style histogram cluster gap 1
set style fill solid 0.8
set key outside
set grid y
plot '< grep "^inertia,as-given,.*,PID,.ACE integral" results/ablations/ablations.csv' using 6:xtic(3) title 'as-given PID', '< grep "^inertia,as-given,.*,DT,.ACE integral" results/ablations/ablations.csv' using 6:xtic(3) title 'as-given DT', '< grep "^inertia,as-given,.*,DT + shield,.ACE integral" results/ablations/ablations.csv' using 6:xtic(3) title 'as-given DT + shield', '< grep "^inertia,physical-inertia,.*,PID,.ACE integral" results/ablations/ablations.csv' using 6:xtic(3) title 'physical-inertia PID', '< grep "^inertia,physical-inertia,.*,DT,.ACE integral" results/ablations/ablations.csv' using 6:xtic(3) title 'physical-inertia DT', '< grep "^inertia,physical-inertia,.*,DT + shield,.ACE integral" results/ablations/ablations.csv' using 6:xtic(3) title 'physical-inertia DT + shield'
