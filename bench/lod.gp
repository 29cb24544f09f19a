# bench/lod.gp: charts of `wvol bench lod` (levels of detail in the renderer).
#
# Usage (wvol bench lod runs it):
#   gnuplot -e "csv='bench/results/lod-vhm_head.csv'; outdir='bench/charts'; dataset='vhm_head'; keep='7'" bench/lod.gp
# Optional: old='bench/results/lod-vhm_head-expanded.csv' (an earlier design, charted beside).
# csv columns: 1 tf 2 width 3 height 4 lod 5 frame_s 6 psnr_db 7 psnr_vs_level0_db 8 cells0
#              9 cells1 10 cells2 11 coefficients 12 blocks0 13 blocks1 14 blocks2 15 footprint_px
#              16 psnr_supersampled_db 17 supersample 18 lod_error_px 19 samples0 20 samples1 21 samples2
# (an old CSV may stop at column 17). Image PSNR in the first charts is against the original
# rendered at `supersample` times the size and box-filtered down.

if (!exists("outdir")) outdir = "."
if (!exists("dataset")) dataset = "volume"
if (!exists("keep")) keep = "7"
have_old = exists("old")
set datafile separator ","
set grid
set key outside right top

tfs = system("tail -n +2 '" . csv . "' | cut -d, -f1 | awk '!seen[$0]++' | tr '\\n' ' '")
sizes = system("tail -n +2 '" . csv . "' | cut -d, -f2,3 | awk '!seen[$0]++' | tr ',\\n' 'x '")
lods = system("tail -n +2 '" . csv . "' | cut -d, -f4 | awk '!seen[$0]++' | tr '\\n' ' '")
is(s, l) = (sprintf("%dx%d", $2, $3) eq s && strcol(4) eq l)
# The rows of one transfer function and level, in file order (so linespoints join them).
rows(f, t, l) = sprintf("< awk -F, '$1 == \"%s\" && $4 == \"%s\"' '%s'", t, l, f)

do for [fmt in "png svg"] {
    if (fmt eq "png") { set terminal pngcairo size 980,600 font ",10" noenhanced } else { set terminal svg size 980,600 font ",10" noenhanced }
    ext = "." . fmt
    do for [tf in tfs] {
        sel(t, s, l, col) = (strcol(1) eq t && is(s, l)) ? column(col) : NaN
        set output outdir . "/lod-" . dataset . "-" . tf . ext
        set title sprintf("Render time against image PSNR per size, --lod 0 / 1 / 2 / auto (%s, %s, keep %s, 2 threads)", dataset, tf, keep)
        set xlabel "frame time, s (median)"
        set ylabel "image PSNR against the supersampled original, dB"
        set logscale x
        if (have_old) {
            plot for [s in sizes] csv every ::1 using (strcol(1) eq tf && sprintf("%dx%d", $2, $3) eq s ? $5 : NaN):(strcol(1) eq tf && sprintf("%dx%d", $2, $3) eq s ? $16 : NaN) with linespoints lw 2 title s, \
                 for [s in sizes] csv every ::1 using (sel(tf, s, "0", 5)):(sel(tf, s, "0", 16)) with points pt 7 ps 1.4 lc "black" notitle, \
                 for [s in sizes] csv every ::1 using (sel(tf, s, "auto", 5)):(sel(tf, s, "auto", 16)) with points pt 6 ps 2.5 lw 2 lc "red" notitle, \
                 for [s in sizes] old every ::1 using (strcol(1) eq tf && sprintf("%dx%d", $2, $3) eq s ? $5 : NaN):(strcol(1) eq tf && sprintf("%dx%d", $2, $3) eq s ? $16 : NaN) with linespoints dt 2 lc "gray" pt 4 notitle, \
                 NaN with points pt 7 ps 1.4 lc "black" title "level 0", \
                 NaN with points pt 6 ps 2.5 lw 2 lc "red" title "auto", \
                 NaN with linespoints dt 2 lc "gray" pt 4 title "before: expanded to voxels"
        } else {
            plot for [s in sizes] csv every ::1 using (strcol(1) eq tf && sprintf("%dx%d", $2, $3) eq s ? $5 : NaN):(strcol(1) eq tf && sprintf("%dx%d", $2, $3) eq s ? $16 : NaN) with linespoints lw 2 title s, \
                 for [s in sizes] csv every ::1 using (sel(tf, s, "0", 5)):(sel(tf, s, "0", 16)) with points pt 7 ps 1.4 lc "black" notitle, \
                 for [s in sizes] csv every ::1 using (sel(tf, s, "auto", 5)):(sel(tf, s, "auto", 16)) with points pt 6 ps 2.5 lw 2 lc "red" notitle, \
                 NaN with points pt 7 ps 1.4 lc "black" title "level 0", \
                 NaN with points pt 6 ps 2.5 lw 2 lc "red" title "auto"
        }
        unset logscale x
    }

    # Per level: what a frame samples and decodes, level 0 against auto (and the old auto).
    set xlabel "image pixels"
    set logscale x
    set logscale y
    set output outdir . "/lod-samples-" . dataset . ext
    set title sprintf("Samples per frame by level against image size (%s, keep %s): level 0 and auto", dataset, keep)
    set ylabel "samples taken per frame"
    plot for [tf in tfs] rows(csv, tf, "0") using ($2 * $3):19 with linespoints lw 2 title sprintf("%s, --lod 0", tf), \
         for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($19 > 0 ? $19 : NaN) with linespoints dt 3 title sprintf("%s, auto: at level 0", tf), \
         for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($20 > 0 ? $20 : NaN) with linespoints dt 2 title sprintf("%s, auto: at level 1", tf), \
         for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($21 > 0 ? $21 : NaN) with linespoints dt 4 title sprintf("%s, auto: at level 2", tf)

    set output outdir . "/lod-cells-" . dataset . ext
    set title sprintf("Cells decoded against image size (%s, keep %s): a level-2 cell is 1 coefficient, a level-0 cell 64", dataset, keep)
    set ylabel "cells decoded per frame (all levels)"
    plot for [tf in tfs] for [l in "0 auto"] rows(csv, tf, l) using ($2 * $3):($8 + $9 + $10) \
             with linespoints lw 2 title sprintf("%s, --lod %s", tf, l)

    set output outdir . "/lod-coefficients-" . dataset . ext
    set title sprintf("Coefficients decoded per frame by level (%s, keep %s): 64 per cell at level 0, 8 at 1, 1 at 2", dataset, keep)
    set ylabel "coefficients decoded per frame"
    if (have_old) {
        plot for [tf in tfs] rows(csv, tf, "0") using ($2 * $3):11 with linespoints lw 2 title sprintf("%s, --lod 0", tf), \
             for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($8 > 0 ? 64 * $8 : NaN) with linespoints dt 3 title sprintf("%s, auto: level 0", tf), \
             for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($9 > 0 ? 8 * $9 : NaN) with linespoints dt 2 title sprintf("%s, auto: level 1", tf), \
             for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($10 > 0 ? $10 : NaN) with linespoints dt 4 title sprintf("%s, auto: level 2", tf), \
             for [tf in tfs] rows(old, tf, "auto") using ($2 * $3):11 with linespoints lc "gray" dt 2 title sprintf("%s, auto before (all levels)", tf)
    } else {
        plot for [tf in tfs] rows(csv, tf, "0") using ($2 * $3):11 with linespoints lw 2 title sprintf("%s, --lod 0", tf), \
             for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($8 > 0 ? 64 * $8 : NaN) with linespoints dt 3 title sprintf("%s, auto: level 0", tf), \
             for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($9 > 0 ? 8 * $9 : NaN) with linespoints dt 2 title sprintf("%s, auto: level 1", tf), \
             for [tf in tfs] rows(csv, tf, "auto") using ($2 * $3):($10 > 0 ? $10 : NaN) with linespoints dt 4 title sprintf("%s, auto: level 2", tf)
    }
    unset logscale y
    unset logscale x
}
