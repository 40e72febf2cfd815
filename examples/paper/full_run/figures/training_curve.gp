set terminal pngcairo size 900,550
set output 'results/figures/training_curve.png'
set datafile separator ','
set key autotitle columnhead
set logscale y
set xlabel 'epoch'
set ylabel 'loss (MSE on normalised action + ramp term)'
set grid
set title 'DT training curve'
plot '/work/main/models/dt/delta/loss_curve.csv' using 'epoch':'train_loss' with linespoints title 'delta train', '/work/main/models/dt/delta/loss_curve.csv' using 'epoch':'val_loss' with linespoints title 'delta validation', '/work/main/models/dt/absolute/loss_curve.csv' using 'epoch':'train_loss' with linespoints title 'absolute train', '/work/main/models/dt/absolute/loss_curve.csv' using 'epoch':'val_loss' with linespoints title 'absolute validation'
