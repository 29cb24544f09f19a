# bench/bound.gp: file size against a guaranteed maximum error (bench/bound.sh runs it).
#
# Usage:
#   gnuplot -e "csv='bench/results/bound-vhm_head.csv'; outdir='bench/charts'; dataset='vhm_head'" bench/bound.gp
# csv columns: 1 method (wvol, wvol_zstd, zfp) 2 bound 3 bytes 4 max_error 5 rmse
#              6 keep_percent 7 encode_s
# Writes OUTDIR/bound-DATASET.{png,svg}: bytes (log) against the bound (log 2), one line per
# method, wvol's and zfp's points labelled with the file's RMSE (the zstd stage holds the
# same records as wvol, so the same RMSE).

if (!exists("outdir")) outdir = "."
if (!exists("dataset")) dataset = "volume"
set datafile separator ","
set grid
set key top right
set logscale x 2
set logscale y
set xlabel "guaranteed maximum error E (every voxel within E of the original)"
set ylabel "file bytes"
set title sprintf("Size against the guaranteed maximum error: %s (labels: RMSE)", dataset)
set offsets graph 0.03, graph 0.05, graph 0.06, graph 0.06
set yrange [*:*] noextend
# Log scale shows only decades; the volumes here span less than one.
set ytics () nomirror
do for [d = 3:11] { do for [m in "1 2 5"] { v = m * 10.0**d; set ytics add (gprintf("%.0s%c", v) v) } }
rows(m) = sprintf("< awk -F, '$1 == \"%s\"' '%s'", m, csv)
methods = "wvol wvol_zstd zfp"
do for [fmt in "png svg"] {
    if (fmt eq "png") { set terminal pngcairo size 980,600 font ",10" noenhanced } else { set terminal svg size 980,600 font ",10" noenhanced }
    set output sprintf("%s/bound-%s.%s", outdir, dataset, fmt)
    plot for [i = 1:3] rows(word(methods, i)) using 2:3 with linespoints lw 2 pt 7 lc i \
             title (i == 2 ? "wvol, zstd stage" : i == 3 ? "zfp fixed accuracy" : "wvol"), \
         for [i = 1:3:2] rows(word(methods, i)) using 2:3:(sprintf("%.2f", $5)) with labels \
             offset char 0, char (i == 3 ? 1 : -1) font ",8" tc lt i notitle
    unset output
}
