# bench/memory.gp: peak resident size against volume size (bench/lazy.sh runs it).
#
# Usage: gnuplot -e "csv='bench/results/memory.csv'; outdir='bench/charts'" bench/memory.gp
# csv columns: 1 volume_bytes 2 step (encode, open, render, decode) 3 mode (eager: in
# memory; lazy: streamed encode, lazily opened file) 4 peak_rss_mb 5 seconds
# Writes OUTDIR/memory.{png,svg}: log-log, one line per step and mode.

if (!exists("outdir")) outdir = "."
set datafile separator ","
set grid
set key top left
set logscale xy 2
set xlabel "volume (int16 voxels), MiB"
set ylabel "peak resident size, MiB"
set title "Peak memory against volume size (lazy: streamed encode, file opened with a 1 GB cache)"
rows(step, mode) = sprintf("< awk -F, '$2 == \"%s\" && $3 == \"%s\"' '%s'", step, mode, csv)
do for [fmt in "png svg"] {
    if (fmt eq "png") { set terminal pngcairo size 980,600 font ",10" noenhanced } else { set terminal svg size 980,600 font ",10" noenhanced }
    set output sprintf("%s/memory.%s", outdir, fmt)
    plot for [step in "encode open render decode"] rows(step, "eager") using ($1 / 2**20):4 with linespoints \
            dt 1 lw 2 title sprintf("%s %s", step, step eq "encode" ? "in memory" : "eager"), \
         for [step in "encode open render decode"] rows(step, "lazy") using ($1 / 2**20):4 with linespoints \
            dt 2 lw 2 title sprintf("%s %s", step, step eq "encode" ? "streamed" : "lazy"), \
         x with lines lc rgb "gray" title "the volume itself"
}
