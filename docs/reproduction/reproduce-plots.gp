set terminal pngcairo size 900,800
set output 'docs/reproduction/reproduce-table1.png'
set multiplot layout 2,1
set object 1 rect from -1.6,graph 0 to 1.6,graph 1 fc rgb '#eeeeee' fs solid behind
set title 'Table 1: x output against rate (shaded: not sensed), fit x = 1.1679 rate +0.0857'
set xlabel 'rate (deg/s)'
set ylabel 'x output (deg/s)'
set key top left
plot 'docs/reproduction/reproduce-table1.dat' using 1:3 with lines lw 2 title 'least-squares line', '' using 1:2 with points pt 7 title 'Table 1'
set title 'residuals from the line'
set ylabel 'residual (deg/s)'
plot 'docs/reproduction/reproduce-table1.dat' using 1:4 with impulses lw 3 title 'residual'
unset multiplot
unset object 1
set output 'docs/reproduction/reproduce-errors.png'
set terminal pngcairo size 900,500
set logscale y
set key top left
set title 'Validation errors against rate'
set xlabel 'rate (deg/s)'
set ylabel 'absolute error (deg/s)'
plot 'docs/reproduction/reproduce-errors.dat' using 1:2 with points pt 5 ps 1.5 title 'traditional, paper', '' using 1:3 with points pt 4 ps 1.5 title 'traditional, recomputed (Table 1 line)', '' using 1:4 with points pt 7 ps 1.5 title 'network, paper', '' using 1:5:6:7 with yerrorbars pt 6 ps 1.5 title 'network, retrained (median, quartiles)'
