// The ray caster on small synthetic volumes whose right image is known.
#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "fifo_cache.h"
#include "test_util.h"
#include "wvol/render.h"
#include "wvol/wvol.h"

namespace wvol::test {
namespace {

using render::Camera;
using render::Image;
using render::RenderOptions;
using render::RenderStats;
using render::TransferFunction;

// Opacity `a` per unit distance for values >= `from`, 0 below; one colour.
TransferFunction ramp_tf(double from, double a, double r = 1, double g = 0.5, double b = 0.25) {
    TransferFunction tf;
    tf.name = "test";
    tf.color = {{0, r, g, b}};
    tf.opacity = {{from - 1e-3, 0}, {from, a}};
    tf.opacity_unit_distance = 1;
    tf.shade = false;
    return tf;
}

TestVolume constant_volume(Dims d, int16_t v) {
    TestVolume t = blank(VoxelType::kI16, d);
    for (uint64_t i = 0; i < d.count(); ++i) t.set<int16_t>(i, v);
    return t;
}

// A looking-down-z orthographic camera centred on the volume's x-y extent.
Camera ortho_along_z(Dims d, double distance) {
    Camera c;
    c.orthographic = true;
    c.eye = {(d.x - 1) / 2.0, (d.y - 1) / 2.0, -distance};
    c.at = {(d.x - 1) / 2.0, (d.y - 1) / 2.0, 0};
    c.up = {0, 1, 0};
    c.ortho_half_height = (d.y - 1) / 4.0;  // the middle half: every ray crosses the full depth
    return c;
}

const float* pixel(const Image& im, uint32_t x, uint32_t y) { return &im.rgba[(size_t(y) * im.width + x) * 4]; }

TEST_CASE("render: a constant-opacity slab gives the analytic transmittance") {
    const Dims d{20, 20, 41};
    TestVolume v = constant_volume(d, 100);
    const double a = 0.05;
    RenderOptions o;
    o.width = o.height = 16;
    o.tile = 16;
    o.ert_threshold = 2;  // off: every sample counts
    o.step = 1;
    for (auto method : {render::Method::kObjectOrder, render::Method::kRayOrder}) {
        RenderStats st;
        auto im = render::render(v.view(), ortho_along_z(d, 10), ramp_tf(50, a), [&] {
            RenderOptions x = o;
            x.method = method;
            return x;
        }(), &st);
        REQUIRE(im.ok());
        // Samples at t = 10, 11, ... from the eye: z = 0 .. 39 lie in [0, 40), 40 samples.
        const double alpha = 1 - std::pow(1 - a, 40.0);
        for (uint32_t y = 0; y < 16; ++y)
            for (uint32_t x = 0; x < 16; ++x) {
                const float* p = pixel(*im, x, y);
                CHECK(p[3] == doctest::Approx(alpha).epsilon(1e-4));
                CHECK(p[0] == doctest::Approx(alpha).epsilon(1e-4));        // colour 1, premultiplied
                // TF colours are sRGB-encoded: 0.5 is 0.21404 in linear light.
                CHECK(p[1] == doctest::Approx(0.2140411 * alpha).epsilon(1e-4));
            }
        CHECK(st.samples == 16u * 16u * 40u);
    }
}

// A dark volume with a bright blob centred at (cx, cy, cz).
TestVolume blob_volume(Dims d, double cx, double cy, double cz) {
    TestVolume t = blank(VoxelType::kI16, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double r2 = (x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz);
                t.set<int16_t>(i, int16_t(r2 < 16 ? 1000 : 0));
            }
    return t;
}

// Alpha-weighted centroid of the image, in [0, 1] of width and height (y down).
void centroid(const Image& im, double& cx, double& cy) {
    double sx = 0, sy = 0, sw = 0;
    for (uint32_t y = 0; y < im.height; ++y)
        for (uint32_t x = 0; x < im.width; ++x) {
            const double w = pixel(im, x, y)[3];
            sx += w * (x + 0.5);
            sy += w * (y + 0.5);
            sw += w;
        }
    REQUIRE(sw > 0);
    cx = sx / sw / im.width;
    cy = sy / sw / im.height;
}

TEST_CASE("render: camera conventions: front view shows +x on the right and +z at the top") {
    const Dims d{48, 48, 48};
    const double sp[3] = {1, 1, 1};
    RenderOptions o;
    o.width = 64;
    o.height = 64;
    o.tile = 16;
    double cx, cy;
    // Blob at high x, high z.
    TestVolume v = blob_volume(d, 38, 24, 38);
    auto front = render::camera_view({d, sp}, "front");
    REQUIRE(front.ok());
    auto im = render::render(v.view(), *front, ramp_tf(500, 0.5), o);
    REQUIRE(im.ok());
    centroid(*im, cx, cy);
    CHECK(cx > 0.55);  // patient's left (+x) on the image's right, as seen from the front
    CHECK(cy < 0.45);  // superior (+z) up
    auto back = render::camera_view({d, sp}, "back");
    im = render::render(v.view(), *back, ramp_tf(500, 0.5), o);
    REQUIRE(im.ok());
    centroid(*im, cx, cy);
    CHECK(cx < 0.45);  // from the back, +x is on the left
    CHECK(cy < 0.45);
    auto top = render::camera_view({d, sp}, "top");
    TestVolume w = blob_volume(d, 24, 10, 24);  // anterior (low y)
    im = render::render(w.view(), *top, ramp_tf(500, 0.5), o);
    REQUIRE(im.ok());
    centroid(*im, cx, cy);
    CHECK(cy < 0.45);  // from the top, the face (anterior) is at the image top
    CHECK(!render::camera_view({d, sp}, "sideways").ok());
}

TestVolume phantom_like(Dims d) {
    TestVolume t = make_volume(VoxelType::kI16, d, 11);
    return t;
}

Image must_render(const VolumeView& v, const Camera& c, const TransferFunction& tf, const RenderOptions& o,
                  RenderStats* st = nullptr) {
    auto im = render::render(v, c, tf, o, st);
    REQUIRE_MESSAGE(im.ok(), im.status().message());
    return std::move(im).value();
}

// Width over height of the image's opaque (alpha > 0.5) bounding box.
double opaque_aspect(const Image& im) {
    uint32_t x0 = im.width, x1 = 0, y0 = im.height, y1 = 0;
    for (uint32_t y = 0; y < im.height; ++y)
        for (uint32_t x = 0; x < im.width; ++x)
            if (pixel(im, x, y)[3] > 0.5f) {
                x0 = std::min(x0, x), x1 = std::max(x1, x);
                y0 = std::min(y0, y), y1 = std::max(y1, y);
            }
    REQUIRE(x1 >= x0);
    REQUIRE(y1 >= y0);
    return double(x1 - x0 + 1) / double(y1 - y0 + 1);
}

TEST_CASE("render: spacing gives the aspect: a ball sampled 1:1:2 looks round, not squashed") {
    // A 16 mm ball on a 1 x 1 x 2 mm grid (as CThead's), so 8 voxels of radius along z.
    const Dims d{48, 48, 24};
    TestVolume v = blank(VoxelType::kI16, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double dx = x - 23.5, dy = y - 23.5, dz = 2 * (z - 11.5);
                v.set<int16_t>(i, dx * dx + dy * dy + dz * dz < 16 * 16 ? 1000 : 0);
            }
    RenderOptions o;
    o.width = o.height = 96;
    o.tile = 16;
    VolumeView view = v.view();
    view.spacing[2] = 2;
    auto cam = render::camera_view({d, view.spacing}, "front", 30, true);
    REQUIRE(cam.ok());
    CHECK(opaque_aspect(must_render(view, *cam, ramp_tf(500, 0.9), o)) == doctest::Approx(1).epsilon(0.08));
    // The same voxels taken as 1:1:1 are twice as wide as tall: the check can fail.
    view.spacing[2] = 1;
    cam = render::camera_view({d, view.spacing}, "front", 30, true);
    REQUIRE(cam.ok());
    CHECK(opaque_aspect(must_render(view, *cam, ramp_tf(500, 0.9), o)) == doctest::Approx(2).epsilon(0.1));
}

TEST_CASE("render: tiles 16 and 32, 1 and 2 threads give identical images") {
    const Dims d{50, 37, 45};
    TestVolume v = phantom_like(d);
    const double sp[3] = {1, 1, 1};
    Camera cam = render::camera_orbit({d, sp}, 30, 20);
    TransferFunction tf = ramp_tf(5000, 0.08);
    tf.shade = true;
    RenderOptions o;
    o.width = 70;
    o.height = 90;  // partial tiles on both axes
    o.tile = 16;
    o.threads = 1;
    const Image ref = must_render(v.view(), cam, tf, o);
    for (uint32_t tile : {16u, 32u})
        for (int threads : {1, 2}) {
            o.tile = tile;
            o.threads = threads;
            const Image im = must_render(v.view(), cam, tf, o);
            CHECK(std::memcmp(im.rgba.data(), ref.rgba.data(), ref.rgba.size() * sizeof(float)) == 0);
        }
}

TEST_CASE("render: tile_order is a permutation whose neighbours touch, and runs stay in bounds") {
    for (auto [tx, ty] : std::vector<std::pair<uint32_t, uint32_t>>{{1, 1}, {16, 32}, {3, 5}, {17, 1}, {32, 32}}) {
        const std::vector<uint32_t> order = render::tile_order(tx, ty);
        REQUIRE(order.size() == size_t(tx) * ty);
        std::vector<uint32_t> sorted = order;
        std::sort(sorted.begin(), sorted.end());
        for (uint32_t i = 0; i < sorted.size(); ++i) CHECK(sorted[i] == i);
        if (tx == ty && (tx & (tx - 1)) == 0)  // a full Hilbert square: every step is to a side neighbour
            for (size_t i = 1; i < order.size(); ++i) {
                const int dx = std::abs(int(order[i] % tx) - int(order[i - 1] % tx));
                const int dy = std::abs(int(order[i] / tx) - int(order[i - 1] / tx));
                CHECK(dx + dy == 1);
            }
    }
    CHECK(render::tile_run_length(512, 16, 2) == 32);   // capped at two rows
    CHECK(render::tile_run_length(100, 16, 2) == 12);   // a quarter of a fair share
    CHECK(render::tile_run_length(3, 16, 8) == 1);      // never 0
    CHECK(render::tile_run_length(1000, 0, 0) == 1);    // degenerate arguments
}

// Tiles [from, to) of tile_order(), and nothing else: two such pools split a frame the way
// two MPI ranks do.
class RangePool final : public render::TilePool {
public:
    RangePool(uint64_t from, uint64_t to) : next_(from), to_(to) {}
    bool take(uint64_t tiles, uint64_t, int, uint64_t& first, uint64_t& count) override {
        std::lock_guard<std::mutex> lock(mu_);
        if (next_ >= std::min(to_, tiles)) return false;
        first = next_;
        count = std::min<uint64_t>(3, std::min(to_, tiles) - next_);
        next_ += count;
        return true;
    }

private:
    std::mutex mu_;
    uint64_t next_, to_;
};

TEST_CASE("render: a shared tile pool renders only its tiles, and disjoint pools add up to the frame") {
    const Dims d{40, 33, 30};
    TestVolume v = phantom_like(d);
    const double sp[3] = {1, 1, 1};
    const Camera cam = render::camera_orbit({d, sp}, 20, 10);
    TransferFunction tf = ramp_tf(5000, 0.1);
    tf.shade = true;
    RenderOptions o;
    o.width = 50;
    o.height = 70;
    o.tile = 16;
    o.threads = 2;
    const Image whole = must_render(v.view(), cam, tf, o);
    const uint64_t ntiles = 4 * 5;
    render::VolumeRenderer renderer(v.view());
    RangePool first_half(0, 9), second_half(9, ntiles);
    RenderStats s1, s2;
    auto a = renderer.render(cam, tf, o, &s1, &first_half);
    auto b = renderer.render(cam, tf, o, &s2, &second_half);
    REQUIRE(a.ok());
    REQUIRE(b.ok());
    CHECK(s1.tiles == 9);
    CHECK(s2.tiles == ntiles - 9);
    CHECK(s1.tile_times.size() == 9);
    // Every pixel comes from exactly one of the two, bit for bit the whole frame's.
    const std::vector<uint32_t> order = render::tile_order(4, 5);
    std::vector<int> owner(ntiles);
    for (uint64_t k = 0; k < ntiles; ++k) owner[order[k]] = k < 9 ? 0 : 1;
    uint64_t mismatches = 0, nonzero_elsewhere = 0;
    for (uint32_t y = 0; y < o.height; ++y)
        for (uint32_t x = 0; x < o.width; ++x) {
            const int who = owner[(y / 16) * 4 + x / 16];
            const float* mine = pixel(who == 0 ? *a : *b, x, y);
            const float* other = pixel(who == 0 ? *b : *a, x, y);
            if (std::memcmp(mine, pixel(whole, x, y), 4 * sizeof(float)) != 0) ++mismatches;
            for (int c = 0; c < 4; ++c) nonzero_elsewhere += other[c] != 0;
        }
    CHECK(mismatches == 0);
    CHECK(nonzero_elsewhere == 0);
}

TEST_CASE("render: object-order and ray-order renderers agree") {
    const Dims d{40, 44, 36};
    TestVolume v = phantom_like(d);
    const double sp[3] = {1, 1.5, 0.8};
    TransferFunction tf = ramp_tf(0, 0.1);
    tf.color = {{-20000, 0.2, 0.4, 0.9}, {20000, 1, 0.9, 0.6}};
    tf.opacity = {{-5000, 0}, {15000, 0.3}};
    tf.shade = true;
    for (bool ortho : {false, true}) {
        Camera cam = render::camera_orbit({d, sp}, -40, 25, 35, ortho);
        RenderOptions o;
        o.width = 64;
        o.height = 48;
        o.tile = 16;
        RenderStats so, sr;
        const Image obj = must_render(v.view(), cam, tf, o, &so);
        o.method = render::Method::kRayOrder;
        const Image ray = must_render(v.view(), cam, tf, o, &sr);
        CHECK(render::image_psnr(ray, obj) >= 45);
        CHECK(so.samples <= sr.samples);  // never more samples than the brute-force path
    }
    // From the compressed volume, nearly lossless: close to the raw render.
    EncodeOptions eo;
    eo.keep_percent = 100;
    auto enc = encode(v.view(), eo);
    REQUIRE(enc.ok());
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
    REQUIRE(cv.ok());
    Camera cam = render::camera_orbit({d, sp}, 10, 10);
    RenderOptions o;
    o.width = o.height = 48;
    o.tile = 16;
    auto a = render::render(*cv, cam, tf, o);
    REQUIRE(a.ok());
    const Image b = must_render(v.view(), cam, tf, o);
    CHECK(render::image_psnr(b, *a) >= 40);
}

TEST_CASE("render: an opaque front stops the tile's block list") {
    // A dense slab at low y in front of more material: from the front, rays end in the slab.
    const Dims d{48, 64, 48};
    TestVolume v = blank(VoxelType::kI16, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) v.set<int16_t>(i, int16_t(y < 36 || (y >= 52 && x % 7 == 0) ? 1000 : 0));
    const double sp[3] = {1, 1, 1};
    Camera cam = render::camera_view({d, sp}, "front", 30, true).value();
    cam.ortho_half_height = 10;  // inside the slab's face: every ray hits it
    RenderOptions o;
    o.width = o.height = 32;
    o.tile = 16;
    RenderStats st, all;
    must_render(v.view(), cam, ramp_tf(500, 0.9), o, &st);
    CHECK(st.tiles_stopped_opaque == 4);
    CHECK(st.rays_terminated == 32u * 32u);
    o.ert_threshold = 2;  // no early termination: every listed block is rendered
    must_render(v.view(), cam, ramp_tf(500, 0.9), o, &all);
    CHECK(all.tiles_stopped_opaque == 0);
    CHECK(st.blocks_decoded < all.blocks_decoded);  // the blocks behind the slab are never decoded
    CHECK(st.samples * 2 < all.samples);
}

TEST_CASE("render: a fully transparent transfer function gives an empty image and decodes nothing") {
    const Dims d{40, 40, 40};
    TestVolume v = phantom_like(d);
    EncodeOptions eo;
    auto enc = encode(v.view(), eo);
    REQUIRE(enc.ok());
    auto cv = CompressedVolume::from_bytes(enc->bytes.data(), enc->bytes.size());
    REQUIRE(cv.ok());
    const double sp[3] = {1, 1, 1};
    TransferFunction tf = ramp_tf(1e9, 1);  // opacity only above any value
    RenderOptions o;
    o.width = o.height = 32;
    o.tile = 16;
    RenderStats st;
    auto im = render::render(*cv, render::camera_view({d, sp}, "front").value(), tf, o, &st);
    REQUIRE(im.ok());
    for (float f : im->rgba) CHECK(f == 0);
    CHECK(st.cells_decoded == 0);
    CHECK(st.samples == 0);
    CHECK(st.blocks_skipped_tf > 0);
}

TEST_CASE("render: bad options are errors, not crashes") {
    const Dims d{8, 8, 8};
    TestVolume v = constant_volume(d, 1);
    const double sp[3] = {1, 1, 1};
    Camera c = render::camera_view({d, sp}, "front").value();
    RenderOptions o;
    o.tile = 24;
    CHECK(!render::render(v.view(), c, ramp_tf(0, 1), o).ok());
    o.tile = 16;
    o.width = 0;
    CHECK(!render::render(v.view(), c, ramp_tf(0, 1), o).ok());
    o.width = 8;
    c.up = {0, 1, 0};  // parallel to the front view's direction
    CHECK(!render::render(v.view(), c, ramp_tf(0, 1), o).ok());
}

// The local pool's order, one tile a run, counting what it hands out; from its
// `pause_at`th take on, each take waits until `resume` is set (by another thread) before
// handing its tile out.
class CountingPool final : public render::TilePool {
public:
    explicit CountingPool(uint64_t pause_at = 0, const std::atomic<bool>* resume = nullptr)
        : pause_at_(pause_at), resume_(resume) {}
    bool take(uint64_t tiles, uint64_t, int, uint64_t& first, uint64_t& count) override {
        const uint64_t k = taken.fetch_add(1);
        if (k >= tiles) return false;
        if (pause_at_ && k + 1 >= pause_at_) {
            paused.store(true);
            while (!resume_->load()) std::this_thread::yield();
        }
        first = k;
        count = 1;
        return true;
    }
    std::atomic<uint64_t> taken{0};
    std::atomic<bool> paused{false};

private:
    uint64_t pause_at_;
    const std::atomic<bool>* resume_;
};

TEST_CASE("render: a cancel flag set before the call renders nothing and says kCancelled") {
    const Dims d{40, 40, 40};
    TestVolume v = phantom_like(d);
    const double sp[3] = {1, 1, 1};
    const Camera cam = render::camera_orbit({d, sp}, 20, 10);
    TransferFunction tf = ramp_tf(5000, 0.1);
    std::atomic<bool> cancel{true};
    RenderOptions o;
    o.width = o.height = 64;
    o.tile = 16;
    o.cancel = &cancel;
    render::VolumeRenderer renderer(v.view());
    for (auto method : {render::Method::kObjectOrder, render::Method::kRayOrder}) {
        o.method = method;
        CountingPool pool;
        auto im = renderer.render(cam, tf, o, nullptr, &pool);
        REQUIRE(!im.ok());
        CHECK(im.status().code() == ErrorCode::kCancelled);
        CHECK(pool.taken == 0);  // no tile was even asked for
    }
    // A flag that stays down changes nothing, and the renderer is whole after a cancel.
    cancel = false;
    o.method = render::Method::kObjectOrder;
    auto again = renderer.render(cam, tf, o);
    REQUIRE(again.ok());
    o.cancel = nullptr;
    const Image plain = must_render(v.view(), cam, tf, o);
    CHECK(std::memcmp(again->rgba.data(), plain.rgba.data(), plain.rgba.size() * sizeof(float)) == 0);
}

TEST_CASE("render: a cancel from another thread mid-frame stops the frame") {
    const Dims d{40, 40, 40};
    TestVolume v = phantom_like(d);
    const double sp[3] = {1, 1, 1};
    const Camera cam = render::camera_orbit({d, sp}, 20, 10);
    TransferFunction tf = ramp_tf(5000, 0.1);
    tf.shade = true;
    RenderOptions o;
    o.width = o.height = 128;
    o.tile = 16;  // 64 tiles
    o.threads = 2;
    for (auto method : {render::Method::kObjectOrder, render::Method::kRayOrder}) {
        o.method = method;
        std::atomic<bool> cancel{false};
        o.cancel = &cancel;
        // The pool holds the frame from its 5th tile until the other thread has cancelled
        // it: the frame is surely mid-way, whatever the machine's speed.
        CountingPool pool(5, &cancel);
        std::thread canceller([&] {
            while (!pool.paused.load()) std::this_thread::yield();
            cancel.store(true);
        });
        render::VolumeRenderer renderer(v.view());
        auto im = renderer.render(cam, tf, o, nullptr, &pool);
        canceller.join();
        REQUIRE(!im.ok());
        CHECK(im.status().code() == ErrorCode::kCancelled);
        // Tiles 5 and 6 went to the two threads, each of which then saw the flag before
        // rendering it, and asked for no more.
        CHECK(pool.taken <= 6);
        // The same renderer then renders the whole frame.
        o.cancel = nullptr;
        auto whole = renderer.render(cam, tf, o);
        REQUIRE(whole.ok());
        const Image plain = must_render(v.view(), cam, tf, o);
        CHECK(std::memcmp(whole->rgba.data(), plain.rgba.data(), plain.rgba.size() * sizeof(float)) == 0);
    }
}

}  // namespace
}  // namespace wvol::test

namespace wvol::test {
namespace {

struct OneFloat {
    float v;
};

TEST_CASE("render cache: a line used in the current scope is never handed to another key") {
    // Three lines, FIFO. Keys 0, 1, 2 fill them; key 0 is then the oldest.
    render::detail::FifoCache<OneFloat, int> cache(10, 3);
    for (uint64_t k = 0; k < 3; ++k) cache.line(cache.access(k).line).v = float(k);
    cache.begin_scope();
    // A brick reads key 0 (a hit on the oldest line), then misses key 5: key 0's line
    // must stay with it while the scope lasts, or its pointer would read key 5's data.
    const uint32_t held = cache.access(0).line;
    const auto fresh = cache.access(5);
    CHECK(fresh.claimed);
    CHECK(fresh.line != held);
    CHECK(cache.lookup(0) == int32_t(held));
    CHECK(cache.line(held).v == 0.0f);
    // Out of the scope the FIFO order goes on: the next miss may take key 0's line.
    cache.begin_scope();
    cache.access(6);
    cache.access(7);
    CHECK(cache.lookup(0) == -1);
}

TEST_CASE("render cache: a cache that never opens a scope is first in, first out") {
    // The brick cache: no caller holds its lines, so each miss takes the oldest.
    render::detail::FifoCache<OneFloat, int> cache(10, 3);
    for (uint64_t k = 0; k < 3; ++k) cache.access(k);
    cache.access(3);
    CHECK(cache.lookup(0) == -1);
    CHECK(cache.lookup(2) >= 0);
    cache.access(4);
    CHECK(cache.lookup(1) == -1);
    CHECK(cache.lookup(3) >= 0);
}

}  // namespace
}  // namespace wvol::test
