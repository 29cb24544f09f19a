# bench/mpi_model.gp: charts of `wvol bench mpi-model` (the analogue of the paper's
# Figures 2 and 3: time and speed-up against processors, and tiles per processor).
#
# Usage (wvol bench mpi-model runs it):
#   gnuplot -e "csv='bench/results/mpi-model.csv'; tiles='bench/results/mpi-model-tiles.csv'; outdir='bench/charts'; tiles_at=64" bench/mpi_model.gp
# csv columns: 1 network 2 tile 3 ranks 4 time_s 5 speedup 6 efficiency 7 comm_ratio
#              8 min_tiles 9 max_tiles 10 broadcast_s 11 serial_s
# tiles columns: 1 network 2 tile 3 ranks 4 rank 5 tiles

if (!exists("outdir")) outdir = "."
if (!exists("tiles_at")) tiles_at = 64
set datafile separator ","
set key top left box opaque
set grid
set logscale x 2

# Series: network x tile size.
sel(net, t, col) = (strcol(1) eq net && $2 == t) ? column(col) : NaN
nets = system("tail -n +2 '" . csv . "' | cut -d, -f1 | awk '!seen[$0]++' | tr '\\n' ' '")
tilesz = system("tail -n +2 '" . csv . "' | cut -d, -f2 | awk '!seen[$0]++' | tr '\\n' ' '")

do for [fmt in "png svg"] {
    if (fmt eq "png") { set terminal pngcairo size 900,560 font ",10" } else { set terminal svg size 900,560 font ",10" }
    ext = "." . fmt

    set output outdir . "/mpi-model-speedup" . ext
    set title "Simulated speed-up of the dynamic tile pool (vhm\\_head, skin, 512x1024, keep 7)"
    set xlabel "ranks (one thread each)"
    set ylabel "speed-up over one rank"
    set logscale y 2
    plot for [n in nets] for [t in tilesz] csv every ::1 using 3:(sel(n, t+0, 5)) with linespoints \
             title sprintf("%s, %sx%s tiles", n, t, t), \
         x with lines dashtype 2 lc "gray" title "ideal"
    unset logscale y

    set output outdir . "/mpi-model-efficiency" . ext
    set title "Simulated parallel efficiency (speed-up / ranks)"
    set ylabel "efficiency"
    set yrange [0:1.05]
    plot for [n in nets] for [t in tilesz] csv every ::1 using 3:(sel(n, t+0, 6)) with linespoints \
             title sprintf("%s, %sx%s tiles", n, t, t), \
         0.8 with lines dashtype 2 lc "red" title "80%"
    set yrange [*:*]

    set output outdir . "/mpi-model-time" . ext
    set title "Simulated frame time against ranks"
    set ylabel "seconds per frame"
    set logscale y 10
    plot for [n in nets] for [t in tilesz] csv every ::1 using 3:(sel(n, t+0, 4)) with linespoints \
             title sprintf("%s, %sx%s tiles", n, t, t)
    unset logscale y

    unset logscale x
    set output outdir . "/mpi-model-tiles" . ext
    set title sprintf("Tiles per rank at %d ranks (hpc network)", tiles_at)
    set xlabel "rank"
    set ylabel "tiles rendered"
    set style data histogram
    plot for [t in tilesz] tiles every ::1 using 4:((strcol(1) eq "hpc" && $2 == t+0) ? $5 : NaN) \
             with points pt 7 ps 0.6 title sprintf("%sx%s tiles", t, t)
    set logscale x 2
}
print sprintf("mpi_model.gp: wrote %s/mpi-model-{speedup,efficiency,time,tiles}.{png,svg}", outdir)
