# bench/charts.gp: draws the comparison charts of one dataset from a benchmark results CSV.
#
# Usage:
#   gnuplot -e "csv='DIR/results.csv'; outdir='DIR'; dataset='vhm_head'" bench/charts.gp
# outdir defaults to "."; dataset defaults to the dataset of the first data row.
# Try it on the synthetic example (bench/charts-sample.csv: made-up numbers that exist only
# to exercise this script; they are not measurements):
#   mkdir -p /tmp/charts && gnuplot -e "csv='bench/charts-sample.csv'; outdir='/tmp/charts'" bench/charts.gp
#
# Input: a CSV whose first line is exactly this header (column numbers are used below):
#    1 dataset  2 method  3 setting  4 tolerance  5 bytes  6 ratio  7 bits_per_voxel  8 rmse
#    9 psnr_db  10 snr_db  11 max_abs_error  12 encode_mbps_1t  13 encode_mbps_all
#   14 decode_mbps_1t  15 decode_mbps_all
# method: wvol, wvol_lossless, zfp, zfp_matched, zfp_interp, zstd, render. setting: keep=7,
# lossless, tol=4, level=19, ... An empty field means "not measured": with separator ","
# gnuplot reads it as a missing value (the columns after it do not shift), and every column is
# read through num()/pos() below, which test valid() first, so a row with empty fields still
# contributes its other columns. psnr_db "inf" (lossless) is read as +Inf. Rows of other
# datasets are ignored (string comparison on column 1). Speeds are MB/s of original voxels.
#
# Output, for the dataset, each as PNG (pngcairo, 1000x700) and SVG (1000x700), into outdir:
#   rd-DATASET      PSNR against bits/voxel. wvol (labels: keep %), zfp fixed accuracy
#                   (labels: tolerance), zfp_matched and zfp_interp as their own markers.
#                   Rows with PSNR = inf (wvol_lossless, zstd, ...) are drawn on a dashed
#                   ceiling at the top edge, a few dB above the largest finite PSNR, with the
#                   tick "∞" and a label each; the numeric ticks stop below the ceiling, so no
#                   number is claimed for them.
#   speed-DATASET   two panels: decode and encode throughput (MB/s, log) against PSNR.
#                   Filled markers and solid lines: 1 thread; hollow markers and dashed lines:
#                   all threads, where measured. Lossless rows sit right of a dashed separator
#                   at the right edge, under the tick "∞", one slot each (named in the key).
#   maxerr-DATASET  max abs error (log) against bits/voxel: wvol, zfp, zfp_matched, zfp_interp,
#                   plus the zfp tolerance of each zfp row as a dashed "tolerance bound" line:
#                   zfp's fixed-accuracy mode bounds the max error by its tolerance, wvol's
#                   coefficient thresholding has no such bound. Zero errors (lossless rows)
#                   cannot be drawn on a log axis and are left out (the chart says so).
#   render-DATASET  only if rows with method "render" exist (otherwise skipped silently):
#                   render time against image PSNR, one point per setting keep=K. For these
#                   rows psnr_db is the PSNR of the rendered image against a reference render
#                   and decode_mbps_1t holds the render time in milliseconds (not MB/s); the
#                   other measurement columns are ignored. An "inf" image PSNR goes to a "∞"
#                   tick at the right edge.
# Charts whose methods are all absent (for example no zfp rows because zfp was not built) lose
# those curves and nothing else; a chart with nothing to draw is skipped with a message.
# Limitations: setting strings must not contain double quotes; the row identity used for the
# lossless points is the line number, so the CSV must not contain blank lines.

if (!exists("csv")) {
    print "usage: gnuplot -e \"csv='DIR/results.csv'; outdir='DIR'; dataset='NAME'\" bench/charts.gp"
    exit status 2
}
if (!exists("outdir")) { outdir = "." }
set encoding utf8
set datafile separator ","
# Rows of other methods are filtered out by evaluating to NaN; "missing NaN" makes gnuplot skip
# them instead of breaking the curve there (rows of different methods may be interleaved).
set datafile missing NaN

# ---------------------------------------------------------------- helpers
fin(x) = (x == x) && (abs(x) < 1e300)                  # finite (not NaN, not inf)
num(c) = valid(c) ? column(c) : NaN                   # NaN for an empty field
pos(c) = (valid(c) && fin(column(c)) && column(c) > 0) ? column(c) : NaN
isinf(c) = valid(c) && (column(c) > 1e300)            # psnr_db "inf"
inds(d) = strcol(1) eq dataset
sel(m) = (strcol(1) eq dataset) && (strcol(2) eq m)
afteq(s) = (strstrt(s, "=") > 0) ? s[strstrt(s, "=") + 1:] : s
keeplab(s) = (strstrt(s, "keep=") == 1) ? (afteq(s) . "%") : s
tollab(d) = valid(4) ? sprintf("tol %g", column(4)) : strcol(3)
g(x) = fin(x) ? sprintf("%.10g", x) : "NaN"
J(a, b) = (a eq "") ? b : (a . ", " . b)
tstep(span) = (span > 80) ? 20 : (span > 40) ? 10 : (span > 16) ? 5 : (span > 8) ? 2 : 1
# N = number of rows of the file for which the expression cond is true
# (stats filters by the current ranges: all counts are taken before the first chart, and
# the ranges are reset here anyway)
nrows(cond) = sprintf('set autoscale; unset logscale; undefine STATS_*; stats csv skip 1 using ((%s) ? 1 : 0) nooutput; N = exists("STATS_sum") ? int(STATS_sum) : 0', cond)
# MIN/MAX of an expression over the rows where it is finite (call only when N > 0)
range(expr) = sprintf('set autoscale; unset logscale; stats csv skip 1 using (%s) nooutput; MIN = STATS_min; MAX = STATS_max', expr)

if (!exists("dataset")) {
    stats csv skip 1 every ::0::0 using (dataset = strcol(1), 0) nooutput
    print sprintf("charts.gp: no dataset given, using the first row's: %s", dataset)
}
eval nrows('inds(0)')
if (N == 0) {
    print sprintf("charts.gp: no rows for dataset '%s' in %s", dataset, csv)
    exit status 1
}

# ---------------------------------------------------------------- contenders and styles
# lossy methods: i = 1..4; line style i (1 thread, filled), 10+i (all threads, hollow)
nM = 5
array MN[nM] = ["wvol", "zfp", "zfp_matched", "zfp_interp", "wvol_zstd"]
array MT[nM] = ["wvol (labels: keep %)", "zfp fixed accuracy (labels: tolerance)", "zfp, size matched to wvol", "zfp_interp", "wvol, zstd stage (2.x files: the codec before format 3)"]
array MS[nM] = ["wvol", "zfp", "zfp matched", "zfp_interp", "wvol zstd"]
array MC[nM] = ["#0072B2", "#D55E00", "#AA3377", "#009E73", "#56B4E9"]
array MP[nM] = [7, 5, 9, 13, 11]                       # filled circle, square, triangle, diamond, inverted triangle
array ML[nM] = [1, 1, 0, 1, 1]                         # 1: curve with points, 0: points only
styles = ''
do for [i=1:nM] {
    styles = styles . sprintf('set style line %d lc rgb "%s" lw 2 pt %d ps 1.3; ', i, MC[i], MP[i])
    styles = styles . sprintf('set style line %d lc rgb "%s" lw 1.5 dt 2 pt %d ps 1.3; ', 10 + i, MC[i], MP[i] - 1)
}
# INIT: run before each chart (reset clears what the previous chart set)
INIT = 'reset; set datafile separator ","; set datafile missing NaN; set encoding utf8; set grid lc rgb "#d8d8d8"; set border lw 1.2; set tics nomirror; set key opaque box lc rgb "#bbbbbb" samplen 2.5 spacing 1.15; ' . styles

# counts: rows of method i usable on each chart
array NRD[nM]; array NME[nM]; array NSP[4 * nM]        # NSP[(i-1)*4 + k]: k = 1..4 for columns 12..15
do for [i=1:nM] {
    eval nrows(sprintf('sel("%s") && fin(num(7)) && fin(num(9))', MN[i])); NRD[i] = N
    eval nrows(sprintf('sel("%s") && fin(num(7)) && fin(pos(11))', MN[i])); NME[i] = N
    do for [k=1:4] {
        eval nrows(sprintf('sel("%s") && fin(num(9)) && fin(pos(%d))', MN[i], 11 + k)); NSP[(i - 1) * 4 + k] = N
    }
}
eval nrows('sel("zfp") && fin(num(7)) && fin(pos(4))'); NTOL = N
eval nrows('sel("zfp_matched") && fin(num(7)) && fin(pos(4))'); NTOLM = N

eval nrows('inds(0) && strcol(2) ne "render" && valid(11) && num(11) <= 0'); NZERO = N
# render rows (see chart 4)
eval nrows('sel("render") && fin(num(9)) && fin(pos(14))'); NR = N
eval nrows('sel("render") && isinf(9) && fin(pos(14))'); NRI = N
if (NR > 0) { eval range('(sel("render") && fin(num(9)) && fin(pos(14))) ? num(9) : NaN'); rminf = MIN; rmaxf = MAX } \
else        { rminf = 30; rmaxf = 40 }
if (NR + NRI > 0) { eval range('(sel("render") && (fin(num(9)) || isinf(9))) ? pos(14) : NaN'); rtmax = MAX }

# finite PSNR and bits/voxel of the non-render rows
FINPSNR = 'inds(0) && strcol(2) ne "render" && fin(num(9))'
eval nrows(FINPSNR); NFIN = N
if (NFIN > 0) { eval range(sprintf('(%s) ? num(9) : NaN', FINPSNR)); minf = MIN; maxf = MAX } else { minf = 40; maxf = 60 }
eval nrows('inds(0) && strcol(2) ne "render" && fin(num(7))'); NBPV = N
if (NBPV > 0) { eval range('(inds(0) && strcol(2) ne "render" && fin(num(7))) ? num(7) : NaN'); maxbpv = MAX } else { maxbpv = 1 }

# ---------------------------------------------------------------- lossless rows (PSNR = inf)
LLCOND = 'inds(0) && strcol(2) ne "render" && isinf(9)'
eval nrows(LLCOND); nLL = N
nA = (nLL > 0) ? nLL : 1
array LLROW[nA]; array LLX[nA]; array LLM[nA]; array LLS[nA]; array LLL[nA]; array LLC[nA]; array LLP[nA]
array LLSP[4 * nA]                                     # LLSP[(j-1)*4 + k]: columns 11 + k
if (nLL > 0) {
    LLCMD = ''
    stats csv skip 1 using ((@LLCOND) ? (LLCMD = LLCMD . sprintf('j = j + 1; LLROW[j] = %d; LLX[j] = %s; LLM[j] = "%s"; LLS[j] = "%s"; LLSP[4*j-3] = %s; LLSP[4*j-2] = %s; LLSP[4*j-1] = %s; LLSP[4*j] = %s; ', $0, g(num(7)), strcol(2), strcol(3), g(pos(12)), g(pos(13)), g(pos(14)), g(pos(15))), 1) : 0) nooutput
    j = 0
    eval LLCMD
    LLCOLORS = "#222222 #E69F00 #56B4E9 #999933 #882255"
    LLPTS = "11 13 9 5 15"
    nz = 0
    do for [j=1:nLL] {
        if (LLM[j] eq "wvol_lossless") {
            LLL[j] = "wvol lossless"; LLC[j] = MC[1]; LLP[j] = 15
        } else {
            nz = nz + 1
            LLL[j] = (LLM[j] eq "zstd") ? ("zstd -" . afteq(LLS[j])) : (LLM[j] . " " . LLS[j])
            LLC[j] = word(LLCOLORS, (nz - 1) % 5 + 1); LLP[j] = int(word(LLPTS, (nz - 1) % 4 + 1))
        }
    }
}

LLLONG(j) = (strstrt(LLL[j], "lossless") > 0) ? LLL[j] : (LLL[j] . " (lossless)")

# ---------------------------------------------------------------- output
TERM(f) = (f eq "png") ? 'set terminal pngcairo size 1000,700 noenhanced font "DejaVu Sans,11"' \
                       : 'set terminal svg size 1000,700 noenhanced font "DejaVu Sans,12" background "white"'
EMIT = 'do for [fmt in "png svg"] { eval TERM(fmt); OUTF = sprintf("%s/%s-%s.%s", outdir, CHART, dataset, fmt); set output OUTF; eval CMD; unset output; print "charts.gp: wrote " . OUTF }'
TITLEFONT = 'font ",14"'
# single charts: the key sits in its own strip under the x label, so it never covers data
KEYBELOW = 'set bmargin at screen 0.17; set key at screen 0.5, screen 0.015 center bottom horizontal maxcols 3 Left reverse width 1 font ",10"'

# ================================================================ 1. rate-distortion
P = ''
do for [i=1:nM] {
    if (NRD[i] > 0) {
        U = sprintf('csv skip 1 using ((sel("%s") && fin(num(7)) && fin(num(9))) ? num(7) : NaN):(num(9))', MN[i])
        if (ML[i]) { P = J(P, U . sprintf(' smooth unique with linespoints ls %d title "%s"', i, MT[i])) } \
        else       { P = J(P, U . sprintf(' with points ls %d ps 1.6 title "%s"', i, MT[i])) }
        if (MN[i] eq "wvol") { P = J(P, U . sprintf(':(keeplab(strcol(3))) with labels offset char 0.8,-0.35 left font ",9" tc rgb "%s" notitle', MC[i])) }
        if (MN[i] eq "zfp")  { P = J(P, U . sprintf(':(tollab(0)) with labels offset char 0.7,-0.75 left font ",9" tc rgb "%s" notitle', MC[i])) }
    }
}
ylo = floor((minf - 2) / 5.0) * 5
D = (maxf - ylo > 5) ? (maxf - ylo) : 5
xhi = maxbpv * 1.1
if (nLL > 0) {
    fr = (0.04 < 0.6 / (nLL + 1.5)) ? 0.04 : 0.6 / (nLL + 1.5)
    span = D / (1 - (nLL + 1.5) * fr)
    dY = fr * span                                    # one label row
    ceil = maxf + (nLL + 1) * dY                      # the lossless ceiling
    yhi = ceil + 0.6 * dY
    # labels hang from the ceiling on leader lines, one row each, ranked so that no leader
    # crosses a label: they extend left unless the lossless points are near the left edge
    minllx = LLX[1]
    do for [j=1:nLL] { if (LLX[j] < minllx) { minllx = LLX[j] } }
    goleft = (minllx >= 0.3 * xhi)
    RDLAB = ''
    do for [a=1:nLL] {
        r = 0
        do for [b=1:nLL] { if (LLX[b] < LLX[a] || (LLX[b] == LLX[a] && b < a)) { r = r + 1 } }
        r = goleft ? r + 1 : nLL - r
        yl = ceil - r * dY
        RDLAB = RDLAB . sprintf('set arrow from %.10g, %.10g to %.10g, %.10g nohead lc rgb "#888888" lw 1 back; ', LLX[a], ceil, LLX[a], yl)
        RDLAB = RDLAB . sprintf('set label "%s" at %.10g, %.10g %s offset char %s,0 font ",10" tc rgb "%s" front; ', LLLONG(a), LLX[a], yl, goleft ? "right" : "left", goleft ? "-0.4" : "0.4", LLC[a])
        P = J(P, sprintf('csv skip 1 using (($0) == %d ? %.10g : NaN):(%.10g) with points pt %d ps 1.8 lc rgb "%s" notitle', LLROW[a], LLX[a], ceil, LLP[a], LLC[a]))
    }
    P = J(P, 'keyentry with lines dt 2 lw 1.5 lc rgb "#666666" title "lossless: PSNR = ∞ (drawn at the top edge)"')
} else {
    yhi = maxf + 0.08 * D
}
if (P eq '') {
    print "charts.gp: no rate-distortion data, rd chart skipped"
} else {
    eval INIT
    set title sprintf("Rate-distortion: %s", dataset) @TITLEFONT
    set xlabel "bits per voxel (compressed size)"
    set ylabel "PSNR (dB)"
    set xrange [0:xhi]
    set yrange [ylo:yhi]
    eval KEYBELOW
    st = tstep(maxf - ylo)
    if (nLL > 0) {
        set ytics ylo, st, ceil - 1.2 * dY
        set ytics add ("∞" ceil)
        set arrow from graph 0, first ceil to graph 1, first ceil nohead dt 2 lw 1.5 lc rgb "#666666" back
        eval RDLAB
    } else {
        set ytics st
    }
    CHART = "rd"; CMD = 'plot ' . P
    eval EMIT
}

# ================================================================ 2. speed against accuracy
xlo = floor((minf - 1) / 5.0) * 5
W = (maxf - xlo > 5) ? (maxf - xlo) : 5
if (nLL > 0) {
    dX = 0.06 * W
    xsep = maxf + 0.035 * W
    xhis = xsep + (nLL + 0.8) * dX
} else {
    xhis = maxf + 0.035 * W
}
slot(j) = xsep + j * dX
SP = ''
do for [pnl=1:2] {
    c1 = (pnl == 1) ? 14 : 12
    k1 = c1 - 11
    Q = ''
    do for [i=1:nM] {
        do for [t=0:1] {
            if (NSP[(i - 1) * 4 + k1 + t] > 0) {
                U = sprintf('csv skip 1 using ((sel("%s") && fin(num(9)) && fin(pos(%d))) ? num(9) : NaN):(pos(%d))', MN[i], c1 + t, c1 + t)
                if (ML[i]) { Q = J(Q, U . sprintf(' smooth unique with linespoints ls %d notitle', t ? 10 + i : i)) } \
                else       { Q = J(Q, U . sprintf(' with points ls %d ps 1.6 notitle', t ? 10 + i : i)) }
            }
        }
    }
    do for [j=1:nLL] {
        do for [t=0:1] {
            if (fin(LLSP[(j - 1) * 4 + k1 + t])) {
                Q = J(Q, sprintf('csv skip 1 using (($0) == %d ? %.10g : NaN):(%.10g) with points pt %d ps 1.7 lw 1.5 lc rgb "%s" notitle', LLROW[j], slot(j), LLSP[(j - 1) * 4 + k1 + t], LLP[j] - t, LLC[j]))
            }
        }
    }
    if (pnl == 1) { QD = Q } else { QE = Q }
}
if (QD eq '' && QE eq '') {
    print "charts.gp: no throughput data, speed chart skipped"
} else {
    # the shared key, drawn by the left panel: every contender present in either panel
    K = ''
    do for [i=1:nM] {
        if (NSP[(i - 1) * 4 + 1] + NSP[(i - 1) * 4 + 2] + NSP[(i - 1) * 4 + 3] + NSP[(i - 1) * 4 + 4] > 0) {
            K = J(K, sprintf('keyentry with %s ls %d title "%s"', ML[i] ? "linespoints" : "points", i, MS[i]))
        }
    }
    do for [j=1:nLL] {
        if (fin(LLSP[4 * j - 3]) || fin(LLSP[4 * j - 2]) || fin(LLSP[4 * j - 1]) || fin(LLSP[4 * j])) {
            K = J(K, sprintf('keyentry with points pt %d ps 1.7 lc rgb "%s" title "%s"', LLP[j], LLC[j], LLLONG(j)))
        }
    }
    K = J(K, 'keyentry with linespoints lw 2 pt 7 ps 1.3 lc rgb "#444444" title "filled, solid: 1 thread"')
    K = J(K, 'keyentry with linespoints lw 1.5 dt 2 pt 6 ps 1.3 lc rgb "#444444" title "hollow, dashed: all threads"')
    SETX = sprintf('set xrange [%.10g:%.10g]; set xtics %.10g, %g, %.10g; set xlabel "PSNR (dB)"; ', xlo, xhis, xlo, tstep(W), maxf)
    if (nLL > 0) {
        SETX = SETX . sprintf('set xtics add ("∞" %.10g); set arrow 1 from %.10g, graph 0 to %.10g, graph 1 nohead dt 2 lw 1.5 lc rgb "#666666" back; ', xsep + (nLL + 0.8) * dX / 2, xsep, xsep)
        SETX = SETX . sprintf('set label 1 "lossless" at %.10g, graph 1 center offset 0,0.6 font ",10" tc rgb "#444444"; ', xsep + (nLL + 0.8) * dX / 2)
    }
    EMPTY = 'set yrange [1:10]; set label 2 "not measured" at graph 0.5, graph 0.5 center; plot NaN notitle'
    # two panels side by side, then a full-width strip that holds only the shared key
    CMD = 'set multiplot title sprintf("Throughput against accuracy: %s", dataset) ' . TITLEFONT . '; unset key; '
    CMD = CMD . SETX . 'set logscale y; set format y "%g"; set mytics 10; set grid mytics lc rgb "#d8d8d8", lc rgb "#eeeeee"; '
    CMD = CMD . 'set tmargin at screen 0.87; set bmargin at screen 0.23; set lmargin at screen 0.085; set rmargin at screen 0.485; '
    CMD = CMD . 'set title "decode"; set ylabel "decode throughput (MB/s of original voxels)"; '
    CMD = CMD . ((QD eq '') ? EMPTY : 'plot ' . QD) . '; '
    CMD = CMD . 'unset label 2; set autoscale y; set lmargin at screen 0.585; set rmargin at screen 0.985; '
    CMD = CMD . 'set title "encode"; set ylabel "encode throughput (MB/s of original voxels)"; '
    CMD = CMD . ((QE eq '') ? EMPTY : 'plot ' . QE) . '; '
    CMD = CMD . 'unset title; unset label; unset arrow; unset xlabel; unset ylabel; unset tics; unset border; unset grid; unset logscale; '
    CMD = CMD . 'set tmargin at screen 0.125; set bmargin at screen 0.005; set lmargin at screen 0.01; set rmargin at screen 0.99; '
    CMD = CMD . 'set key inside center center horizontal maxcols 4 Left reverse width 1 font ",10"; '
    CMD = CMD . 'set xrange [0:1]; set yrange [0:1]; plot NaN notitle, ' . K . '; unset multiplot'
    eval INIT
    CHART = "speed"
    eval EMIT
}

# ================================================================ 3. max abs error
P = ''
do for [i=1:nM] {
    if (NME[i] > 0) {
        U = sprintf('csv skip 1 using ((sel("%s") && fin(num(7)) && fin(pos(11))) ? num(7) : NaN):(pos(11))', MN[i])
        if (ML[i]) { P = J(P, U . sprintf(' smooth unique with linespoints ls %d title "%s max error"', i, MS[i])) } \
        else       { P = J(P, U . sprintf(' with points ls %d ps 1.6 title "%s max error"', i, MS[i])) }
        if (MN[i] eq "wvol") { P = J(P, U . sprintf(':(keeplab(strcol(3))) with labels offset char 0.7,0.75 left font ",9" tc rgb "%s" notitle', MC[i])) }
    }
}
if (NTOL > 0) {
    P = J(P, sprintf('csv skip 1 using ((sel("zfp") && fin(num(7))) ? num(7) : NaN):(pos(4)) smooth unique with linespoints dt 2 lw 1.5 pt 2 ps 1.4 lc rgb "%s" title "zfp tolerance bound (max error ≤ tol)"', MC[2]))
    P = J(P, sprintf('csv skip 1 using ((sel("zfp") && fin(num(7)) && fin(pos(4))) ? num(7) : NaN):(pos(4)):(tollab(0)) with labels offset char 0.7,0.7 left font ",9" tc rgb "%s" notitle', MC[2]))
}
if (NTOLM > 0) {
    P = J(P, sprintf('csv skip 1 using ((sel("zfp_matched") && fin(num(7))) ? num(7) : NaN):(pos(4)) with points pt 2 ps 1.6 lw 2 lc rgb "%s" title "zfp matched: its tolerance (bound)"', MC[3]))
}
if (P eq '') {
    print "charts.gp: no max-error data, maxerr chart skipped"
} else {
    eval INIT
    set label 2 sprintf("Max abs error against rate: %s", dataset) at screen 0.5, screen 0.965 center @TITLEFONT
    set xlabel "bits per voxel (compressed size)"
    set ylabel "max abs error (voxel units, log scale)"
    set logscale y
    set format y "%g"
    set grid mytics lc rgb "#d8d8d8", lc rgb "#eeeeee"
    set xrange [0:xhi]
    eval KEYBELOW
    set tmargin at screen 0.86
    NOTE = "zfp's fixed-accuracy mode guarantees max error ≤ tolerance; wvol's coefficient thresholding (keep %) has no max-error bound."
    if (NZERO > 0) { NOTE = NOTE . sprintf("\n%d row(s) with max error 0 (lossless) cannot be drawn on the log axis and are left out.", NZERO) }
    set label 1 NOTE at screen 0.5, screen 0.922 center font ",10" tc rgb "#333333"
    CHART = "maxerr"; CMD = 'plot ' . P
    eval EMIT
}

# ================================================================ 4. render (hook)
# Rows: method "render", setting keep=K, psnr_db = image PSNR against a reference render,
# decode_mbps_1t = render time in ms.
if (NR + NRI > 0) {
    rxlo = floor((rminf - 1) / 5.0) * 5
    RW = (rmaxf - rxlo > 5) ? (rmaxf - rxlo) : 5
    rceil = rmaxf + 0.1 * RW
    rxhi = (NRI > 0) ? rceil + 0.06 * RW : rmaxf + 0.05 * RW
    P = ''
    if (NR > 0) {
        U = 'csv skip 1 using ((sel("render") && fin(num(9)) && fin(pos(14))) ? num(9) : NaN):(pos(14))'
        P = J(P, U . ' smooth unique with linespoints ls 1 title "wvol (labels: keep %)"')
        P = J(P, U . sprintf(':(keeplab(strcol(3))) with labels offset char 0.7,0.8 left font ",9" tc rgb "%s" notitle', MC[1]))
    }
    if (NRI > 0) {
        U = sprintf('csv skip 1 using ((sel("render") && isinf(9) && fin(pos(14))) ? %.10g : NaN):(pos(14))', rceil)
        P = J(P, U . sprintf(' with points pt 15 ps 1.8 lc rgb "%s" title "image identical to the reference (PSNR = ∞)"', MC[1]))
        P = J(P, U . sprintf(':(keeplab(strcol(3))) with labels offset char 0,1 center font ",9" tc rgb "%s" notitle', MC[1]))
    }
    eval INIT
    set title sprintf("Render time against image quality: %s", dataset) @TITLEFONT
    set xlabel "image PSNR against the reference render (dB)"
    set ylabel "render time (ms)"
    set xrange [rxlo:rxhi]
    set yrange [0:rtmax * 1.12]
    set xtics rxlo, tstep(RW), rmaxf
    if (NRI > 0) {
        set xtics add ("∞" rceil)
        set arrow from (rmaxf + rceil) / 2, graph 0 to (rmaxf + rceil) / 2, graph 1 nohead dt 2 lw 1.5 lc rgb "#666666" back
    }
    eval KEYBELOW
    CHART = "render"; CMD = 'plot ' . P
    eval EMIT
}
