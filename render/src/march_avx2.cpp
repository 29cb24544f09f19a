// march() eight rays at a time with AVX2 (march.h). A lane holds one live ray; a lane
// whose ray leaves the block or turns opaque takes the footprint's next one, so lanes stay
// busy however the rays' spans differ. Each round first moves every lane past samples in
// cells the transfer function hides (a few integer instructions for eight lanes), then
// takes one sample in every lane: the corner blend per lane (both z planes in one register),
// the table lookup, shading, compositing and termination across the eight. Every operation
// is the scalar kernel's, in its order, with no fused multiply-add (the renderer is built
// with -ffp-contract=off), so the two give the same image to the bit.
#include <bit>

#include "march.h"

#if defined(WVOL_SIMD_AVX2)
#include <immintrin.h>
#endif

namespace wvol::render::detail {

#if defined(WVOL_SIMD_AVX2)

bool avx2_kernel_runs() {
    static const bool runs = __builtin_cpu_supports("avx2");
    return runs;
}

namespace {

#define WVOL_AVX2 __attribute__((target("avx2")))

// The eight lanes' rays and pixels, as arrays the rounds load and store.
struct alignas(32) Lanes {
    float ox[8], oy[8], oz[8], dx[8], dy[8], dz[8], vx[8], vy[8], vz[8];
    float r[8], g[8], b[8], a[8];
    int32_t k[8], k1[8];
    uint32_t pixel[8];
};

// Bit `c` (0..63, per lane) of `mask`.
WVOL_AVX2 inline __m256i mask_bit(uint64_t mask, __m256i c) {
    const __m256i lo = _mm256_set1_epi32(int(uint32_t(mask))),
                  hi = _mm256_set1_epi32(int(uint32_t(mask >> 32)));
    const __m256i bits = _mm256_or_si256(_mm256_srlv_epi32(lo, c),
                                         _mm256_srlv_epi32(hi, _mm256_sub_epi32(c, _mm256_set1_epi32(32))));
    return _mm256_cmpeq_epi32(_mm256_and_si256(bits, _mm256_set1_epi32(1)), _mm256_set1_epi32(1));
}

// The lanes' sample positions (Frame::at) and their voxels relative to the block.
struct Positions {
    __m256 x, y, z;
    __m256i lx, ly, lz, cell;
};
WVOL_AVX2 inline Positions positions(const Lanes& L, __m256i k, float dt, const int origin[3]) {
    const __m256 t = _mm256_mul_ps(_mm256_cvtepi32_ps(k), _mm256_set1_ps(dt));
    Positions p;
    p.x = _mm256_add_ps(_mm256_load_ps(L.ox), _mm256_mul_ps(t, _mm256_load_ps(L.dx)));
    p.y = _mm256_add_ps(_mm256_load_ps(L.oy), _mm256_mul_ps(t, _mm256_load_ps(L.dy)));
    p.z = _mm256_add_ps(_mm256_load_ps(L.oz), _mm256_mul_ps(t, _mm256_load_ps(L.dz)));
    // Positions are >= 0, so truncation is floor.
    p.lx = _mm256_sub_epi32(_mm256_cvttps_epi32(p.x), _mm256_set1_epi32(origin[0]));
    p.ly = _mm256_sub_epi32(_mm256_cvttps_epi32(p.y), _mm256_set1_epi32(origin[1]));
    p.lz = _mm256_sub_epi32(_mm256_cvttps_epi32(p.z), _mm256_set1_epi32(origin[2]));
    p.cell = _mm256_or_si256(_mm256_srli_epi32(p.lx, 2),
                             _mm256_or_si256(_mm256_slli_epi32(_mm256_srli_epi32(p.ly, 2), 2),
                                             _mm256_slli_epi32(_mm256_srli_epi32(p.lz, 2), 4)));
    return p;
}

// The corner quads at q in the planes z and z + 1.
WVOL_AVX2 inline __m256 planes(const float* q) {
    return _mm256_loadu2_m128(q + size_t(kCornerSide) * kCornerSide * 4, q);
}

// blend_corners() of one lane with its two z planes side by side: the x lerps of both
// planes at once, then the y lerp, then z in four lanes; each lerp the scalar one.
WVOL_AVX2 inline F4 blend_lane(const float* corners, int lx, int ly, int lz, float a, float b, float c) {
    constexpr size_t sy = size_t(kCornerSide) * 4, sz = size_t(kCornerSide) * kCornerSide * 4;
    const float* g = corners + size_t(lz) * sz + size_t(ly) * sy + size_t(lx) * 4;
    const __m256 wa = _mm256_set1_ps(a), wb = _mm256_set1_ps(b);
    const __m256 c00 = planes(g), c10 = planes(g + 4), c01 = planes(g + sy), c11 = planes(g + sy + 4);
    const __m256 x0 = _mm256_add_ps(c00, _mm256_mul_ps(wa, _mm256_sub_ps(c10, c00)));
    const __m256 x1 = _mm256_add_ps(c01, _mm256_mul_ps(wa, _mm256_sub_ps(c11, c01)));
    const __m256 y = _mm256_add_ps(x0, _mm256_mul_ps(wb, _mm256_sub_ps(x1, x0)));
    const __m128 y0 = _mm256_castps256_ps128(y), y1 = _mm256_extractf128_ps(y, 1);
    const __m128 r = _mm_add_ps(y0, _mm_mul_ps(_mm_set1_ps(c), _mm_sub_ps(y1, y0)));
    F4 out;
    std::memcpy(&out, &r, sizeof out);
    return out;
}

// Lanes i and i + 4's quads, side by side. (Lambdas do not take a function's target.)
WVOL_AVX2 inline __m256 pair(const F4 q[8], int i) {
    __m128 lo, hi;
    std::memcpy(&lo, &q[i], 16);
    std::memcpy(&hi, &q[i + 4], 16);
    return _mm256_set_m128(hi, lo);
}

// (dx, dy, dz, value) of eight lanes, one F4 each, as four vectors of eight.
WVOL_AVX2 inline void transpose(const F4 q[8], __m256& x, __m256& y, __m256& z, __m256& w) {
    const __m256 r0 = pair(q, 0), r1 = pair(q, 1), r2 = pair(q, 2), r3 = pair(q, 3);
    const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
    const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
    x = _mm256_shuffle_ps(t0, t2, 0x44);
    y = _mm256_shuffle_ps(t0, t2, 0xEE);
    z = _mm256_shuffle_ps(t1, t3, 0x44);
    w = _mm256_shuffle_ps(t1, t3, 0xEE);
}

// Eight rows of eight floats, transposed in place: row i becomes column i.
WVOL_AVX2 inline void transpose8(__m256 r[8]) {
    __m256 t[8], u[8];
    for (int i = 0; i < 8; i += 2) {
        t[i] = _mm256_unpacklo_ps(r[i], r[i + 1]);
        t[i + 1] = _mm256_unpackhi_ps(r[i], r[i + 1]);
    }
    for (int i = 0; i < 8; i += 4) {
        u[i] = _mm256_shuffle_ps(t[i], t[i + 2], 0x44);
        u[i + 1] = _mm256_shuffle_ps(t[i], t[i + 2], 0xEE);
        u[i + 2] = _mm256_shuffle_ps(t[i + 1], t[i + 3], 0x44);
        u[i + 3] = _mm256_shuffle_ps(t[i + 1], t[i + 3], 0xEE);
    }
    for (int i = 0; i < 4; ++i) {
        r[i] = _mm256_permute2f128_ps(u[i], u[i + 4], 0x20);
        r[i + 4] = _mm256_permute2f128_ps(u[i], u[i + 4], 0x31);
    }
}

// TfTable::at_linear4() of eight values: (r, g, b, a) as four vectors.
WVOL_AVX2 inline void classify(const TfTable::Linear& lut, __m256 v, __m256 e[4]) {
    __m256 t = _mm256_mul_ps(_mm256_sub_ps(v, _mm256_set1_ps(lut.lo)), _mm256_set1_ps(lut.scale));
    t = _mm256_max_ps(t, _mm256_setzero_ps());  // t > 0 ? t : 0, NaN -> 0, as at_linear4
    t = _mm256_min_ps(t, _mm256_set1_ps(lut.last));
    const __m256i i = _mm256_cvttps_epi32(t);
    const __m256 frac = _mm256_sub_ps(t, _mm256_cvtepi32_ps(i));
    alignas(32) int32_t at[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(at), i);
    __m256 rows[8];  // entries i and i + 1 of each lane
    for (int l = 0; l < 8; ++l) rows[l] = _mm256_loadu_ps(&lut.entries[at[l]].r);
    transpose8(rows);
    for (int c = 0; c < 4; ++c)
        e[c] = _mm256_add_ps(rows[c], _mm256_mul_ps(frac, _mm256_sub_ps(rows[c + 4], rows[c])));
}

// The lit colour of the lanes' TF entries (r, g, b), shade_composite()'s shading.
WVOL_AVX2 inline void shade(const Shading& sh, const float inv_sp[3], const Lanes& L, __m256 gx, __m256 gy,
                            __m256 gz, __m256& r, __m256& g, __m256& b) {
    const __m256 half = _mm256_set1_ps(0.5f);
    gx = _mm256_mul_ps(_mm256_mul_ps(gx, half), _mm256_set1_ps(inv_sp[0]));
    gy = _mm256_mul_ps(_mm256_mul_ps(gy, half), _mm256_set1_ps(inv_sp[1]));
    gz = _mm256_mul_ps(_mm256_mul_ps(gz, half), _mm256_set1_ps(inv_sp[2]));
    const __m256 gg =
        _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(gx, gx), _mm256_mul_ps(gy, gy)), _mm256_mul_ps(gz, gz));
    const __m256 dv = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(gx, _mm256_load_ps(L.vx)), _mm256_mul_ps(gy, _mm256_load_ps(L.vy))),
        _mm256_mul_ps(gz, _mm256_load_ps(L.vz)));
    const __m256 adv = _mm256_andnot_ps(_mm256_set1_ps(-0.0f), dv);
    // inv_sqrt(): the estimate and one Newton step, as the scalar kernel rounds it.
    const __m256 y = _mm256_rsqrt_ps(gg);
    const __m256 inv = _mm256_mul_ps(
        y, _mm256_sub_ps(_mm256_set1_ps(1.5f), _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(half, gg), y), y)));
    // Lanes with gg <= 1e-12 are blended away below, but their index must stay in the
    // table: a subnormal gg gives inv = -inf, NaN gives NaN. The lower clamp leaves the other
    // lanes as they are (their nl is >= 0), and min() maps NaN to 1.
    const __m256 nl =
        _mm256_max_ps(_mm256_min_ps(_mm256_mul_ps(adv, inv), _mm256_set1_ps(1.0f)), _mm256_setzero_ps());
    const __m256 lit_nl =
        _mm256_add_ps(_mm256_set1_ps(sh.ambient), _mm256_mul_ps(_mm256_set1_ps(sh.diffuse), nl));
    const __m256i at = _mm256_cvttps_epi32(
        _mm256_add_ps(_mm256_mul_ps(nl, _mm256_set1_ps(float(Shading::kSpecularSteps))), half));
    // Eight loads: a gather is slower on some CPUs (AMD Zen) than what it saves.
    alignas(32) int32_t idx[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(idx), at);
    const float* table = sh.specular_table.data();
    const __m256 spec_nl = _mm256_setr_ps(table[idx[0]], table[idx[1]], table[idx[2]], table[idx[3]],
                                          table[idx[4]], table[idx[5]], table[idx[6]], table[idx[7]]);
    const __m256 lit_flat = _mm256_set1_ps(sh.ambient + sh.diffuse);
    const __m256 tilted = _mm256_cmp_ps(gg, _mm256_set1_ps(1e-12f), _CMP_GT_OQ);
    const __m256 lit = _mm256_blendv_ps(lit_flat, lit_nl, tilted);
    const __m256 spec = _mm256_and_ps(spec_nl, tilted);
    r = _mm256_add_ps(_mm256_mul_ps(r, lit), spec);
    g = _mm256_add_ps(_mm256_mul_ps(g, lit), spec);
    b = _mm256_add_ps(_mm256_mul_ps(b, lit), spec);
}

// A colour channel of the lanes in `shown` gets weight times its lit colour.
WVOL_AVX2 inline void composite(float* channel, __m256 weight, __m256 c, __m256 shown) {
    const __m256 v = _mm256_load_ps(channel);
    _mm256_store_ps(channel, _mm256_blendv_ps(v, _mm256_add_ps(v, _mm256_mul_ps(weight, c)), shown));
}

// One sample in every lane of `take` (all at samples their cells may show): blend,
// classify, shade and composite. Returns the lanes whose pixels reached `ert`.
WVOL_AVX2 int sample_round(const Frame& f, Lanes& L, const Positions& p, __m256i take, const float* corners) {
    alignas(32) int32_t lx[8], ly[8], lz[8];
    alignas(32) float fa[8], fb[8], fc[8];
    // Lanes not taking a sample read corner 0 with weight 0 and are masked out below.
    _mm256_store_si256(reinterpret_cast<__m256i*>(lx), _mm256_and_si256(p.lx, take));
    _mm256_store_si256(reinterpret_cast<__m256i*>(ly), _mm256_and_si256(p.ly, take));
    _mm256_store_si256(reinterpret_cast<__m256i*>(lz), _mm256_and_si256(p.lz, take));
    const __m256 takef = _mm256_castsi256_ps(take);
    _mm256_store_ps(fa,
                    _mm256_and_ps(_mm256_sub_ps(p.x, _mm256_cvtepi32_ps(_mm256_cvttps_epi32(p.x))), takef));
    _mm256_store_ps(fb,
                    _mm256_and_ps(_mm256_sub_ps(p.y, _mm256_cvtepi32_ps(_mm256_cvttps_epi32(p.y))), takef));
    _mm256_store_ps(fc,
                    _mm256_and_ps(_mm256_sub_ps(p.z, _mm256_cvtepi32_ps(_mm256_cvttps_epi32(p.z))), takef));
    F4 vg[8];
#pragma GCC unroll 8
    for (int i = 0; i < 8; ++i) vg[i] = blend_lane(corners, lx[i], ly[i], lz[i], fa[i], fb[i], fc[i]);
    __m256 gx, gy, gz, val, e[4];
    transpose(vg, gx, gy, gz, val);
    classify(f.lut.linear(), val, e);
    __m256 &er = e[0], &eg = e[1], &eb = e[2], &ea = e[3];
    const __m256 shown = _mm256_and_ps(takef, _mm256_cmp_ps(ea, _mm256_setzero_ps(), _CMP_GT_OQ));
    const int shaded = _mm256_movemask_ps(shown);
    if (shaded) {
        if (f.shading.on) shade(f.shading, f.inv_sp, L, gx, gy, gz, er, eg, eb);
        const __m256 pa = _mm256_load_ps(L.a);
        const __m256 wgt = _mm256_mul_ps(_mm256_sub_ps(_mm256_set1_ps(1.0f), pa), ea);
        composite(L.r, wgt, er, shown);
        composite(L.g, wgt, eg, shown);
        composite(L.b, wgt, eb, shown);
        _mm256_store_ps(L.a, _mm256_blendv_ps(pa, _mm256_add_ps(pa, wgt), shown));
    }
    const __m256 opaque =
        _mm256_cmp_ps(_mm256_load_ps(L.a), _mm256_set1_ps(float(f.opt.ert_threshold)), _CMP_GE_OQ);
    return _mm256_movemask_ps(_mm256_and_ps(opaque, takef)) | shaded << 8;
}

}  // namespace

WVOL_AVX2 void march_avx2(const Frame& f, Worker& w, uint64_t b, uint32_t line) {
    const uint32_t T = f.opt.tile;
    Brick& brick = w.bricks.line(line);
    BrickTag& tag = w.bricks.tag(line);
    const uint64_t shows = tag.shows;
    const GridCoord go = f.src.grid.origin(b);
    const int origin[3] = {int(go.x), int(go.y), int(go.z)};
    const float dt = float(f.dt_mm);
    Lanes L{};
    size_t next = 0;
    int occupied = 0;
    uint64_t samples = 0, shaded = 0;
    // Lane i takes the next live ray, if any is left.
    auto load_lane = [&](int i) {
        if (next == w.live.size()) return;
        const Worker::LiveRay& lr = w.live[next++];
        const Ray& ray = w.rays[lr.pixel];
        L.ox[i] = ray.o.x, L.oy[i] = ray.o.y, L.oz[i] = ray.o.z;
        L.dx[i] = ray.d.x, L.dy[i] = ray.d.y, L.dz[i] = ray.d.z;
        L.vx[i] = ray.view.x, L.vy[i] = ray.view.y, L.vz[i] = ray.view.z;
        const Pixel px = w.pixels[lr.pixel];
        L.r[i] = px[0], L.g[i] = px[1], L.b[i] = px[2], L.a[i] = px[3];
        L.k[i] = int32_t(lr.k0), L.k1[i] = int32_t(lr.k1);
        L.pixel[i] = lr.pixel;
        occupied |= 1 << i;
    };
    // Lane i's ray is done with the block (or opaque): its pixel goes back.
    auto retire = [&](int i, bool opaque) {
        const uint32_t p = L.pixel[i];
        w.pixels[p] = Pixel{L.r[i], L.g[i], L.b[i], L.a[i]};
        if (opaque) {
            w.done[p] = 1;
            w.quad.set(p % T, p / T);
            ++w.stats.rays_terminated;
        }
        L.k[i] = L.k1[i] = 0;
        occupied &= ~(1 << i);
    };
    for (int i = 0; i < 8; ++i) load_lane(i);
    while (occupied) {
        // Move every lane past the samples in hidden cells.
        __m256i k = _mm256_load_si256(reinterpret_cast<const __m256i*>(L.k));
        const __m256i k1 = _mm256_load_si256(reinterpret_cast<const __m256i*>(L.k1));
        Positions p;
        __m256i live;
        for (;;) {
            live = _mm256_cmpgt_epi32(k1, k);
            p = positions(L, k, dt, origin);
            const __m256i hidden = _mm256_andnot_si256(mask_bit(shows, p.cell), live);
            if (_mm256_testz_si256(hidden, hidden)) break;
            k = _mm256_sub_epi32(k, hidden);  // hidden lanes are -1
        }
        _mm256_store_si256(reinterpret_cast<__m256i*>(L.k), k);
        const int live_lanes = _mm256_movemask_ps(_mm256_castsi256_ps(live));
        if (const int ended = occupied & ~live_lanes) {
            for (int m = ended; m; m &= m - 1) {
                const int i = std::countr_zero(unsigned(m));
                retire(i, false);
                load_lane(i);
            }
            if (occupied & ~live_lanes) continue;  // new rays: move them past hidden cells first
        }
        if (!live_lanes) continue;
        // Fill the corner quads of cells sampled for the first time.
        const __m256i unready = _mm256_andnot_si256(mask_bit(tag.corners_ready, p.cell), live);
        if (!_mm256_testz_si256(unready, unready)) {
            alignas(32) int32_t cells[8];
            _mm256_store_si256(reinterpret_cast<__m256i*>(cells), p.cell);
            for (int m = _mm256_movemask_ps(_mm256_castsi256_ps(unready)); m; m &= m - 1) {
                const int c = cells[std::countr_zero(unsigned(m))];
                if (tag.corners_ready >> c & 1) continue;
                fill_cell_corners(brick.voxels, brick.corners, c);
                tag.corners_ready |= uint64_t(1) << c;
            }
        }
        const int result = sample_round(f, L, p, live, brick.corners);
        samples += unsigned(std::popcount(unsigned(live_lanes)));
        shaded += unsigned(std::popcount(unsigned(result >> 8)));
        _mm256_store_si256(reinterpret_cast<__m256i*>(L.k), _mm256_sub_epi32(k, live));  // k + 1
        for (int m = result & 0xff; m; m &= m - 1) {
            const int i = std::countr_zero(unsigned(m));
            retire(i, true);
            load_lane(i);
        }
    }
    w.stats.samples += samples;
    w.stats.samples_at_level[0] += samples;
    w.stats.samples_shaded += shaded;
}

#else

bool avx2_kernel_runs() {
    return false;
}
void march_avx2(const Frame&, Worker&, uint64_t, uint32_t) {}

#endif

}  // namespace wvol::render::detail

namespace wvol::render {

bool kernel_available(Kernel kernel) {
    return kernel != Kernel::kAvx2 || detail::avx2_kernel_runs();
}

}  // namespace wvol::render
