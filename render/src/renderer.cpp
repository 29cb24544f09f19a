// The object-order ray caster (paper section 3) and the ray-order reference.
//
// Both take the same samples: sample k of a ray lies at t = k * dt from the ray origin,
// and belongs to the unit block whose half-open box [16 b, 16 b + 16) (voxel units,
// clipped to [0, dim - 1)) contains it. Block boxes are bounded by the same plane
// values whichever block computes them, so the per-block sample ranges of a ray
// partition its samples exactly: no sample is taken twice or lost at block faces.
// Samples are trilinear; gradients are central differences of trilinear samples, taken
// only where the sample is visible. A block is processed from a brick of its voxels
// plus an apron (1 below, 2 above), so interpolation and gradients cross block faces
// without seams.
#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <system_error>
#include <thread>

#include <cstdlib>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include "tf_table.h"
#include "wvol/render.h"

namespace wvol::render {
namespace {

using detail::TfTable;

// The per-tile loops are built twice, for x86-64-v3 (AVX2, FMA) and for the baseline, and
// the loader picks one for the CPU (GNU ifunc); elsewhere there is one build. Both
// renderers get the same clones, so on one machine they do the same arithmetic.
#if defined(__x86_64__) && defined(__gnu_linux__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(__SANITIZE_THREAD__)
#define WVOL_HOT_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define WVOL_HOT_CLONES
#endif

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr int kBlock = 16;
constexpr int kApronLo = 1, kApronHi = 2;
constexpr int kBrick = kBlock + kApronLo + kApronHi;  // 19 voxels per axis

struct V3 {
    float x, y, z;
};
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator*(V3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
inline float dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline V3 normalize(V3 a) {
    const float l = std::sqrt(dot(a, a));
    return l > 0 ? a * (1 / l) : a;
}
inline V3 to_v3(Vec3 v) { return {float(v.x), float(v.y), float(v.z)}; }

// ---- the volume as the renderer sees it: blocks of float voxels with header ranges ----

class Source {
public:
    virtual ~Source() = default;
    Dims dims;
    double spacing[3] = {1, 1, 1};
    uint32_t nbx = 0, nby = 0, nbz = 0;
    std::vector<float> bmin, bmax;  // per block, from the headers (compressed) or a scan (raw)
    // Per cell, index 64 b + c (c: x fastest in the block): the range of its in-volume
    // voxels (+inf, -inf for none); the block's range where the volume has no cell ranges.
    std::vector<float> cmin, cmax;
    // Cell c of block b as floats, written into `block_out`, the block's 16^3 layout.
    virtual void cell(uint64_t b, int c, float* block_out) const = 0;
    // Block b at level 1 (8^3 averages of 2^3 voxels) or 2 (4^3 cell averages), x fastest.
    virtual void coarse_block(uint64_t b, int level, float* coarse_out) const = 0;
    // Cell c's eight level-1 averages into their places in the block's 8^3 layout.
    virtual void level1_cell(uint64_t b, int c, float* coarse_out) const = 0;
    // One voxel (the ray-order reference).
    virtual float voxel(uint32_t x, uint32_t y, uint32_t z) const = 0;
    uint64_t blocks() const { return uint64_t(nbx) * nby * nbz; }
    uint64_t id(uint32_t bx, uint32_t by, uint32_t bz) const { return (uint64_t(bz) * nby + by) * nbx + bx; }
    void block_xyz(uint64_t b, uint32_t& bx, uint32_t& by, uint32_t& bz) const {
        bx = uint32_t(b % nbx);
        by = uint32_t(b / nbx % nby);
        bz = uint32_t(b / (uint64_t(nbx) * nby));
    }
    void init_grid() {
        nbx = (dims.x + kBlock - 1) / kBlock;
        nby = (dims.y + kBlock - 1) / kBlock;
        nbz = (dims.z + kBlock - 1) / kBlock;
    }
};

class CompressedSource final : public Source {
public:
    explicit CompressedSource(const CompressedVolume& cv) : cv_(cv) {
        const VolumeInfo& i = cv.info();
        dims = i.dims;
        for (int k = 0; k < 3; ++k) spacing[k] = i.spacing[k];
        init_grid();
        bmin.resize(blocks());
        bmax.resize(blocks());
        for (uint32_t z = 0; z < nbz; ++z)
            for (uint32_t y = 0; y < nby; ++y)
                for (uint32_t x = 0; x < nbx; ++x) {
                    bmin[id(x, y, z)] = cv.block_min(x, y, z);
                    bmax[id(x, y, z)] = cv.block_max(x, y, z);
                }
        cmin.resize(blocks() * 64);
        cmax.resize(blocks() * 64);
        for (uint64_t b = 0; b < blocks(); ++b) {
            uint32_t bx, by, bz;
            block_xyz(b, bx, by, bz);
            for (int c = 0; c < 64; ++c) {
                const uint32_t cx = 4 * bx + (c & 3), cy = 4 * by + ((c >> 2) & 3), cz = 4 * bz + (c >> 4);
                cmin[b * 64 + c] = cv.cell_min(cx, cy, cz);
                cmax[b * 64 + c] = cv.cell_max(cx, cy, cz);
            }
        }
    }
    float voxel(uint32_t x, uint32_t y, uint32_t z) const override { return float(cv_.voxel(x, y, z)); }
    void cell(uint64_t b, int c, float* block_out) const override {
        switch (cv_.info().type) {
            case VoxelType::kU8: convert_cell<uint8_t>(b, c, block_out); break;
            case VoxelType::kI16: convert_cell<int16_t>(b, c, block_out); break;
            case VoxelType::kU16: convert_cell<uint16_t>(b, c, block_out); break;
            case VoxelType::kF32: convert_cell<float>(b, c, block_out); break;
        }
    }

    void coarse_block(uint64_t b, int level, float* coarse_out) const override {
        switch (cv_.info().type) {
            case VoxelType::kU8: convert_coarse<uint8_t>(b, level, coarse_out); break;
            case VoxelType::kI16: convert_coarse<int16_t>(b, level, coarse_out); break;
            case VoxelType::kU16: convert_coarse<uint16_t>(b, level, coarse_out); break;
            case VoxelType::kF32: convert_coarse<float>(b, level, coarse_out); break;
        }
    }

    void level1_cell(uint64_t b, int c, float* coarse_out) const override {
        switch (cv_.info().type) {
            case VoxelType::kU8: convert_level1<uint8_t>(b, c, coarse_out); break;
            case VoxelType::kI16: convert_level1<int16_t>(b, c, coarse_out); break;
            case VoxelType::kU16: convert_level1<uint16_t>(b, c, coarse_out); break;
            case VoxelType::kF32: convert_level1<float>(b, c, coarse_out); break;
        }
    }

private:
    template <class T>
    void convert_level1(uint64_t b, int c, float* coarse_out) const {
        uint32_t bx, by, bz;
        block_xyz(b, bx, by, bz);
        const int cx = c & 3, cy = (c >> 2) & 3, cz = c >> 4;
        T buf[8];
        cv_.cell(4 * bx + uint32_t(cx), 4 * by + uint32_t(cy), 4 * bz + uint32_t(cz), buf, 1);
        for (int k = 0; k < 8; ++k)
            coarse_out[((2 * cz + (k >> 2)) * 8 + 2 * cy + ((k >> 1) & 1)) * 8 + 2 * cx + (k & 1)] = float(buf[k]);
    }
    template <class T>
    void convert_coarse(uint64_t b, int level, float* coarse_out) const {
        uint32_t bx, by, bz;
        block_xyz(b, bx, by, bz);
        T buf[512];
        cv_.block(bx, by, bz, buf, level);
        const int n = kBlock >> level;
        for (int i = 0; i < n * n * n; ++i) coarse_out[i] = float(buf[i]);
    }
    template <class T>
    void convert_cell(uint64_t b, int c, float* block_out) const {
        uint32_t bx, by, bz;
        block_xyz(b, bx, by, bz);
        const int lx = 4 * (c & 3), ly = 4 * ((c >> 2) & 3), lz = 4 * (c >> 4);
        T buf[64];
        cv_.cell(4 * bx + (c & 3), 4 * by + ((c >> 2) & 3), 4 * bz + (c >> 4), buf);
        for (int z = 0; z < 4; ++z)
            for (int y = 0; y < 4; ++y) {
                float* o = block_out + (size_t(lz + z) * kBlock + size_t(ly + y)) * kBlock + lx;
                const T* in = buf + (z * 4 + y) * 4;
                for (int x = 0; x < 4; ++x) o[x] = float(in[x]);
            }
    }
    const CompressedVolume& cv_;
};

class RawSource final : public Source {
public:
    explicit RawSource(const VolumeView& v) : v_(v) {
        dims = v.dims;
        for (int k = 0; k < 3; ++k) spacing[k] = v.spacing[k];
        init_grid();
        bmin.assign(blocks(), INFINITY);
        bmax.assign(blocks(), -INFINITY);
        cmin.assign(blocks() * 64, INFINITY);
        cmax.assign(blocks() * 64, -INFINITY);
        switch (v_.type) {
            case VoxelType::kU8: scan<uint8_t>(); break;
            case VoxelType::kI16: scan<int16_t>(); break;
            case VoxelType::kU16: scan<uint16_t>(); break;
            case VoxelType::kF32: scan<float>(); break;
        }
    }
    void cell(uint64_t b, int c, float* block_out) const override {
        switch (v_.type) {
            case VoxelType::kU8: copy_cell<uint8_t>(b, c, block_out); break;
            case VoxelType::kI16: copy_cell<int16_t>(b, c, block_out); break;
            case VoxelType::kU16: copy_cell<uint16_t>(b, c, block_out); break;
            case VoxelType::kF32: copy_cell<float>(b, c, block_out); break;
        }
    }
    void level1_cell(uint64_t b, int c, float* coarse_out) const override {
        float all[512];
        coarse_block(b, 1, all);
        const int cx = c & 3, cy = (c >> 2) & 3, cz = c >> 4;
        for (int k = 0; k < 8; ++k) {
            const size_t i = size_t(((2 * cz + (k >> 2)) * 8 + 2 * cy + ((k >> 1) & 1)) * 8 + 2 * cx + (k & 1));
            coarse_out[i] = all[i];
        }
    }
    // The groups' means over the same edge-repeating voxels copy_cell gives.
    void coarse_block(uint64_t b, int level, float* coarse_out) const override {
        std::vector<float> v(4096);
        for (int c = 0; c < 64; ++c) cell(b, c, v.data());
        const int g = 1 << level, n = kBlock >> level;
        for (int z = 0; z < n; ++z)
            for (int y = 0; y < n; ++y)
                for (int x = 0; x < n; ++x) {
                    double sum = 0;
                    for (int k = 0; k < g; ++k)
                        for (int j = 0; j < g; ++j)
                            for (int i = 0; i < g; ++i)
                                sum += v[size_t((z * g + k) * kBlock + y * g + j) * kBlock + size_t(x * g + i)];
                    coarse_out[(z * n + y) * n + x] = float(sum / (g * g * g));
                }
    }
    float voxel(uint32_t x, uint32_t y, uint32_t z) const override {
        const uint64_t i = (uint64_t(z) * dims.y + y) * dims.x + x;
        switch (v_.type) {
            case VoxelType::kU8: return float(static_cast<const uint8_t*>(v_.data)[i]);
            case VoxelType::kI16: return float(static_cast<const int16_t*>(v_.data)[i]);
            case VoxelType::kU16: return float(static_cast<const uint16_t*>(v_.data)[i]);
            case VoxelType::kF32: return static_cast<const float*>(v_.data)[i];
        }
        return 0;
    }

private:
    // Per-block and per-cell min and max, what a .wvol file carries (NaN left out).
    template <class T>
    void scan() {
        const T* src = static_cast<const T*>(v_.data);
        for (uint32_t z = 0; z < dims.z; ++z)
            for (uint32_t y = 0; y < dims.y; ++y) {
                const T* row = src + (uint64_t(z) * dims.y + y) * dims.x;
                const uint64_t base = id(0, y / kBlock, z / kBlock);
                const int cyz = int((y % kBlock) / 4) * 4 + int((z % kBlock) / 4) * 16;
                for (uint32_t x0 = 0; x0 < dims.x; x0 += 4) {
                    const uint64_t b = base + x0 / kBlock;
                    const size_t ci = size_t(b) * 64 + size_t(cyz + int((x0 % kBlock) / 4));
                    float mn = cmin[ci], mx = cmax[ci];
                    const uint32_t x1 = std::min<uint32_t>(dims.x, x0 + 4);
                    for (uint32_t x = x0; x < x1; ++x) {
                        const float f = float(row[x]);
                        mn = f < mn ? f : mn;
                        mx = f > mx ? f : mx;
                    }
                    cmin[ci] = mn;
                    cmax[ci] = mx;
                }
            }
        for (uint64_t b = 0; b < blocks(); ++b)
            for (int c = 0; c < 64; ++c) {
                bmin[b] = std::min(bmin[b], cmin[b * 64 + c]);
                bmax[b] = std::max(bmax[b], cmax[b * 64 + c]);
            }
    }
    // One cell; voxels beyond the volume repeat the edge voxels (the padding's values do
    // not matter: no sample reads them).
    template <class T>
    void copy_cell(uint64_t b, int c, float* block_out) const {
        const T* src = static_cast<const T*>(v_.data);
        uint32_t bx, by, bz;
        block_xyz(b, bx, by, bz);
        const int lx = 4 * (c & 3), ly = 4 * ((c >> 2) & 3), lz = 4 * (c >> 4);
        for (int z = lz; z < lz + 4; ++z)
            for (int y = ly; y < ly + 4; ++y) {
                const uint32_t yy = std::min(by * kBlock + uint32_t(y), dims.y - 1);
                const uint32_t zz = std::min(bz * kBlock + uint32_t(z), dims.z - 1);
                const T* row = src + (uint64_t(zz) * dims.y + yy) * dims.x;
                float* o = block_out + (size_t(z) * kBlock + size_t(y)) * kBlock;
                for (int x = lx; x < lx + 4; ++x) o[x] = float(row[std::min(bx * kBlock + uint32_t(x), dims.x - 1)]);
            }
    }
    VolumeView v_;
};

// ---- min-max octree over the unit blocks ----

// Node ranges cover what the samples inside a block can interpolate: the block's own
// range joined with its upper neighbours' (a sample near the +x face reads the next
// block's first voxels), so skipping a node never drops a visible sample.
struct Octree {
    struct Node {
        uint32_t x0, y0, z0, size;  // in blocks; leaves have size 1
        float mn, mx;
        int32_t child[8];           // -1: none
    };
    std::vector<Node> nodes;
    std::vector<float> smin, smax;  // per block: the sample range

    // `below` 1 joins the lower neighbours too: under levels of detail a voxel blends the
    // averages of the cells around it, in the blocks on every side.
    void build(const Source& s, uint32_t below = 0) {
        smin.resize(s.blocks());
        smax.resize(s.blocks());
        for (uint32_t z = 0; z < s.nbz; ++z)
            for (uint32_t y = 0; y < s.nby; ++y)
                for (uint32_t x = 0; x < s.nbx; ++x) {
                    float mn = INFINITY, mx = -INFINITY;
                    for (uint32_t dz = 0; dz < 2 + below; ++dz)
                        for (uint32_t dy = 0; dy < 2 + below; ++dy)
                            for (uint32_t dx = 0; dx < 2 + below; ++dx) {
                                // Unsigned wrap-around sends x - 1 at x = 0 beyond nbx.
                                const uint32_t xx = x + dx - below, yy = y + dy - below, zz = z + dz - below;
                                if (xx >= s.nbx || yy >= s.nby || zz >= s.nbz) continue;
                                const uint64_t b = s.id(xx, yy, zz);
                                if (s.bmin[b] < mn) mn = s.bmin[b];
                                if (s.bmax[b] > mx) mx = s.bmax[b];
                            }
                    smin[s.id(x, y, z)] = mn;
                    smax[s.id(x, y, z)] = mx;
                }
        uint32_t size = 1;
        while (size < std::max({s.nbx, s.nby, s.nbz})) size *= 2;
        nodes.clear();
        make(s, 0, 0, 0, size);
    }

    int32_t make(const Source& s, uint32_t x0, uint32_t y0, uint32_t z0, uint32_t size) {
        if (x0 >= s.nbx || y0 >= s.nby || z0 >= s.nbz) return -1;
        const int32_t me = int32_t(nodes.size());
        nodes.push_back({x0, y0, z0, size, INFINITY, -INFINITY, {-1, -1, -1, -1, -1, -1, -1, -1}});
        if (size == 1) {
            const uint64_t b = s.id(x0, y0, z0);
            nodes[me].mn = smin[b];
            nodes[me].mx = smax[b];
            return me;
        }
        const uint32_t h = size / 2;
        for (int c = 0; c < 8; ++c) {
            const int32_t k = make(s, x0 + h * (c & 1), y0 + h * ((c >> 1) & 1), z0 + h * (c >> 2), h);
            nodes[me].child[c] = k;
            if (k >= 0) {
                nodes[me].mn = std::min(nodes[me].mn, nodes[k].mn);
                nodes[me].mx = std::max(nodes[me].mx, nodes[k].mx);
            }
        }
        return me;
    }
};

// ---- per-tile image-space quadtree of opaque pixels ----

class OpaqueQuadtree {
public:
    explicit OpaqueQuadtree(uint32_t tile) : n_(tile) {
        levels_ = 0;
        for (uint32_t s = tile; s >= 1; s /= 2) {
            count_.emplace_back(size_t(s) * s, uint8_t(0));
            ++levels_;
            if (s == 1) break;
        }
    }
    void reset() {
        for (auto& c : count_) std::fill(c.begin(), c.end(), uint8_t(0));
    }
    uint32_t size() const { return n_; }
    bool opaque(uint32_t x, uint32_t y) const { return count_[0][size_t(y) * n_ + x] != 0; }
    bool root_opaque() const { return count_.back()[0] == (levels_ == 1 ? 1 : 4); }
    // Marks a pixel opaque; a node whose four children are all opaque is opaque in its parent.
    void set(uint32_t x, uint32_t y) {
        uint8_t& p = count_[0][size_t(y) * n_ + x];
        if (p) return;
        p = 1;
        uint32_t s = n_;
        for (int l = 1; l < levels_; ++l) {
            x /= 2;
            y /= 2;
            s /= 2;
            uint8_t& c = count_[size_t(l)][size_t(y) * s + x];
            if (++c < 4) return;
        }
    }
    // Whether every pixel of [x0, x1) x [y0, y1) is opaque, visiting only the nodes the
    // rectangle touches and stopping at full ones.
    bool rect_opaque(uint32_t x0, uint32_t y0, uint32_t x1, uint32_t y1) const {
        return node_covers(levels_ - 1, 0, 0, x0, y0, x1, y1);
    }

private:
    bool full(int l, uint32_t x, uint32_t y) const {
        const uint32_t s = n_ >> l;
        return count_[size_t(l)][size_t(y) * s + x] == (l == 0 ? 1 : 4);
    }
    bool node_covers(int l, uint32_t x, uint32_t y, uint32_t x0, uint32_t y0, uint32_t x1, uint32_t y1) const {
        const uint32_t e = 1u << l, nx0 = x * e, ny0 = y * e;
        if (nx0 >= x1 || ny0 >= y1 || nx0 + e <= x0 || ny0 + e <= y0) return true;  // outside the rect
        if (full(l, x, y)) return true;
        if (l == 0) return false;
        for (uint32_t c = 0; c < 4; ++c)
            if (!node_covers(l - 1, 2 * x + (c & 1), 2 * y + (c >> 1), x0, y0, x1, y1)) return false;
        return true;
    }
    uint32_t n_;
    int levels_;
    std::vector<std::vector<uint8_t>> count_;
};

// ---- shared sampling and compositing ----

struct Shading {
    static constexpr int kSpecularSteps = 2048;
    bool on = false;
    float ambient = 0, diffuse = 0;
    // specular * (i / steps)^power: the nearest entry is within 0.5 / steps * power *
    // specular of the exact term (0.0005 for the presets' 0.2 and 10), a load instead of
    // a pow() per visible sample.
    std::vector<float> specular_table;

    Shading() = default;
    Shading(bool shade, double ka, double kd, double ks, double power)
        : on(shade), ambient(float(ka)), diffuse(float(kd)), specular_table(kSpecularSteps + 1) {
        for (int i = 0; i <= kSpecularSteps; ++i)
            specular_table[size_t(i)] = float(ks * std::pow(double(i) / kSpecularSteps, power));
    }
    // nl in [0, 1].
    float specular_at(float nl) const { return specular_table[size_t(nl * kSpecularSteps + 0.5f)]; }
};

// Voxel access around a sample: c(dx, dy, dz) is the voxel at the sample's base corner
// (floor of its position) plus (dx, dy, dz), for dx, dy, dz in -1 .. 2.
template <class Fetch>
struct Corners {
    const Fetch& fetch;
    int ix, iy, iz;
    float operator()(int dx, int dy, int dz) const { return fetch(ix + dx, iy + dy, iz + dz); }
};

template <class Fetch>
inline Corners<Fetch> corners_at(const Fetch& f, int ix, int iy, int iz) {
    return {f, ix, iy, iz};
}

// Trilinear blend of eight corner values with weights (a, b, c); one arithmetic order
// for every renderer, so object order and ray order agree to the bit.
inline float lerp3(float c000, float c100, float c010, float c110, float c001, float c101, float c011, float c111,
                   float a, float b, float c) {
    const float x00 = c000 + a * (c100 - c000), x10 = c010 + a * (c110 - c010);
    const float x01 = c001 + a * (c101 - c001), x11 = c011 + a * (c111 - c011);
    const float y0 = x00 + b * (x10 - x00), y1 = x01 + b * (x11 - x01);
    return y0 + c * (y1 - y0);
}

template <class C>
inline float trilinear_c(const C& v, float a, float b, float c) {
    return lerp3(v(0, 0, 0), v(1, 0, 0), v(0, 1, 0), v(1, 1, 0), v(0, 0, 1), v(1, 0, 1), v(0, 1, 1), v(1, 1, 1), a, b, c);
}

// The gradient at the sample: central differences at the eight corner voxels, blended
// trilinearly with the sample's weights (per voxel unit; scaled to mm by the caller).
template <class C>
inline V3 gradient_c(const C& v, float a, float b, float c) {
    float gx[8], gy[8], gz[8];
    for (int k = 0; k < 8; ++k) {
        const int i = k & 1, j = (k >> 1) & 1, l = k >> 2;
        gx[k] = v(i + 1, j, l) - v(i - 1, j, l);
        gy[k] = v(i, j + 1, l) - v(i, j - 1, l);
        gz[k] = v(i, j, l + 1) - v(i, j, l - 1);
    }
    return {lerp3(gx[0], gx[1], gx[2], gx[3], gx[4], gx[5], gx[6], gx[7], a, b, c),
            lerp3(gy[0], gy[1], gy[2], gy[3], gy[4], gy[5], gy[6], gy[7], a, b, c),
            lerp3(gz[0], gz[1], gz[2], gz[3], gz[4], gz[5], gz[6], gz[7], a, b, c)};
}

using detail::F4;
// Premultiplied (r, g, b, a).
using Pixel = F4;

// 1 / sqrt(x) for x > 0 to about 2^-22 relative: the hardware estimate and one Newton
// step, a few cycles where sqrt and a divide take tens.
inline float inv_sqrt(float x) {
#if defined(__SSE__)
    const float y = _mm_cvtss_f32(_mm_rsqrt_ss(_mm_set_ss(x)));
    return y * (1.5f - 0.5f * x * y * y);
#else
    return 1 / std::sqrt(x);
#endif
}

// Shading and front-to-back compositing of a sample with TF entry `e` (r, g, b, a) and
// central-difference gradient `dg` in voxel units (not yet halved).
inline void shade_composite(F4 e, const Shading& sh, V3 dg, const float inv_sp[3], V3 view, Pixel& px) {
    F4 c = e;
    if (sh.on) {
        // The gradient in mm; only its direction matters (two-sided lighting).
        const V3 grad{dg.x * 0.5f * inv_sp[0], dg.y * 0.5f * inv_sp[1], dg.z * 0.5f * inv_sp[2]};
        const float gg = dot(grad, grad);
        float lit = sh.ambient + sh.diffuse, spec = 0;
        if (gg > 1e-12f) {
            // Headlight: the light comes from the eye; two-sided, as VTK's default.
            const float nl = std::min(1.0f, std::fabs(dot(grad, view)) * inv_sqrt(gg));
            lit = sh.ambient + sh.diffuse * nl;
            spec = sh.specular_at(nl);
        }
        c = c * lit + spec;
    }
    c[3] = 1;
    px += ((1 - px[3]) * e[3]) * c;
}

// One sample of the reference: trilinear value, TF lookup, and the gradient only when
// the sample shows.
template <class Fetch>
inline void composite(const TfTable& lut, const Shading& sh, const Fetch& fetch, float u, float v, float w,
                      const float inv_sp[3], V3 view, Pixel& px) {
    const float fu = std::floor(u), fv = std::floor(v), fw = std::floor(w);
    const float wa = u - fu, wb = v - fv, wc = w - fw;
    const auto corner = corners_at(fetch, int(fu), int(fv), int(fw));
    const F4 e = lut.at_linear4(trilinear_c(corner, wa, wb, wc));
    if (e[3] <= 0) return;
    shade_composite(e, sh, sh.on ? gradient_c(corner, wa, wb, wc) : V3{0, 0, 0}, inv_sp, view, px);
}

// ---- the renderer ----

struct Ray {
    V3 o, d, inv;  // in voxel coordinates (world / spacing)
    V3 view;       // unit direction in world mm, for shading
};

class Renderer {
public:
    // `lut` is the transfer function's table over the volume's range, for one step; it must outlive this.
    Renderer(const Source& src, const Camera& cam, const TransferFunction& tf, const RenderOptions& opt, const TfTable& lut,
             double dt_mm)
        : src_(src), opt_(opt), dt_mm_(dt_mm), lut_(lut) {
        for (int k = 0; k < 3; ++k) inv_sp_[k] = float(1 / src.spacing[k]);
        shading_ = Shading(tf.shade, tf.ambient, tf.diffuse, tf.specular, tf.specular_power);
        // Camera basis in world mm.
        eye_ = to_v3(cam.eye);
        fwd_ = normalize(to_v3(cam.at) - eye_);
        right_ = normalize(cross(fwd_, to_v3(cam.up)));
        up_ = cross(right_, fwd_);
        ortho_ = cam.orthographic;
        half_h_ = ortho_ ? float(cam.ortho_half_height) : float(std::tan(0.5 * cam.fov_deg * std::numbers::pi / 180));
        aspect_ = float(opt.width) / float(opt.height);
        lim_ = {float(src.dims.x) - 1, float(src.dims.y) - 1, float(src.dims.z) - 1};
    }

    // The ray of pixel (px, py), in voxel coordinates, with t in mm.
    Ray ray(uint32_t px, uint32_t py) const {
        const float sx = (2 * (float(px) + 0.5f) / float(opt_.width) - 1) * half_h_ * aspect_;
        const float sy = (1 - 2 * (float(py) + 0.5f) / float(opt_.height)) * half_h_;
        V3 o = eye_, d;
        if (ortho_) {
            o = eye_ + right_ * sx + up_ * sy;
            d = fwd_;
        } else {
            d = normalize(fwd_ + right_ * sx + up_ * sy);
        }
        Ray r;
        r.o = {o.x * inv_sp_[0], o.y * inv_sp_[1], o.z * inv_sp_[2]};
        r.d = {d.x * inv_sp_[0], d.y * inv_sp_[1], d.z * inv_sp_[2]};
        r.inv = {1 / r.d.x, 1 / r.d.y, 1 / r.d.z};
        r.view = d;
        return r;
    }

    // Samples k in [k0, k1) of the ray inside box [lo, hi) (voxel units): slab test with the
    // box planes as given, so adjacent boxes agree on their shared faces to the bit.
    bool span(const Ray& r, V3 lo, V3 hi, int64_t& k0, int64_t& k1) const {
        float t0 = 0, t1 = INFINITY;
        const float o[3] = {r.o.x, r.o.y, r.o.z}, inv[3] = {r.inv.x, r.inv.y, r.inv.z};
        const float l[3] = {lo.x, lo.y, lo.z}, h[3] = {hi.x, hi.y, hi.z};
        for (int a = 0; a < 3; ++a) {
            if (std::isinf(inv[a])) {  // parallel to this slab
                if (o[a] < l[a] || o[a] >= h[a]) return false;
                continue;
            }
            float ta = (l[a] - o[a]) * inv[a], tb = (h[a] - o[a]) * inv[a];
            if (ta > tb) std::swap(ta, tb);
            t0 = std::max(t0, ta);
            t1 = std::min(t1, tb);
        }
        if (!(t0 < t1)) return false;
        // One sample of slack each way: membership is decided by inside() on the sample's
        // position, which is the same number whichever block computes it.
        k0 = std::max<int64_t>(0, int64_t(std::ceil(t0 / float(dt_mm_))) - 1);
        k1 = int64_t(std::ceil(t1 / float(dt_mm_))) + 1;
        return k0 < k1;
    }

    // Position of sample k (voxel units).
    V3 at(const Ray& r, int64_t k) const {
        const float t = float(k) * float(dt_mm_);
        return {r.o.x + t * r.d.x, r.o.y + t * r.d.y, r.o.z + t * r.d.z};
    }
    // Half-open membership of the box, for samples at faces computed by rounding.
    static bool inside(V3 p, V3 lo, V3 hi) {
        return p.x >= lo.x && p.x < hi.x && p.y >= lo.y && p.y < hi.y && p.z >= lo.z && p.z < hi.z;
    }

    // The box of block (bx, by, bz) in voxel units, clipped to the sampled domain [0, dim - 1).
    void block_box(uint32_t bx, uint32_t by, uint32_t bz, V3& lo, V3& hi) const {
        lo = {float(bx * kBlock), float(by * kBlock), float(bz * kBlock)};
        hi = {std::min(float((bx + 1) * kBlock), lim_.x), std::min(float((by + 1) * kBlock), lim_.y),
              std::min(float((bz + 1) * kBlock), lim_.z)};
    }


    const Source& src_;
    RenderOptions opt_;
    float inv_sp_[3];
    double dt_mm_;
    const TfTable& lut_;  // owned by the State
    Shading shading_;
    V3 eye_, fwd_, right_, up_, lim_;
    bool ortho_;
    float half_h_, aspect_;
};

// Scratch memory for the caches, on huge pages where the kernel allows: a render touches
// tens of MB per thread, and on a VM each 4 KiB page fault costs microseconds and
// serializes the threads on the address-space lock.
class PageBuffer {
public:
    explicit PageBuffer(size_t floats) {
        constexpr size_t kHuge = size_t(2) << 20;
        bytes_ = (floats * sizeof(float) + kHuge - 1) / kHuge * kHuge;
        p_ = static_cast<float*>(std::aligned_alloc(kHuge, bytes_));
        if (!p_) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
        madvise(p_, bytes_, MADV_HUGEPAGE);
#endif
    }
    ~PageBuffer() { std::free(p_); }
    PageBuffer(const PageBuffer&) = delete;
    PageBuffer& operator=(const PageBuffer&) = delete;
    float* get() const { return p_; }

private:
    float* p_ = nullptr;
    size_t bytes_ = 0;
};

// Decoded cells kept per thread across tiles, by block (a slot holds a block's 16^3 floats
// and which of its cells are decoded). Tiles come from the pool as compact patches, so
// consecutive tiles of a thread share most blocks; first in, first out is enough. A tile
// needs far fewer blocks than the capacity, so within a tile every cell is decoded at
// most once.
constexpr uint32_t kCacheBlocks = 1024;  // 16 MiB per thread
// Assembled bricks (block + apron) are kept too: most blocks are listed by several tiles.
constexpr uint32_t kCacheBricks = 512;   // 14 MiB per thread, and 40 MiB of corner quads
constexpr size_t kBrickFloats = size_t(kBrick) * kBrick * kBrick;
// Per brick, the corners its samples use (block voxels 0..16 on each axis) as (dx, dy, dz,
// value), dx.. the central differences: filled cell by cell at a cell's first sample, so
// a sample's value and gradient are one blend of 8 vector loads instead of 40 voxel reads.
constexpr int kGradSide = kBlock + 1;
constexpr size_t kGradFloats = size_t(kGradSide) * kGradSide * kGradSide * 4;

inline F4 lerp4(F4 x, F4 y, float t) { return x + t * (y - x); }

// Per-thread state of the object-order renderer. It lives as long as its VolumeRenderer,
// so the caches' memory is allocated and faulted in once, not every frame; what they
// hold is dropped at the start of each frame.
struct Worker {
    std::vector<uint64_t> cells_of;   // per block: its cell_visible, when cells_frame[b] == frame
    std::vector<uint32_t> cells_frame;
    uint32_t frame = 0;
    std::vector<int32_t> slot_of;     // per block: its slot in `decoded`, or -1
    std::vector<int64_t> block_in;    // per slot: the block it holds, or -1
    std::vector<uint64_t> cells_in;   // per slot: bit c: cell c is decoded
    PageBuffer decoded;               // 4096 floats per slot
    // Blocks' averages at level 1 or 2 (512 floats per slot), by key 2 b + level - 1: a
    // coarse block blends its neighbours' averages at its faces.
    std::vector<int32_t> coarse_slot_of;
    std::vector<int64_t> coarse_key;
    std::vector<uint64_t> coarse_cells;  // per slot: bit c: cell c's averages are in
    PageBuffer coarse;
    uint32_t next_coarse = 0;
    uint32_t next_slot = 0;
    std::vector<int32_t> brick_slot_of;  // per block: its slot in `bricks`, or -1
    std::vector<int64_t> brick_in;       // per brick slot: the block, or -1
    PageBuffer bricks;
    uint32_t next_brick = 0;
    PageBuffer grads;                    // kGradFloats per brick slot
    std::vector<uint64_t> grads_ready;   // per brick slot: bit c: cell c's corners are in
    std::vector<uint64_t> brick_cells;   // per brick slot: bit c: cell c's samples may show
    uint32_t brick_slot = 0;             // slot of the current brick
    std::vector<int32_t> list;        // the tile's blocks, front to back
    std::vector<std::pair<float, int32_t>> keys;
    struct LiveRay {
        uint32_t pixel;
        int64_t k0, k1;
    };
    std::vector<LiveRay> live;        // the current block's rays still to composite
    std::vector<Ray> rays;
    std::vector<Pixel> pixels;
    std::vector<uint8_t> done;        // ray terminated
    OpaqueQuadtree quad;
    RenderStats stats;
    Worker(uint64_t blocks, uint32_t tile)
        : cells_of(blocks, 0),
          cells_frame(blocks, 0),
          slot_of(blocks, -1),
          block_in(std::min<uint64_t>(kCacheBlocks, blocks), -1),
          cells_in(block_in.size(), 0),
          decoded(block_in.size() * 4096),
          coarse_slot_of(2 * blocks, -1),
          coarse_key(block_in.size(), -1),
          coarse_cells(block_in.size(), 0),
          coarse(block_in.size() * 512),
          brick_slot_of(blocks, -1),
          brick_in(std::min<uint64_t>(kCacheBricks, blocks), -1),
          bricks(brick_in.size() * kBrickFloats),
          grads(brick_in.size() * kGradFloats),
          grads_ready(brick_in.size(), 0),
          brick_cells(brick_in.size(), 0),
          quad(tile) {
        // Cells never decoded are copied into bricks (and never sampled): keep them defined.
        std::memset(decoded.get(), 0, block_in.size() * 4096 * sizeof(float));
    }

    // Forgets what the caches hold (the transfer function may have changed) and the stats.
    void begin_frame(uint32_t tile) {
        for (int64_t& b : block_in)
            if (b >= 0) slot_of[size_t(b)] = -1, b = -1;
        for (int64_t& b : brick_in)
            if (b >= 0) brick_slot_of[size_t(b)] = -1, b = -1;
        for (size_t i = 0; i < coarse_key.size(); ++i)
            if (coarse_key[i] >= 0) coarse_slot_of[size_t(coarse_key[i])] = -1, coarse_key[i] = -1, coarse_cells[i] = 0;
        next_slot = next_brick = next_coarse = 0;
        if (++frame == 0) {  // wrapped: no stale entry may read as current
            std::fill(cells_frame.begin(), cells_frame.end(), 0u);
            frame = 1;
        }
        if (quad.size() != tile) quad = OpaqueQuadtree(tile);
        stats = {};
    }
};

// Level-of-detail expansion, per axis: voxel i of a block at level l lies at (i + 0.5) / 2^l
// - 0.5 in the grid of its level's averages (their centres), between -0.375 and n - 0.625
// for n = 16 >> l. In a grid padded by one average on each side (the neighbours' or, at the
// volume's edge, the edge's own) it blends entries i0 and i0 + 1 with weight f on the second.
struct LodAxis {
    uint8_t i0[kBlock];
    float f[kBlock];
};
const LodAxis& lod_axis(int level) {
    static const std::array<LodAxis, 2> axes = [] {
        std::array<LodAxis, 2> a{};
        for (int l = 1; l <= 2; ++l)
            for (int i = 0; i < kBlock; ++i) {
                const float u = (float(i) + 0.5f) / float(1 << l) + 0.5f;  // padded coordinate
                a[size_t(l - 1)].i0[i] = uint8_t(u);
                a[size_t(l - 1)].f[i] = u - float(int(u));
            }
        return a;
    }();
    return axes[size_t(level - 1)];
}

// A level-l block's 16^3 voxels from its padded (n + 2)^3 averages: the trilinear blend, one
// axis at a time (x, then y, then z: lerp3's order).
void expand_block(const float* padded, int level, float* block_out) {
    const LodAxis& ax = lod_axis(level);
    const int m = (kBlock >> level) + 2;
    float along_x[10 * 10 * kBlock], along_xy[10 * kBlock * kBlock];
    for (int r = 0; r < m * m; ++r) {
        const float* row = padded + r * m;
        for (int x = 0; x < kBlock; ++x) {
            const int i = ax.i0[x];
            along_x[r * kBlock + x] = row[i] + ax.f[x] * (row[i + 1] - row[i]);
        }
    }
    for (int z = 0; z < m; ++z)
        for (int y = 0; y < kBlock; ++y) {
            const float* a = along_x + (z * m + ax.i0[y]) * kBlock;
            const float* b = a + kBlock;
            float* o = along_xy + (z * kBlock + y) * kBlock;
            for (int x = 0; x < kBlock; ++x) o[x] = a[x] + ax.f[y] * (b[x] - a[x]);
        }
    for (int z = 0; z < kBlock; ++z) {
        const float* a = along_xy + ax.i0[z] * kBlock * kBlock;
        const float* b = a + kBlock * kBlock;
        float* o = block_out + z * kBlock * kBlock;
        for (int k = 0; k < kBlock * kBlock; ++k) o[k] = a[k] + ax.f[z] * (b[k] - a[k]);
    }
}

// What a frame's level of detail gives the tiles: each block's level, its voxel footprint in
// pixels, and the cell ranges to cull with.
struct LodPlan {
    const uint8_t* level = nullptr;  // null: every block at level 0
    const float* voxel_px = nullptr;
    const float* cmin = nullptr;
    const float* cmax = nullptr;
};

class ObjectOrder {
public:
    ObjectOrder(const Renderer& r, const Octree& tree, const LodPlan& lod) : r_(r), tree_(tree), lod_(lod) {}

    WVOL_HOT_CLONES void render_tile(Worker& w, uint32_t tx0, uint32_t ty0, Image& img) const {
        const uint32_t T = r_.opt_.tile;
        const uint32_t tw = std::min(T, r_.opt_.width - tx0), th = std::min(T, r_.opt_.height - ty0);
        w.rays.resize(size_t(T) * T);
        w.pixels.assign(size_t(T) * T, Pixel{0, 0, 0, 0});
        w.done.assign(size_t(T) * T, 0);
        w.quad.reset();
        // Pixels beyond the image edge count as opaque, so partial tiles can terminate.
        for (uint32_t y = 0; y < T; ++y)
            for (uint32_t x = 0; x < T; ++x)
                if (x >= tw || y >= th) w.quad.set(x, y);
        for (uint32_t y = 0; y < th; ++y)
            for (uint32_t x = 0; x < tw; ++x) w.rays[size_t(y) * T + x] = r_.ray(tx0 + x, ty0 + y);

        list_blocks(w, tx0, ty0, tw, th);
        sort_front_to_back(w);
        w.stats.blocks_listed += w.list.size();
        const float ert = float(r_.opt_.ert_threshold);
        for (size_t li = 0; li < w.list.size(); ++li) {
            if (w.quad.root_opaque()) {
                ++w.stats.tiles_stopped_opaque;
                break;
            }
            const uint64_t b = uint64_t(w.list[li]);
            uint32_t bx, by, bz;
            r_.src_.block_xyz(b, bx, by, bz);
            V3 lo, hi;
            r_.block_box(bx, by, bz, lo, hi);
            // Footprint: the pixels whose rays cross the box (found per ray; the quadtree
            // first rejects the footprint's bounding rectangle when it is all opaque).
            uint32_t fx0, fy0, fx1, fy1;
            if (!footprint(lo, hi, tx0, ty0, tw, th, fx0, fy0, fx1, fy1)) continue;
            if (w.quad.rect_opaque(fx0, fy0, fx1, fy1)) {
                ++w.stats.blocks_skipped_opaque;
                continue;
            }
            // The live rays that cross the box, before anything is decoded for it.
            w.live.clear();
            for (uint32_t y = fy0; y < fy1; ++y)
                for (uint32_t x = fx0; x < fx1; ++x) {
                    const size_t p = size_t(y) * T + x;
                    if (w.done[p]) continue;
                    int64_t k0, k1;
                    if (!r_.span(w.rays[p], lo, hi, k0, k1)) continue;
                    // The samples inside the box are consecutive (positions move monotonically
                    // along each axis): trim the span's slack once here, not per sample.
                    while (k0 < k1 && !Renderer::inside(r_.at(w.rays[p], k0), lo, hi)) ++k0;
                    while (k1 > k0 && !Renderer::inside(r_.at(w.rays[p], k1 - 1), lo, hi)) --k1;
                    if (k0 < k1) w.live.push_back({uint32_t(p), k0, k1});
                }
            if (w.live.empty()) {
                ++w.stats.blocks_skipped_opaque;
                continue;
            }
            const uint64_t cells = visible_cells(w, b);
            if (!cells) {
                ++w.stats.blocks_skipped_tf;  // no cell's samples can show: nothing decoded
                continue;
            }
            const float* brick = make_brick(w, bx, by, bz, cells);
            const uint64_t shows = w.brick_cells[w.brick_slot];
            const int x0 = int(bx) * kBlock, y0 = int(by) * kBlock, z0 = int(bz) * kBlock;
            float* grads = w.grads.get() + size_t(w.brick_slot) * kGradFloats;
            uint64_t& ready = w.grads_ready[w.brick_slot];
            uint64_t samples = 0;
            for (const Worker::LiveRay& lr : w.live) {
                const Ray& ray = w.rays[lr.pixel];
                // In registers while the ray crosses the block.
                Pixel px = w.pixels[lr.pixel];
                for (int64_t k = lr.k0; k < lr.k1; ++k) {
                    const V3 s = r_.at(ray, k);
                    // Positions are >= 0, so truncation is floor.
                    const int ix = int(s.x), iy = int(s.y), iz = int(s.z);
                    const int lx = ix - x0, ly = iy - y0, lz = iz - z0;
                    // Cells whose voxels (and +1 neighbours) the TF hides: no sample needed.
                    const int c = (lx >> 2) | (ly >> 2) << 2 | (lz >> 2) << 4;
                    if (!(shows >> c & 1)) continue;
                    ++samples;
                    if (!(ready >> c & 1)) {
                        fill_cell_gradients(brick, grads, c);
                        ready |= uint64_t(1) << c;
                    }
                    // Value and gradient in one blend of the corners' (dx, dy, dz, value).
                    const F4 vg = blend_corners(grads, lx, ly, lz, s.x - float(ix), s.y - float(iy), s.z - float(iz));
                    const F4 e = r_.lut_.at_linear4(vg[3]);
                    if (e[3] > 0) shade_composite(e, r_.shading_, {vg[0], vg[1], vg[2]}, r_.inv_sp_, ray.view, px);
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
        }
        for (uint32_t y = 0; y < th; ++y)
            for (uint32_t x = 0; x < tw; ++x) {
                const Pixel& px = w.pixels[size_t(y) * T + x];
                float* o = &img.rgba[(size_t(ty0 + y) * img.width + tx0 + x) * 4];
                o[0] = px[0];
                o[1] = px[1];
                o[2] = px[2];
                o[3] = px[3];
            }
    }

private:
    // The tile's view volume against a node's box: the node's corners projected to the
    // image must overlap the tile rectangle (conservative for boxes behind the eye).
    bool overlaps_tile(V3 lo, V3 hi, uint32_t tx0, uint32_t ty0, uint32_t tw, uint32_t th) const {
        float x0, y0, x1, y1;
        if (!project_box(lo, hi, x0, y0, x1, y1)) return true;
        return !(x1 < float(tx0) || y1 < float(ty0) || x0 > float(tx0 + tw) || y0 > float(ty0 + th));
    }

    // Pixel-space bounds of a box (voxel units); false when a corner lies behind the eye.
    bool project_box(V3 lo, V3 hi, float& x0, float& y0, float& x1, float& y1) const {
        x0 = y0 = INFINITY;
        x1 = y1 = -INFINITY;
        const RenderOptions& o = r_.opt_;
        for (int c = 0; c < 8; ++c) {
            const V3 pv{c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z};
            const V3 p{pv.x * float(r_.src_.spacing[0]), pv.y * float(r_.src_.spacing[1]), pv.z * float(r_.src_.spacing[2])};
            const V3 rel = p - r_.eye_;
            const float depth = dot(rel, r_.fwd_);
            float sx = dot(rel, r_.right_), sy = dot(rel, r_.up_);
            if (!r_.ortho_) {
                if (depth <= 1e-6f) return false;
                sx /= depth;
                sy /= depth;
            }
            const float px = (sx / (r_.half_h_ * r_.aspect_) + 1) * 0.5f * float(o.width);
            const float py = (1 - sy / r_.half_h_) * 0.5f * float(o.height);
            x0 = std::min(x0, px);
            x1 = std::max(x1, px);
            y0 = std::min(y0, py);
            y1 = std::max(y1, py);
        }
        return true;
    }

    // The tile-local rectangle of pixels a box may cover, one pixel of margin for rounding;
    // the whole tile when the box reaches behind the eye.
    bool footprint(V3 lo, V3 hi, uint32_t tx0, uint32_t ty0, uint32_t tw, uint32_t th, uint32_t& fx0, uint32_t& fy0,
                   uint32_t& fx1, uint32_t& fy1) const {
        float x0, y0, x1, y1;
        if (!project_box(lo, hi, x0, y0, x1, y1)) {
            fx0 = fy0 = 0;
            fx1 = tw;
            fy1 = th;
            return true;
        }
        const float lx0 = std::floor(x0) - 1 - float(tx0), ly0 = std::floor(y0) - 1 - float(ty0);
        const float lx1 = std::ceil(x1) + 1 - float(tx0), ly1 = std::ceil(y1) + 1 - float(ty0);
        if (lx1 <= 0 || ly1 <= 0 || lx0 >= float(tw) || ly0 >= float(th)) return false;
        fx0 = uint32_t(std::max(0.0f, lx0));
        fy0 = uint32_t(std::max(0.0f, ly0));
        fx1 = uint32_t(std::min(float(tw), lx1));
        fy1 = uint32_t(std::min(float(th), ly1));
        return fx0 < fx1 && fy0 < fy1;
    }

    // Front to back: at each node, children nearer the eye first (the split planes
    // separate the children, so this orders any two of them correctly for any eye).
    void list_blocks(Worker& w, uint32_t tx0, uint32_t ty0, uint32_t tw, uint32_t th) const {
        w.list.clear();
        if (tree_.nodes.empty()) return;
        const V3 eye_v{r_.eye_.x * r_.inv_sp_[0], r_.eye_.y * r_.inv_sp_[1], r_.eye_.z * r_.inv_sp_[2]};
        const V3 back{r_.fwd_.x * r_.inv_sp_[0], r_.fwd_.y * r_.inv_sp_[1], r_.fwd_.z * r_.inv_sp_[2]};
        struct Item {
            int32_t node;
        };
        Item stack[512];
        int sp = 0;
        stack[sp++] = {0};
        while (sp) {
            const Octree::Node& n = tree_.nodes[size_t(stack[--sp].node)];
            if (!r_.lut_.visible(n.mn, n.mx)) {
                const Source& s = r_.src_;
                w.stats.blocks_skipped_tf += uint64_t(std::min(n.x0 + n.size, s.nbx) - n.x0) *
                                             (std::min(n.y0 + n.size, s.nby) - n.y0) *
                                             (std::min(n.z0 + n.size, s.nbz) - n.z0);
                continue;
            }
            const V3 lo{float(n.x0 * kBlock), float(n.y0 * kBlock), float(n.z0 * kBlock)};
            const V3 hi{std::min(float((n.x0 + n.size) * kBlock), r_.lim_.x),
                        std::min(float((n.y0 + n.size) * kBlock), r_.lim_.y),
                        std::min(float((n.z0 + n.size) * kBlock), r_.lim_.z)};
            if (!(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z)) continue;
            if (!overlaps_tile(lo, hi, tx0, ty0, tw, th)) continue;
            if (n.size == 1) {
                w.list.push_back(int32_t(r_.src_.id(n.x0, n.y0, n.z0)));
                continue;
            }
            // Which side of each split plane the eye is on (orthographic: the view direction).
            const float mx = float((n.x0 + n.size / 2) * kBlock), my = float((n.y0 + n.size / 2) * kBlock),
                        mz = float((n.z0 + n.size / 2) * kBlock);
            int near = 0;
            if (r_.ortho_) {
                near = (back.x < 0 ? 1 : 0) | (back.y < 0 ? 2 : 0) | (back.z < 0 ? 4 : 0);
            } else {
                near = (eye_v.x >= mx ? 1 : 0) | (eye_v.y >= my ? 2 : 0) | (eye_v.z >= mz ? 4 : 0);
            }
            // Push far children first so the nearest pops first: order by the number of
            // axes on which a child differs from the near child.
            static constexpr int kByDistance[8] = {7, 6, 5, 3, 4, 2, 1, 0};
            for (int i = 0; i < 8; ++i) {
                const int c = kByDistance[i] ^ near;
                if (n.child[c] >= 0) stack[sp++] = {n.child[c]};
            }
        }
    }

    // The octree's nearest-child-first order is a valid visibility order, but it finishes a
    // subtree before the next: blocks behind the first ones come before blocks beside them,
    // so the front of a tile is complete (and the quadtree opaque) later than it could be.
    // Equal cubes of a grid sorted by their centres' distance from the eye (depth along the
    // view for orthographic) are also in visibility order, and in the order the rays meet them.
    void sort_front_to_back(Worker& w) const {
        const Source& s = r_.src_;
        w.keys.resize(w.list.size());
        for (size_t i = 0; i < w.list.size(); ++i) {
            const uint64_t b = uint64_t(w.list[i]);
            const V3 c{(float(b % s.nbx) + 0.5f) * kBlock * float(s.spacing[0]),
                       (float(b / s.nbx % s.nby) + 0.5f) * kBlock * float(s.spacing[1]),
                       (float(b / (uint64_t(s.nbx) * s.nby)) + 0.5f) * kBlock * float(s.spacing[2])};
            const V3 rel = c - r_.eye_;
            w.keys[i] = {r_.ortho_ ? dot(rel, r_.fwd_) : dot(rel, rel), w.list[i]};
        }
        std::sort(w.keys.begin(), w.keys.end(), [](const auto& a, const auto& b) {
            return a.first < b.first || (a.first == b.first && a.second < b.second);
        });
        for (size_t i = 0; i < w.list.size(); ++i) w.list[i] = w.keys[i].second;
    }

    // Central differences at the 5^3 corners the samples of cell c use (block voxels
    // 4c .. 4c + 4), the same differences gradient_c() takes.
    static void fill_cell_gradients(const float* brick, float* grads, int c) {
        const int cx = 4 * (c & 3), cy = 4 * ((c >> 2) & 3), cz = 4 * (c >> 4);
        constexpr ptrdiff_t sy = kBrick, sz = ptrdiff_t(kBrick) * kBrick;
        for (int z = cz; z <= cz + 4; ++z)
            for (int y = cy; y <= cy + 4; ++y) {
                const float* v = brick + ((z + kApronLo) * sz + (y + kApronLo) * sy + kApronLo);
                float* g = grads + (size_t(z) * kGradSide + y) * kGradSide * 4;
                for (int x = cx; x <= cx + 4; ++x) {
                    g[4 * x + 0] = v[x + 1] - v[x - 1];
                    g[4 * x + 1] = v[x + sy] - v[x - sy];
                    g[4 * x + 2] = v[x + sz] - v[x - sz];
                    g[4 * x + 3] = v[x];
                }
            }
    }

    // trilinear_c() and gradient_c() from the cached corners: the same blend, four lanes at once.
    static F4 blend_corners(const float* grads, int lx, int ly, int lz, float a, float b, float c) {
        constexpr size_t sy = size_t(kGradSide) * 4, sz = size_t(kGradSide) * kGradSide * 4;
        const float* g = grads + size_t(lz) * sz + size_t(ly) * sy + size_t(lx) * 4;
        auto ld = [](const float* q) {
            F4 v;
            std::memcpy(&v, q, sizeof v);
            return v;
        };
        const F4 x00 = lerp4(ld(g), ld(g + 4), a), x10 = lerp4(ld(g + sy), ld(g + sy + 4), a);
        const F4 x01 = lerp4(ld(g + sz), ld(g + sz + 4), a), x11 = lerp4(ld(g + sz + sy), ld(g + sz + sy + 4), a);
        const F4 y0 = lerp4(x00, x10, b), y1 = lerp4(x01, x11, b);
        return lerp4(y0, y1, c);
    }

    // Bit c: a sample in cell c of block b may show. Such a sample interpolates voxels
    // [4c, 4c + 5) of its block, inside cells c .. c + 1 on each axis, so the TF is asked
    // about the joined ranges of those cells (from the cell ranges: nothing is decoded).
    // It depends on the block and the TF alone: computed once per frame and thread.
    uint64_t visible_cells(Worker& w, uint64_t b) const {
        if (w.cells_frame[b] == w.frame) return w.cells_of[b];
        const Source& s = r_.src_;
        uint32_t bx, by, bz;
        s.block_xyz(b, bx, by, bz);
        const uint32_t ncx = s.nbx * 4, ncy = s.nby * 4, ncz = s.nbz * 4;
        uint64_t visible = 0;
        for (int c = 0; c < 64; ++c) {
            const uint32_t cx = 4 * bx + uint32_t(c & 3), cy = 4 * by + uint32_t((c >> 2) & 3), cz = 4 * bz + uint32_t(c >> 4);
            float mn = INFINITY, mx = -INFINITY;
            for (uint32_t z = cz; z < std::min(cz + 2, ncz); ++z)
                for (uint32_t y = cy; y < std::min(cy + 2, ncy); ++y)
                    for (uint32_t x = cx; x < std::min(cx + 2, ncx); ++x) {
                        const size_t i = size_t(s.id(x / 4, y / 4, z / 4)) * 64 + (x & 3) + (y & 3) * 4 + (z & 3) * 16;
                        mn = std::min(mn, lod_.cmin[i]);
                        mx = std::max(mx, lod_.cmax[i]);
                    }
            if (mn <= mx && r_.lut_.visible(mn, mx)) visible |= uint64_t(1) << c;
        }
        w.cells_of[b] = visible;
        w.cells_frame[b] = w.frame;
        return visible;
    }

    // The slot holding block b's decoded cells, with at least the cells in `need` decoded
    // (constant blocks are filled, not decoded).
    const float* decoded_cells(Worker& w, uint64_t b, uint64_t need) const {
        const Source& s = r_.src_;
        if (w.slot_of[b] < 0) {
            const uint32_t slot = w.next_slot;
            w.next_slot = (w.next_slot + 1) % uint32_t(w.block_in.size());
            if (w.block_in[slot] >= 0) w.slot_of[size_t(w.block_in[slot])] = -1;
            w.block_in[slot] = int64_t(b);
            w.slot_of[b] = int32_t(slot);
            w.cells_in[slot] = 0;
            if (s.bmin[b] == s.bmax[b]) {
                float* dst = w.decoded.get() + size_t(slot) * 4096;
                std::fill(dst, dst + 4096, s.bmin[b]);
                w.cells_in[slot] = ~uint64_t(0);
            }
        }
        const uint32_t slot = uint32_t(w.slot_of[b]);
        float* dst = w.decoded.get() + size_t(slot) * 4096;
        uint64_t missing = need & ~w.cells_in[slot];
        if (!missing) return dst;
        const int level = lod_.level ? lod_.level[b] : 0;
        if (w.cells_in[slot] == 0) {
            ++w.stats.blocks_decoded;
            ++w.stats.blocks_at_level[level];
            if (level > 0)
                w.stats.lod_footprint_px = std::max(w.stats.lod_footprint_px, double(lod_.voxel_px[b]) * (1 << level));
        }
        w.cells_in[slot] |= missing;
        if (level == 0) {
            w.stats.cells_decoded += uint64_t(std::popcount(missing));
            w.stats.cells_at_level[0] += uint64_t(std::popcount(missing));
            w.stats.coefficients_decoded += 64 * uint64_t(std::popcount(missing));
            for (; missing; missing &= missing - 1) s.cell(b, std::countr_zero(missing), dst);
        } else {
            // The block's averages padded with its neighbours' (at the same level), so the
            // blend runs on across faces as over one grid of averages: no flat rim at faces.
            const int n = kBlock >> level, m = n + 2;
            uint32_t bc[3];
            s.block_xyz(b, bc[0], bc[1], bc[2]);
            const uint32_t nbk[3] = {s.nbx, s.nby, s.nbz};
            // Per axis and padded index: the neighbour offset (-1, 0, 1) and the average in
            // it, clamped to the volume's blocks (beyond them the edge averages repeat).
            int8_t nb[3][10], at[3][10];
            for (int a = 0; a < 3; ++a)
                for (int i = 0; i < m; ++i) {
                    const int g = std::clamp(int(bc[a]) * n + i - 1, 0, int(nbk[a]) * n - 1);
                    nb[a][i] = int8_t(g / n - int(bc[a]));
                    at[a][i] = int8_t(g % n);
                }
            const float* around[3][3][3] = {};
            for (int oz = -1; oz <= 1; ++oz)
                for (int oy = -1; oy <= 1; ++oy)
                    for (int ox = -1; ox <= 1; ++ox) {
                        const int64_t x = int64_t(bc[0]) + ox, y = int64_t(bc[1]) + oy, z = int64_t(bc[2]) + oz;
                        if (x < 0 || y < 0 || z < 0 || x >= s.nbx || y >= s.nby || z >= s.nbz) continue;
                        // The neighbour's cells at the shared face, edge or corner.
                        uint64_t cells = 0;
                        for (int c = 0; c < 64; ++c) {
                            const int q[3] = {c & 3, (c >> 2) & 3, c >> 4}, o[3] = {ox, oy, oz};
                            bool near = true;
                            for (int a = 0; a < 3; ++a) near = near && (o[a] == 0 || q[a] == (o[a] < 0 ? 3 : 0));
                            if (near) cells |= uint64_t(1) << c;
                        }
                        around[oz + 1][oy + 1][ox + 1] =
                            averages(w, s.id(uint32_t(x), uint32_t(y), uint32_t(z)), level, cells);
                    }
            float padded[10 * 10 * 10];
            for (int k = 0; k < m; ++k)
                for (int j = 0; j < m; ++j)
                    for (int i = 0; i < m; ++i)
                        padded[(k * m + j) * m + i] =
                            around[nb[2][k] + 1][nb[1][j] + 1][nb[0][i] + 1][(at[2][k] * n + at[1][j]) * n + at[0][i]];
            expand_block(padded, level, dst);
            w.cells_in[slot] = ~uint64_t(0);
        }
        return dst;
    }

    // Block b's averages at `level` (1 or 2), at least those of the cells in `need`, decoded
    // once per frame and thread while cached. Level 2 decodes the whole block (64
    // coefficients); level 1 the cells asked for (8 each), as a neighbour lends only a face.
    const float* averages(Worker& w, uint64_t b, int level, uint64_t need) const {
        const size_t key = 2 * size_t(b) + size_t(level - 1);
        if (w.coarse_slot_of[key] < 0) {
            const uint32_t slot = w.next_coarse;
            w.next_coarse = (w.next_coarse + 1) % uint32_t(w.coarse_key.size());
            if (w.coarse_key[slot] >= 0) w.coarse_slot_of[size_t(w.coarse_key[slot])] = -1;
            w.coarse_key[slot] = int64_t(key);
            w.coarse_slot_of[key] = int32_t(slot);
            w.coarse_cells[slot] = 0;
        }
        const uint32_t slot = uint32_t(w.coarse_slot_of[key]);
        float* out = w.coarse.get() + size_t(slot) * 512;
        uint64_t missing = need & ~w.coarse_cells[slot];
        if (!missing) return out;
        if (level == 2) {
            r_.src_.coarse_block(b, 2, out);
            w.coarse_cells[slot] = ~uint64_t(0);
            w.stats.cells_decoded += 64;
            w.stats.cells_at_level[2] += 64;
            w.stats.coefficients_decoded += 64;
            return out;
        }
        w.coarse_cells[slot] |= missing;
        const uint64_t n = uint64_t(std::popcount(missing));
        w.stats.cells_decoded += n;
        w.stats.cells_at_level[1] += n;
        w.stats.coefficients_decoded += 8 * n;
        for (; missing; missing &= missing - 1) r_.src_.level1_cell(b, std::countr_zero(missing), out);
        return out;
    }

    // The block's voxels plus apron (1 below, 2 above), assembled from decoded cells: the
    // visible cells and their neighbours (a gradient reads one voxel beyond the cell's
    // corners), in this block and the 26 around it. Cells nobody samples stay undecoded.
    const float* make_brick(Worker& w, uint32_t bx, uint32_t by, uint32_t bz, uint64_t visible) const {
        const Source& s = r_.src_;
        const uint64_t me = s.id(bx, by, bz);
        if (w.brick_slot_of[me] >= 0) {
            w.brick_slot = uint32_t(w.brick_slot_of[me]);
            return w.bricks.get() + size_t(w.brick_slot) * kBrickFloats;
        }
        const uint32_t bslot = w.next_brick;
        w.next_brick = (w.next_brick + 1) % uint32_t(w.brick_in.size());
        if (w.brick_in[bslot] >= 0) w.brick_slot_of[size_t(w.brick_in[bslot])] = -1;
        w.brick_in[bslot] = int64_t(me);
        w.brick_slot_of[me] = int32_t(bslot);
        w.brick_slot = bslot;
        w.grads_ready[bslot] = 0;
        float* brick = w.bricks.get() + size_t(bslot) * kBrickFloats;

        // Needed cells, local cell coordinates -1 .. 4 (index + 1): the visible ones dilated.
        bool need[6][6][6] = {};
        for (uint64_t v = visible; v; v &= v - 1) {
            const int c = std::countr_zero(v), cx = c & 3, cy = (c >> 2) & 3, cz = c >> 4;
            for (int z = cz; z <= cz + 2; ++z)
                for (int y = cy; y <= cy + 2; ++y)
                    for (int x = cx; x <= cx + 2; ++x) need[z][y][x] = true;
        }
        // Per axis, for brick index i: the block offset (-1, 0, 1) and the voxel in that block,
        // after clamping to the volume (beyond its edges the edge voxels repeat).
        int8_t nb[3][kBrick], vox[3][kBrick];
        const uint32_t base[3] = {bx * kBlock, by * kBlock, bz * kBlock}, dim[3] = {s.dims.x, s.dims.y, s.dims.z};
        for (int a = 0; a < 3; ++a)
            for (int i = 0; i < kBrick; ++i) {
                const int g = std::clamp(int(base[a]) + i - kApronLo, 0, int(dim[a]) - 1);
                nb[a][i] = int8_t(g / kBlock - int(base[a]) / kBlock);
                vox[a][i] = int8_t(g % kBlock);
            }
        // The 27 neighbours' decoded voxels (null: none needed there).
        const float* blocks[3][3][3] = {};
        const uint32_t nbk[3] = {s.nbx, s.nby, s.nbz}, bc[3] = {bx, by, bz};
        for (int oz = -1; oz <= 1; ++oz)
            for (int oy = -1; oy <= 1; ++oy)
                for (int ox = -1; ox <= 1; ++ox) {
                    const int o[3] = {ox, oy, oz};
                    bool inside = true;
                    for (int a = 0; a < 3; ++a)
                        inside = inside && int(bc[a]) + o[a] >= 0 && int(bc[a]) + o[a] < int(nbk[a]);
                    if (!inside) continue;
                    // The part of the needed grid inside this neighbour: its cells lo[a] .. hi[a].
                    int clo[3], chi[3];
                    for (int a = 0; a < 3; ++a) {
                        clo[a] = o[a] < 0 ? 3 : 0;
                        chi[a] = o[a] > 0 ? 0 : 3;
                    }
                    uint64_t mask = 0;
                    for (int z = clo[2]; z <= chi[2]; ++z)
                        for (int y = clo[1]; y <= chi[1]; ++y)
                            for (int x = clo[0]; x <= chi[0]; ++x)
                                if (need[z + 4 * oz + 1][y + 4 * oy + 1][x + 4 * ox + 1])
                                    mask |= uint64_t(1) << (x + 4 * y + 16 * z);
                    if (mask)
                        blocks[oz + 1][oy + 1][ox + 1] = decoded_cells(w, s.id(bx + ox, by + oy, bz + oz), mask);
                }
        // Rows of the brick: the middle 16 voxels from one block where no clamping applies.
        static const float kZeros[4096] = {};
        const bool plain_x = nb[0][1] == 0 && vox[0][1] == 0 && nb[0][kBlock] == 0 && vox[0][kBlock] == kBlock - 1;
        for (int k = 0; k < kBrick; ++k)
            for (int j = 0; j < kBrick; ++j) {
                const float* rows[3];
                for (int ox = 0; ox < 3; ++ox) {
                    const float* blk = blocks[nb[2][k] + 1][nb[1][j] + 1][ox];
                    rows[ox] = (blk ? blk : kZeros) + (size_t(vox[2][k]) * kBlock + size_t(vox[1][j])) * kBlock;
                }
                float* row = brick + (size_t(k) * kBrick + j) * kBrick;
                if (plain_x) {
                    row[0] = rows[nb[0][0] + 1][vox[0][0]];
                    std::memcpy(row + 1, rows[1], kBlock * sizeof(float));
                    for (int i = kBlock + 1; i < kBrick; ++i) row[i] = rows[nb[0][i] + 1][vox[0][i]];
                } else {
                    for (int i = 0; i < kBrick; ++i) row[i] = rows[nb[0][i] + 1][vox[0][i]];
                }
            }
        // The cell ranges over-cover what a cell's samples read (eight cells for 5^3
        // voxels); the decoded voxels settle it for the candidates.
        uint64_t shows = 0;
        for (uint64_t v = visible; v; v &= v - 1) {
            const int c = std::countr_zero(v);
            const int cx = kApronLo + 4 * (c & 3), cy = kApronLo + 4 * ((c >> 2) & 3), cz = kApronLo + 4 * (c >> 4);
            float mn = INFINITY, mx = -INFINITY;
            for (int z = cz; z < cz + 5; ++z)
                for (int y = cy; y < cy + 5; ++y) {
                    const float* row = brick + (size_t(z) * kBrick + y) * kBrick + cx;
                    for (int x = 0; x < 5; ++x) {
                        mn = std::min(mn, row[x]);
                        mx = std::max(mx, row[x]);
                    }
                }
            if (r_.lut_.visible(mn, mx)) shows |= uint64_t(1) << c;
        }
        w.brick_cells[bslot] = shows;
        return brick;
    }

    const Renderer& r_;
    const Octree& tree_;
    const LodPlan& lod_;
};

// The reference: each ray on its own, every sample through the source's voxel access.
WVOL_HOT_CLONES void render_ray_order(const Renderer& r, uint32_t tx0, uint32_t ty0, Image& img, RenderStats& st) {
    const Source& s = r.src_;
    const uint32_t T = r.opt_.tile;
    const uint32_t tw = std::min(T, r.opt_.width - tx0), th = std::min(T, r.opt_.height - ty0);
    const int dx = int(s.dims.x) - 1, dy = int(s.dims.y) - 1, dz = int(s.dims.z) - 1;
    auto fetch = [&](int x, int y, int z) {
        return s.voxel(uint32_t(std::clamp(x, 0, dx)), uint32_t(std::clamp(y, 0, dy)), uint32_t(std::clamp(z, 0, dz)));
    };
    const float ert = float(r.opt_.ert_threshold);
    for (uint32_t y = 0; y < th; ++y)
        for (uint32_t x = 0; x < tw; ++x) {
            const Ray ray = r.ray(tx0 + x, ty0 + y);
            Pixel px{0, 0, 0, 0};
            // Walk the blocks the ray crosses in order, with the same boxes as the object-order
            // renderer, so both take exactly the same samples.
            int64_t k0, k1;
            const V3 vlo{0, 0, 0};
            if (r.span(ray, vlo, r.lim_, k0, k1)) {
                bool stop = false;
                for (int64_t k = k0; k < k1 && !stop; ++k) {
                    const V3 p = r.at(ray, k);
                    if (!Renderer::inside(p, vlo, r.lim_)) continue;
                    ++st.samples;
                    composite(r.lut_, r.shading_, fetch, p.x, p.y, p.z, r.inv_sp_, ray.view, px);
                    if (px[3] >= ert) {
                        ++st.rays_terminated;
                        stop = true;
                    }
                }
            }
            float* o = &img.rgba[(size_t(ty0 + y) * img.width + tx0 + x) * 4];
            o[0] = px[0];
            o[1] = px[1];
            o[2] = px[2];
            o[3] = px[3];
        }
}

Status check(const RenderOptions& o, const Camera& c, const TransferFunction& tf, const Dims& d) {
    if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
        return {ErrorCode::kInvalidArgument, "image size must be 1..16384 on each side"};
    if (o.tile != 16 && o.tile != 32) return {ErrorCode::kInvalidArgument, "tile size must be 16 or 32"};
    if (!(o.step > 0.01 && o.step <= 64)) return {ErrorCode::kInvalidArgument, "step must be in (0.01, 64] voxels"};
    if (!(o.ert_threshold > 0)) return {ErrorCode::kInvalidArgument, "early ray termination threshold must be > 0"};
    if (c.orthographic ? !(c.ortho_half_height > 0) : !(c.fov_deg > 0 && c.fov_deg < 180))
        return {ErrorCode::kInvalidArgument, "field of view must be in (0, 180) degrees"};
    const V3 f = to_v3(c.at) - to_v3(c.eye);
    if (!(dot(f, f) > 0)) return {ErrorCode::kInvalidArgument, "camera eye and target coincide"};
    const V3 side = cross(f, to_v3(c.up));
    if (!(dot(side, side) > 0)) return {ErrorCode::kInvalidArgument, "camera up is parallel to the view direction"};
    if (o.lod != kLodAuto && (o.lod < 0 || o.lod > 2)) return {ErrorCode::kInvalidArgument, "level of detail must be 0, 1, 2 or auto"};
    if (o.lod != 0 && o.method == Method::kRayOrder)
        return {ErrorCode::kInvalidArgument, "levels of detail need the object-order renderer (the ray-order reference has none)"};
    if (o.lod == kLodAuto && !(o.lod_error > 0 && o.lod_error <= 1e6))
        return {ErrorCode::kInvalidArgument, "level-of-detail error must be in (0, 1e6] pixels"};
    if (tf.color.empty() || tf.opacity.empty()) return {ErrorCode::kInvalidArgument, "transfer function has no points"};
    if (d.x < 2 || d.y < 2 || d.z < 2) return {ErrorCode::kInvalidArgument, "volume must be at least 2 voxels on each axis"};
    return Status::Ok();
}

// What a VolumeRenderer keeps between frames: the source with its block ranges, the
// octree (it depends on the volume alone) and the workers' scratch memory.
struct State {
    std::unique_ptr<Source> src;
    Octree tree;
    bool tree_built = false;
    std::vector<std::unique_ptr<Worker>> workers;
    // The last frame's table and what it was built from: an unchanged TF and step reuse it
    // (building one evaluates the TF's exact maxima for 4096 bins, milliseconds a frame).
    std::optional<TfTable> table;
    TransferFunction table_tf;
    double table_dt = 0;
    // Level of detail: per block the frame's level and voxel footprint; per cell the range
    // of the cells +-1 around it (a coarse voxel blends those cells' averages), and an
    // octree from those ranges, built at the first frame that uses levels.
    std::vector<uint8_t> lod_level;
    std::vector<float> lod_px;
    std::vector<float> lod_cmin, lod_cmax;
    Octree lod_tree;
};

void build_lod_ranges(State& state) {
    const Source& s = *state.src;
    if (!state.lod_cmin.empty() || s.blocks() == 0) return;
    state.lod_cmin.resize(s.cmin.size());
    state.lod_cmax.resize(s.cmax.size());
    const int64_t ncx = int64_t(s.nbx) * 4, ncy = int64_t(s.nby) * 4, ncz = int64_t(s.nbz) * 4;
    for (uint64_t b = 0; b < s.blocks(); ++b) {
        uint32_t bx, by, bz;
        s.block_xyz(b, bx, by, bz);
        for (int c = 0; c < 64; ++c) {
            const int64_t cx = 4 * int64_t(bx) + (c & 3), cy = 4 * int64_t(by) + ((c >> 2) & 3),
                          cz = 4 * int64_t(bz) + (c >> 4);
            float mn = INFINITY, mx = -INFINITY;
            for (int64_t z = std::max<int64_t>(cz - 1, 0); z <= std::min(cz + 1, ncz - 1); ++z)
                for (int64_t y = std::max<int64_t>(cy - 1, 0); y <= std::min(cy + 1, ncy - 1); ++y)
                    for (int64_t x = std::max<int64_t>(cx - 1, 0); x <= std::min(cx + 1, ncx - 1); ++x) {
                        const size_t i = size_t(s.id(uint32_t(x / 4), uint32_t(y / 4), uint32_t(z / 4))) * 64 +
                                         size_t((x & 3) + 4 * (y & 3) + 16 * (z & 3));
                        mn = std::min(mn, s.cmin[i]);
                        mx = std::max(mx, s.cmax[i]);
                    }
            state.lod_cmin[b * 64 + size_t(c)] = mn;
            state.lod_cmax[b * 64 + size_t(c)] = mx;
        }
    }
    state.lod_tree.build(s, 1);
}

// Per block: the footprint in pixels of one voxel (its largest side) at the block's nearest
// depth, and the level: forced, or under kLodAuto the coarsest whose 2^l-voxel average stays
// within the budget. Blocks reaching to or behind the eye stay at level 0.
void plan_lod(State& state, const Renderer& r, const RenderOptions& opt) {
    const Source& s = *state.src;
    state.lod_level.assign(s.blocks(), uint8_t(opt.lod > 0 ? opt.lod : 0));
    state.lod_px.assign(s.blocks(), 0.0f);
    const double voxel_mm = std::max({s.spacing[0], s.spacing[1], s.spacing[2]});
    // Pixels per mm at unit depth (perspective) or everywhere (orthographic).
    const double px_per_mm = double(opt.height) / (2 * double(r.half_h_));
    for (uint64_t b = 0; b < s.blocks(); ++b) {
        uint32_t bx, by, bz;
        s.block_xyz(b, bx, by, bz);
        V3 lo, hi;
        r.block_box(bx, by, bz, lo, hi);
        double depth = INFINITY;
        for (int c = 0; c < 8; ++c) {
            const V3 p{float((c & 1 ? hi.x : lo.x) * s.spacing[0]), float((c & 2 ? hi.y : lo.y) * s.spacing[1]),
                       float((c & 4 ? hi.z : lo.z) * s.spacing[2])};
            depth = std::min(depth, double(dot(p - r.eye_, r.fwd_)));
        }
        double px = INFINITY;
        if (r.ortho_) {
            px = voxel_mm * px_per_mm;
        } else if (depth > 1e-3) {
            px = voxel_mm * px_per_mm / depth;
        }
        state.lod_px[b] = float(std::min(px, 1e30));
        // Level 1 is skipped: its averages cost more to decode and expand than the voxels
        // they replace (bench/RESULTS.md, "Levels of detail": 1.1-1.4x level 0's frame time).
        if (opt.lod == kLodAuto) state.lod_level[b] = px * 4 <= opt.lod_error ? 2 : 0;
    }
}

bool same_tf(const TransferFunction& a, const TransferFunction& b) {
    auto color_eq = [](const TransferFunction::ColorPoint& p, const TransferFunction::ColorPoint& q) {
        return p.x == q.x && p.r == q.r && p.g == q.g && p.b == q.b;
    };
    auto opacity_eq = [](const TransferFunction::OpacityPoint& p, const TransferFunction::OpacityPoint& q) {
        return p.x == q.x && p.a == q.a;
    };
    return std::equal(a.color.begin(), a.color.end(), b.color.begin(), b.color.end(), color_eq) &&
           std::equal(a.opacity.begin(), a.opacity.end(), b.opacity.begin(), b.opacity.end(), opacity_eq) &&
           a.opacity_unit_distance == b.opacity_unit_distance;
}

// Guided self-scheduling: a thread takes a run of consecutive tiles (tile_run_length) that
// shrinks to one tile at the end. Single tiles handed out in turn would make every thread
// decode every block; the shrinking runs still balance the load.
class LocalPool final : public TilePool {
public:
    bool take(uint64_t tiles, uint64_t row, int workers, uint64_t& first, uint64_t& count) override {
        first = next_.load(std::memory_order_relaxed);
        do {
            if (first >= tiles) return false;
            count = tile_run_length(tiles - first, row, uint64_t(std::max(workers, 1)));
        } while (!next_.compare_exchange_weak(first, first + count, std::memory_order_relaxed));
        return true;
    }

private:
    std::atomic<uint64_t> next_{0};
};

Result<Image> run(State& state, const Camera& cam, const TransferFunction& tf, const RenderOptions& opt,
                  RenderStats* stats_out, TilePool* shared_pool) {
    const Source& src = *state.src;
    WVOL_RETURN_IF_ERROR(check(opt, cam, tf, src.dims));
    WVOL_RETURN_IF_ERROR(detail::validate_transfer_function(tf));
    const auto t0 = Clock::now();
    // The table spans the volume's decoded range (finite block headers only: NaN voxels
    // map to entry 0 and infinities clamp to the ends).
    double lo = INFINITY, hi = -INFINITY;
    for (uint64_t b = 0; b < src.blocks(); ++b) {
        if (std::isfinite(src.bmin[b]) && src.bmin[b] < lo) lo = src.bmin[b];
        if (std::isfinite(src.bmax[b]) && src.bmax[b] > hi) hi = src.bmax[b];
    }
    if (!(lo <= hi)) lo = hi = 0;
    // Snapped outwards to a grid of a sixteenth of the span (a power of two), so files of the
    // same volume whose decoded extremes differ a little (another keep, a scene) get the same
    // table, and the same image where their voxels agree.
    if (hi > lo) {
        const double grid = std::exp2(std::ceil(std::log2((hi - lo) / 16)));
        lo = std::floor(lo / grid) * grid;
        hi = std::ceil(hi / grid) * grid;
    }
    const double dt_mm = opt.step * std::min({src.spacing[0], src.spacing[1], src.spacing[2]});
    if (!state.table || state.table_dt != dt_mm || !same_tf(state.table_tf, tf)) {
        state.table.reset();
        auto table = TfTable::build(tf, lo, hi);
        if (!table.ok()) return table.status();
        auto stepped = table->for_step(dt_mm);
        if (!stepped.ok()) return stepped.status();
        state.table = std::move(stepped).value();
        state.table_tf = tf;
        state.table_dt = dt_mm;
    }
    Renderer r(src, cam, tf, opt, *state.table, dt_mm);
    if (opt.method == Method::kObjectOrder && !state.tree_built) {
        state.tree.build(src);
        state.tree_built = true;
    }
    const Octree* tree = &state.tree;
    LodPlan lod{nullptr, nullptr, src.cmin.data(), src.cmax.data()};
    if (opt.method == Method::kObjectOrder && opt.lod != 0) {
        plan_lod(state, r, opt);
        // All at level 0 (a large image): the plain render, with its tighter culling.
        if (std::any_of(state.lod_level.begin(), state.lod_level.end(), [](uint8_t l) { return l > 0; })) {
            build_lod_ranges(state);
            lod = {state.lod_level.data(), state.lod_px.data(), state.lod_cmin.data(), state.lod_cmax.data()};
            tree = &state.lod_tree;
        }
    }
    RenderStats stats;
    stats.seconds_octree = since(t0);

    Image img;
    img.width = opt.width;
    img.height = opt.height;
    img.rgba.assign(size_t(opt.width) * opt.height * 4, 0.0f);
    const uint32_t ntx = (opt.width + opt.tile - 1) / opt.tile, nty = (opt.height + opt.tile - 1) / opt.tile;
    const uint64_t ntiles = uint64_t(ntx) * nty;
    const std::vector<uint32_t> order = tile_order(ntx, nty);
    int threads = opt.threads > 0 ? opt.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    threads = int(std::min<uint64_t>(uint64_t(threads), ntiles));
    LocalPool local_pool;
    TilePool& tiles = shared_pool ? *shared_pool : local_pool;
    std::vector<RenderStats> per(static_cast<size_t>(threads));
    const auto t1 = Clock::now();
    ObjectOrder oo(r, *tree, lod);
    if (opt.method == Method::kObjectOrder && state.workers.size() < size_t(threads))
        state.workers.resize(size_t(threads));
    auto work = [&](int t) {
        Worker* w = nullptr;
        if (opt.method == Method::kObjectOrder) {
            // Each thread allocates (and first touches) its own worker's memory.
            auto& slot = state.workers[size_t(t)];
            if (!slot) slot = std::make_unique<Worker>(src.blocks(), opt.tile);
            w = slot.get();
            w->begin_frame(opt.tile);
        }
        RenderStats& st = w ? w->stats : per[size_t(t)];
        uint64_t mine = 0;
        std::vector<RenderStats::TileTime> times;
        for (uint64_t first, n; tiles.take(ntiles, ntx, threads, first, n);) {
            for (uint64_t k = first; k < std::min(first + n, ntiles); ++k) {
                const auto tt = Clock::now();
                const uint32_t i = order[k];
                const uint32_t tx0 = i % ntx * opt.tile, ty0 = i / ntx * opt.tile;
                if (w)
                    oo.render_tile(*w, tx0, ty0, img);
                else
                    render_ray_order(r, tx0, ty0, img, st);
                times.push_back({i, since(tt)});
                ++mine;
            }
        }
        st.tiles = mine;
        st.tile_times = std::move(times);
        if (w) per[size_t(t)] = w->stats;
    };
    // Tiles are pulled from the pool, so if the system refuses a thread the others take its share.
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) {
        try {
            pool.emplace_back(work, t);
        } catch (const std::system_error&) {
            break;
        } catch (const std::bad_alloc&) {
            break;
        }
    }
    work(0);
    for (auto& th : pool) th.join();
    stats.seconds_render = since(t1);
    for (const RenderStats& s : per) {
        stats.tiles += s.tiles;
        stats.tiles_per_thread.push_back(s.tiles);
        stats.blocks_listed += s.blocks_listed;
        stats.blocks_skipped_tf += s.blocks_skipped_tf;
        stats.blocks_skipped_opaque += s.blocks_skipped_opaque;
        stats.blocks_decoded += s.blocks_decoded;
        stats.cells_decoded += s.cells_decoded;
        for (int l = 0; l < 3; ++l) {
            stats.cells_at_level[l] += s.cells_at_level[l];
            stats.blocks_at_level[l] += s.blocks_at_level[l];
        }
        stats.lod_footprint_px = std::max(stats.lod_footprint_px, s.lod_footprint_px);
        stats.coefficients_decoded += s.coefficients_decoded;
        stats.samples += s.samples;
        stats.rays_terminated += s.rays_terminated;
        stats.tiles_stopped_opaque += s.tiles_stopped_opaque;
        stats.tile_times.insert(stats.tile_times.end(), s.tile_times.begin(), s.tile_times.end());
    }
    if (stats_out) *stats_out = std::move(stats);
    return img;
}

}  // namespace

std::vector<uint32_t> tile_order(uint32_t tiles_x, uint32_t tiles_y) {
    // The Hilbert curve over the enclosing power-of-two square, cells outside left out:
    // consecutive cells stay neighbours, so a run of them is a compact patch.
    uint32_t side = 1;
    while (side < std::max(tiles_x, tiles_y)) side *= 2;
    std::vector<uint32_t> order;
    order.reserve(size_t(tiles_x) * tiles_y);
    for (uint64_t d = 0; d < uint64_t(side) * side; ++d) {
        uint32_t x = 0, y = 0;
        uint64_t t = d;
        for (uint32_t s = 1; s < side; s *= 2) {
            const uint32_t rx = uint32_t(1 & (t / 2)), ry = uint32_t(1 & (t ^ rx));
            if (ry == 0) {
                if (rx == 1) {
                    x = s - 1 - x;
                    y = s - 1 - y;
                }
                std::swap(x, y);
            }
            x += s * rx;
            y += s * ry;
            t /= 4;
        }
        if (x < tiles_x && y < tiles_y) order.push_back(y * tiles_x + x);
    }
    return order;
}

uint64_t tile_run_length(uint64_t left, uint64_t row, uint64_t workers) {
    const uint64_t share = left / (4 * std::max<uint64_t>(workers, 1));
    return std::clamp<uint64_t>(share, 1, std::max<uint64_t>(2 * row, 1));
}

struct VolumeRenderer::Impl {
    State state;
};

VolumeRenderer::VolumeRenderer(const CompressedVolume& volume) : impl_(std::make_unique<Impl>()) {
    impl_->state.src = std::make_unique<CompressedSource>(volume);
}
VolumeRenderer::VolumeRenderer(const VolumeView& volume) : impl_(std::make_unique<Impl>()) {
    if (volume.data) impl_->state.src = std::make_unique<RawSource>(volume);
}
VolumeRenderer::~VolumeRenderer() = default;
VolumeRenderer::VolumeRenderer(VolumeRenderer&&) noexcept = default;
VolumeRenderer& VolumeRenderer::operator=(VolumeRenderer&&) noexcept = default;

Result<Image> VolumeRenderer::render(const Camera& camera, const TransferFunction& tf, const RenderOptions& options,
                                     RenderStats* stats, TilePool* pool) {
    if (!impl_->state.src) return Status(ErrorCode::kInvalidArgument, "no voxel data");
    return run(impl_->state, camera, tf, options, stats, pool);
}

Result<Image> render(const CompressedVolume& volume, const Camera& camera, const TransferFunction& tf,
                     const RenderOptions& options, RenderStats* stats) {
    return VolumeRenderer(volume).render(camera, tf, options, stats);
}

Result<Image> render(const VolumeView& volume, const Camera& camera, const TransferFunction& tf,
                     const RenderOptions& options, RenderStats* stats) {
    return VolumeRenderer(volume).render(camera, tf, options, stats);
}

double image_psnr(const Image& a, const Image& b) {
    if (a.width != b.width || a.height != b.height || a.rgba.size() != b.rgba.size())
        return std::numeric_limits<double>::quiet_NaN();
    double se = 0;
    uint64_t n = 0;
    for (size_t i = 0; i < a.rgba.size(); i += 4)
        for (int c = 0; c < 3; ++c) {
            const double d = std::clamp(double(a.rgba[i + c]), 0.0, 1.0) - std::clamp(double(b.rgba[i + c]), 0.0, 1.0);
            se += d * d;
            ++n;
        }
    if (se == 0) return std::numeric_limits<double>::infinity();
    return 10 * std::log10(double(n) / se);
}

}  // namespace wvol::render
