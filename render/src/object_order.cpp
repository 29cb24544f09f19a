// The object-order tile loop. Its steps are WVOL_LOOP_STEP (clones.h): they run in both
// builds of render_tile; listing, sorting and bricks are called out of line.
#include "object_order.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "block_list.h"
#include "brick.h"
#include "clones.h"
#include "march.h"
#include "sampling.h"

namespace wvol::render::detail {
namespace {

// The tile's rays, blank pixels and an empty quadtree; pixels beyond the image edge
// count as opaque, so partial tiles can terminate.
WVOL_LOOP_STEP void begin_tile(const Frame& f, Worker& w, TileRect t) {
    const uint32_t T = f.opt.tile;
    w.rays.resize(size_t(T) * T);
    w.pixels.assign(size_t(T) * T, Pixel{0, 0, 0, 0});
    w.done.assign(size_t(T) * T, 0);
    w.quad.reset();
    for (uint32_t y = 0; y < T; ++y)
        for (uint32_t x = 0; x < T; ++x)
            if (x >= t.w || y >= t.h) w.quad.set(x, y);
    for (uint32_t y = 0; y < t.h; ++y)
        for (uint32_t x = 0; x < t.w; ++x) w.rays[size_t(y) * T + x] = f.ray(t.x0 + x, t.y0 + y);
}

// The tile-local rectangle [fx0, fx1) x [fy0, fy1) of pixels a box may cover, one pixel of
// margin for rounding; the whole tile when the box reaches behind the eye.
struct Footprint {
    uint32_t x0, y0, x1, y1;
};
WVOL_LOOP_STEP bool footprint(const Frame& f, V3 lo, V3 hi, TileRect t, Footprint& fp) {
    float x0, y0, x1, y1;
    if (!f.project_box(lo, hi, x0, y0, x1, y1)) {
        fp = {0, 0, t.w, t.h};
        return true;
    }
    const float lx0 = std::floor(x0) - 1 - float(t.x0), ly0 = std::floor(y0) - 1 - float(t.y0);
    const float lx1 = std::ceil(x1) + 1 - float(t.x0), ly1 = std::ceil(y1) + 1 - float(t.y0);
    if (lx1 <= 0 || ly1 <= 0 || lx0 >= float(t.w) || ly0 >= float(t.h)) return false;
    fp.x0 = uint32_t(std::max(0.0f, lx0));
    fp.y0 = uint32_t(std::max(0.0f, ly0));
    fp.x1 = uint32_t(std::min(float(t.w), lx1));
    fp.y1 = uint32_t(std::min(float(t.h), ly1));
    return fp.x0 < fp.x1 && fp.y0 < fp.y1;
}

// w.live: the footprint's rays not yet terminated that have samples in the box, before
// anything is decoded for it.
WVOL_LOOP_STEP void live_rays(const Frame& f, Worker& w, Footprint fp, V3 lo, V3 hi) {
    const uint32_t T = f.opt.tile;
    w.live.clear();
    for (uint32_t y = fp.y0; y < fp.y1; ++y)
        for (uint32_t x = fp.x0; x < fp.x1; ++x) {
            const size_t p = size_t(y) * T + x;
            if (w.done[p]) continue;
            int64_t k0, k1;
            if (!f.span(w.rays[p], lo, hi, k0, k1)) continue;
            // The samples inside the box are consecutive (positions move monotonically
            // along each axis): trim the span's slack once here, not per sample.
            while (k0 < k1 && !Frame::inside(f.at(w.rays[p], k0), lo, hi)) ++k0;
            while (k1 > k0 && !Frame::inside(f.at(w.rays[p], k1 - 1), lo, hi)) --k1;
            if (k0 < k1) w.live.push_back({uint32_t(p), k0, k1});
        }
}

// Bit c: a sample in cell c of block b may show. Such a sample interpolates voxels
// [4c, 4c + 5) of its block, inside cells c .. c + 1 on each axis, so the TF is asked
// about the joined ranges of those cells (LodPlan's, joined once: nothing is decoded).
// It depends on the block and the TF alone: computed once per frame and thread.
WVOL_LOOP_STEP uint64_t visible_cells(const Frame& f, const LodPlan& lod, Worker& w, uint64_t b) {
    if (w.cells_frame[b] == w.frame) return w.cells_of[b];
    const float* mn = lod.jmin + (b << lod.range_shift);
    const float* mx = lod.jmax + (b << lod.range_shift);
    uint64_t visible = 0;
    if (lod.range_shift == 0)  // one range for the block's cells
        visible = mn[0] <= mx[0] && f.lut.visible(mn[0], mx[0]) ? ~uint64_t(0) : 0;
    else
        for (uint32_t c = 0; c < kCellsPerBlock; ++c)
            if (mn[c] <= mx[c] && f.lut.visible(mn[c], mx[c])) visible |= uint64_t(1) << c;
    w.cells_of[b] = visible;
    w.cells_frame[b] = w.frame;
    return visible;
}

// The live rays through block b's brick, each in registers while it crosses the
// block; samples in cells whose voxels (and +1 neighbours) the TF hides are not taken.
WVOL_LOOP_STEP void march(const Frame& f, Worker& w, uint64_t b, uint32_t line) {
    const uint32_t T = f.opt.tile;
    const float ert = float(f.opt.ert_threshold);
    Brick& brick = w.bricks.line(line);
    BrickTag& tag = w.bricks.tag(line);
    const uint64_t shows = tag.shows;
    uint64_t& ready = tag.corners_ready;
    const GridCoord o = f.src.grid.origin(b);
    const int x0 = int(o.x), y0 = int(o.y), z0 = int(o.z);
    uint64_t samples = 0, shaded = 0;
    for (const Worker::LiveRay& lr : w.live) {
        const Ray& ray = w.rays[lr.pixel];
        Pixel px = w.pixels[lr.pixel];
        for (int64_t k = lr.k0; k < lr.k1; ++k) {
            const V3 s = f.at(ray, k);
            // Positions are >= 0, so truncation is floor.
            const int ix = int(s.x), iy = int(s.y), iz = int(s.z);
            const int lx = ix - x0, ly = iy - y0, lz = iz - z0;
            const int c = cell_of_voxel(lx, ly, lz);  // cell_index, in range here
            if (!(shows >> c & 1)) continue;
            ++samples;
            if (!(ready >> c & 1)) {
                fill_cell_corners(brick.voxels, brick.corners, c);
                ready |= uint64_t(1) << c;
            }
            // Value and gradient in one blend of the corners' (dx, dy, dz, value).
            const F4 vg =
                blend_corners(brick.corners, lx, ly, lz, s.x - float(ix), s.y - float(iy), s.z - float(iz));
            const F4 e = f.lut.at_linear4(vg[3]);
            if (e[3] > 0) {
                shade_composite(e, f.shading, {vg[0], vg[1], vg[2]}, f.inv_sp, ray.view, px);
                ++shaded;
            }
            if (px[3] >= ert) {
                w.done[lr.pixel] = 1;
                w.quad.set(lr.pixel % T, lr.pixel / T);
                ++w.stats.rays_terminated;
                break;
            }
        }
        w.pixels[lr.pixel] = px;
    }
    w.stats.samples += samples;
    w.stats.samples_at_level[0] += samples;
    w.stats.samples_shaded += shaded;
}

// A coarse sample at (u, v, t) (entry coordinates, >= 1): the trilinear value of the
// eight entries around it and the central differences at them, blended alike, in lanes
// (dx, dy, dz, value), as gradient_c() takes them from voxels.
WVOL_LOOP_STEP F4 coarse_sample(const float* e, int side, float u, float v, float t) {
    const int iu = int(u), iv = int(v), it = int(t);
    const float a = u - float(iu), b = v - float(iv), c = t - float(it);
    const ptrdiff_t sy = side, sz = ptrdiff_t(side) * side;
    const float* p = e + it * sz + iv * sy + iu;
    auto corner = [&](ptrdiff_t o) {
        const float* q = p + o;
        return F4{q[1] - q[-1], q[sy] - q[-sy], q[sz] - q[-sz], q[0]};
    };
    const F4 x00 = lerp4(corner(0), corner(1), a), x10 = lerp4(corner(sy), corner(sy + 1), a);
    const F4 x01 = lerp4(corner(sz), corner(sz + 1), a), x11 = lerp4(corner(sz + sy), corner(sz + sy + 1), a);
    return lerp4(lerp4(x00, x10, b), lerp4(x01, x11, b), c);
}

// 1 - (1 - a)^n: the opacity of n steps' length of a sample of opacity a.
WVOL_LOOP_STEP float opacity_over(float a, int64_t n) {
    const float t = 1 - a;
    float p = t;
    for (int64_t i = 1; i < n; ++i) p *= t;
    return 1 - p;
}

// Below this change of any TF lane (colour or opacity) over a coarse segment, one
// classification stands for its steps.
inline constexpr float kSmoothTf = 1.0f / 64;

// march() for a block at `level` (1 or 2), from its coarse brick. The field is
// reconstructed (value and gradient) where a ray enters the block, at each multiple of
// 2^level of its global sample sequence, and where it leaves; between two such points
// value and gradient are taken as linear along the ray. Where the transfer function
// changes over a segment, each of its steps is classified and composited (pre-integration
// by steps, after Engel et al. 2001), so a sharp surface is found where level 0 finds it;
// elsewhere one classification with its opacity over the segment's length
// (opacity_unit_distance) stands for all of them. A coarse block costs a reconstruction
// per 2^level steps, and a composite per 2^level steps where the classification is smooth.
WVOL_LOOP_STEP void march_coarse(const Frame& f, Worker& w, uint64_t b, uint32_t line, int level) {
    const uint32_t T = f.opt.tile;
    const float ert = float(f.opt.ert_threshold);
    const float* entries = w.bricks.line(line).voxels;
    const int stride = 1 << level, side = coarse_side(level);
    const float inv = 1.0f / float(stride), top = float(side) - 2.001f;
    const GridCoord o = f.src.grid.origin(b);
    // Centre j of the level is entry j + 2; a ray's last point lies just past the block (the
    // entries' rows beyond each face hold it; clamped for long steps).
    const float x0 = float(o.x) - 0.5f, y0 = float(o.y) - 0.5f, z0 = float(o.z) - 0.5f;
    auto sample_at = [&](const Ray& ray, int64_t k) {
        const V3 s = f.at(ray, k);
        return coarse_sample(entries, side, std::clamp((s.x - x0) * inv + 1.5f, 1.0f, top),
                             std::clamp((s.y - y0) * inv + 1.5f, 1.0f, top),
                             std::clamp((s.z - z0) * inv + 1.5f, 1.0f, top));
    };
    const uint64_t shows = w.bricks.tag(line).shows;
    // The cell of sample k (clamped: a ray's last point lies just past the block).
    auto cell_of = [&](const Ray& ray, int64_t k) {
        const V3 s = f.at(ray, k);
        auto c = [](float v, float from) { return std::clamp(int(v - from - 0.5f) >> 2, 0, 3); };
        return c(s.x, x0) | c(s.y, y0) << 2 | c(s.z, z0) << 4;
    };
    uint64_t samples = 0;
    for (const Worker::LiveRay& lr : w.live) {
        const Ray& ray = w.rays[lr.pixel];
        Pixel px = w.pixels[lr.pixel];
        F4 vp{}, ep{};
        bool have_p = false, opaque = false;
        for (int64_t p = lr.k0; p < lr.k1 && !opaque;) {
            const int64_t q = std::min((p & ~int64_t(stride - 1)) + stride, lr.k1);
            // A segment whose end and middle cells the transfer function hides is skipped:
            // it spans at most two cells.
            const int cp = cell_of(ray, p), cq = cell_of(ray, q), cm = cell_of(ray, (p + q) / 2);
            if (!((shows >> cp | shows >> cq | shows >> cm) & 1)) {
                have_p = false;
                p = q;
                continue;
            }
            if (!have_p) vp = sample_at(ray, p), ep = f.lut.at_linear4(vp[3]), ++samples;
            const F4 vq = sample_at(ray, q), eq = f.lut.at_linear4(vq[3]);
            ++samples;
            const int64_t n = q - p;
            const F4 de = eq - ep;
            if (n == 1 || std::max({std::fabs(de[0]), std::fabs(de[1]), std::fabs(de[2]), std::fabs(de[3])}) <
                              kSmoothTf) {
                // The transfer function barely changes over the segment: one classification,
                // its opacity over the segment's length, at the middle of the steps p .. q - 1
                // it stands for.
                const float mid = 0.5f - 0.5f / float(n);
                F4 e = lerp4(ep, eq, mid);
                if (e[3] > 0) {
                    const F4 vg = lerp4(vp, vq, mid);
                    e[3] = opacity_over(e[3], n);
                    shade_composite(e, f.shading, {vg[0], vg[1], vg[2]}, f.inv_sp, ray.view, px);
                }
                opaque = px[3] >= ert;
            } else {
                const float step = 1.0f / float(n);
                for (int64_t k = p; k < q && !opaque; ++k) {
                    const F4 vg = lerp4(vp, vq, float(k - p) * step);
                    const F4 e = f.lut.at_linear4(vg[3]);
                    if (e[3] > 0) shade_composite(e, f.shading, {vg[0], vg[1], vg[2]}, f.inv_sp, ray.view, px);
                    opaque = px[3] >= ert;
                }
            }
            if (opaque) {
                w.done[lr.pixel] = 1;
                w.quad.set(lr.pixel % T, lr.pixel / T);
                ++w.stats.rays_terminated;
            }
            p = q;
            vp = vq;
            ep = eq;
            have_p = true;
        }
        w.pixels[lr.pixel] = px;
    }
    w.stats.samples += samples;
    w.stats.samples_at_level[level] += samples;
}

// One listed block: skipped when its footprint is opaque or misses every live ray, or when
// the TF hides all of its cells (nothing decoded); else its brick and its samples.
WVOL_LOOP_STEP void render_block(const Frame& f, const LodPlan& lod, Worker& w, TileRect t, uint64_t b) {
    const GridCoord bc = f.src.grid.coords(b);
    V3 lo, hi;
    f.block_box(bc, lo, hi);
    // Bound the block's footprint; skip it where the quadtree says that is all opaque.
    Footprint fp;
    if (!footprint(f, lo, hi, t, fp)) return;
    if (w.quad.rect_opaque(fp.x0, fp.y0, fp.x1, fp.y1)) {
        ++w.stats.blocks_skipped_opaque;
        return;
    }
    // Find the footprint's rays that still need samples from the block.
    live_rays(f, w, fp, lo, hi);
    if (w.live.empty()) {
        ++w.stats.blocks_skipped_opaque;
        return;
    }
    // Find the cells whose samples can show, from the cell ranges alone.
    const uint64_t cells = visible_cells(f, lod, w, b);
    if (!cells) {
        ++w.stats.blocks_skipped_tf;
        return;
    }
    // Assemble the block's brick from decoded cells (or its level's averages), and march
    // the live rays through it.
    const int level = lod.level ? lod.level[b] : 0;
    if (level > 0)
        march_coarse(f, w, b, make_coarse_brick(f, lod, w, b, cells), level);
    else if (const uint32_t line = make_brick(f, lod, w, b, cells); f.simd)
        march_avx2(f, w, b, line);
    else
        march(f, w, b, line);
}

// The tile's composited pixels into the image.
WVOL_LOOP_STEP void write_tile(const Worker& w, uint32_t T, TileRect t, Image& img) {
    for (uint32_t y = 0; y < t.h; ++y)
        for (uint32_t x = 0; x < t.w; ++x) {
            const Pixel& px = w.pixels[size_t(y) * T + x];
            float* o = &img.rgba[(size_t(t.y0 + y) * img.width + t.x0 + x) * 4];
            o[0] = px[0];
            o[1] = px[1];
            o[2] = px[2];
            o[3] = px[3];
        }
}

}  // namespace

WVOL_HOT_CLONES void ObjectOrder::render_tile(Worker& w, uint32_t tx0, uint32_t ty0, Image& img) const {
    const uint32_t T = f_.opt.tile;
    const TileRect t{tx0, ty0, std::min(T, f_.opt.width - tx0), std::min(T, f_.opt.height - ty0)};
    // Set up the tile's rays and its quadtree of opaque pixels.
    begin_tile(f_, w, t);
    // List the blocks that may show in the tile, front to back.
    list_blocks(f_, tree_, w, t);
    sort_front_to_back(f_, w);
    w.stats.blocks_listed += w.list.size();
    // Composite block by block, until every pixel is opaque.
    for (const int32_t b : w.list) {
        if (w.quad.root_opaque()) {
            ++w.stats.tiles_stopped_opaque;
            break;
        }
        render_block(f_, lod_, w, t, uint64_t(b));
    }
    write_tile(w, T, t, img);
}

}  // namespace wvol::render::detail
