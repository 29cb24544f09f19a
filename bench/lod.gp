# bench/lod.gp: charts of `wvol bench lod` (levels of detail in the renderer).
#
# Usage (wvol bench lod runs it):
#   gnuplot -e "csv='bench/results/lod-vhm_head.csv'; outdir='bench/charts'; dataset='vhm_head'; keep='7'" bench/lod.gp
# csv columns: 1 tf 2 width 3 height 4 lod 5 frame_s 6 psnr_db 7 psnr_vs_level0_db 8 cells0
#              9 cells1 10 cells2 11 coefficients 12 blocks0 13 blocks1 14 blocks2 15 footprint_px
# PSNR is against the full-resolution reference (level 0 of the original volume).

if (!exists("outdir")) outdir = "."
if (!exists("dataset")) dataset = "volume"
if (!exists("keep")) keep = "7"
set datafile separator ","
set grid
set key outside right top

tfs = system("tail -n +2 '" . csv . "' | cut -d, -f1 | awk '!seen[$0]++' | tr '\\n' ' '")
sizes = system("tail -n +2 '" . csv . "' | cut -d, -f2,3 | awk '!seen[$0]++' | tr ',\\n' 'x '")
# A row of image size WxH (given as "WxH") and level `l`.
is(s, l) = (sprintf("%dx%d", $2, $3) eq s && strcol(4) eq l)
pick(s, l, col) = is(s, l) ? column(col) : NaN
# The rows of one transfer function and level, in file order (so linespoints join them).
rows(t, l) = sprintf("< awk -F, '$1 == \"%s\" && $4 == \"%s\"' '%s'", t, l, csv)

do for [fmt in "png svg"] {
    if (fmt eq "png") { set terminal pngcairo size 980,600 font ",10" noenhanced } else { set terminal svg size 980,600 font ",10" noenhanced }
    ext = "." . fmt
    do for [tf in tfs] {
        sel(t, s, l, col) = (strcol(1) eq t && is(s, l)) ? column(col) : NaN
        set output outdir . "/lod-" . dataset . "-" . tf . ext
        set title sprintf("Render time against image PSNR, --lod 0 / 1 / 2 / auto (%s, %s, keep %s, 2 threads)", dataset, tf, keep)
        set xlabel "frame time, s (median)"
        set ylabel "image PSNR against the full-resolution reference, dB"
        set logscale x
        plot for [s in sizes] csv every ::1 using (sel(tf, s, "0", 5)):(sel(tf, s, "0", 6)) with points pt 7 ps 1.4 lc "black" notitle, \
             for [s in sizes] csv every ::1 using (strcol(1) eq tf && sprintf("%dx%d", $2, $3) eq s ? $5 : NaN):(strcol(1) eq tf && sprintf("%dx%d", $2, $3) eq s ? $6 : NaN) with linespoints title s, \
             for [s in sizes] csv every ::1 using (sel(tf, s, "auto", 5)):(sel(tf, s, "auto", 6)) with points pt 6 ps 2.5 lw 2 lc "red" notitle, \
             NaN with points pt 7 ps 1.4 lc "black" title "level 0", \
             NaN with points pt 6 ps 2.5 lw 2 lc "red" title "auto"
        unset logscale x
    }

    set output outdir . "/lod-cells-" . dataset . ext
    set title sprintf("Cells decoded against image size (%s, keep %s): a level-2 cell is 1 coefficient, a level-0 cell 64", dataset, keep)
    set xlabel "image pixels"
    set ylabel "cells decoded per frame (all levels)"
    set logscale x
    set logscale y
    plot for [tf in tfs] for [l in "0 auto"] rows(tf, l) using ($2 * $3):($8 + $9 + $10) \
             with linespoints lw 2 title sprintf("%s, --lod %s", tf, l)

    set output outdir . "/lod-coefficients-" . dataset . ext
    set title sprintf("Decode work against image size (%s, keep %s): coefficients decoded per frame", dataset, keep)
    set ylabel "coefficients decoded (64 per cell at level 0, 8 at 1, 1 at 2)"
    plot for [tf in tfs] for [l in "0 auto"] rows(tf, l) using ($2 * $3):11 \
             with linespoints lw 2 title sprintf("%s, --lod %s", tf, l)
    unset logscale y
    unset logscale x
}
