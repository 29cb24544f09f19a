// How the per-tile loops are compiled (internal to wvol_render).
//
// The loops over a tile's pixels (render_tile, render_ray_order) are built twice, for
// x86-64-v3 (AVX2, FMA) and for the baseline, and the loader picks one for the CPU (GNU
// ifunc); elsewhere there is one build. Both renderers get the same clones, so on one
// machine they do the same arithmetic. The x86-64-v3 build fuses multiplies and adds, so
// what is inlined into a loop decides an image's bits: a loop's steps are
// WVOL_LOOP_STEP (always inlined, so built for each clone's target) and what they call
// per block or per tile out of line is built once, for the baseline.
#pragma once

#if defined(__x86_64__) && defined(__gnu_linux__) && !defined(__clang__) && \
    !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define WVOL_HOT_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define WVOL_HOT_CLONES
#endif

#define WVOL_LOOP_STEP [[gnu::always_inline]] inline
