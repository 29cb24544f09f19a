// Scene-aware encoding (EncodeOptions::scene, formats/wvol.md "Scene"): hidden blocks
// drop their details and nothing else changes; the tools' transfer-function side.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "data_files.h"
#include "test_util.h"
#include "wvol/render.h"
#include "wvol/scene.h"
#include "wvol/volume_io.h"
#include "wvol/wvol.h"

using namespace wvol;
using wvol::test::TestVolume;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

uint32_t hash3(uint32_t x, uint32_t y, uint32_t z) {
    uint32_t h = x * 73856093u ^ y * 19349663u ^ z * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    return h ^ (h >> 15);
}

// A CT-like i16 volume in HU: air (-1000) with noise; a ball of fat (-100), soft tissue
// (40) and bone (700) near one corner; a slab of fat alone at the far x end.
TestVolume ct_phantom(Dims d = {128, 96, 64}) {
    TestVolume t = test::blank(VoxelType::kI16, d);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double r = std::sqrt((x - 40.0) * (x - 40.0) + (y - 40.0) * (y - 40.0) + (z - 32.0) * (z - 32.0));
                int v = -1000;
                if (r < 20) v = -100;
                if (r < 14) v = 40;
                if (r < 6) v = 700;
                if (x >= 96 && y < 32) v = -100;
                v += int(hash3(x, y, z) % 41) - 20;
                t.set(i, int16_t(v));
            }
    return t;
}

template <class T>
T voxel_of(const TestVolume& t, uint64_t i) {
    T v;
    std::memcpy(&v, t.bytes.data() + i * sizeof(T), sizeof(T));
    return v;
}

// The encoder's rule, from the original voxels: the 27-neighbourhood's range (NaN left
// out) meets no interval.
std::vector<uint8_t> hidden_by_rule(const TestVolume& t, const std::vector<ValueInterval>& visible) {
    const Dims d = t.dims;
    const uint32_t nx = (d.x + 15) / 16, ny = (d.y + 15) / 16, nz = (d.z + 15) / 16;
    std::vector<double> lo(uint64_t(nx) * ny * nz, kInf), hi(lo.size(), -kInf);
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                const double v = test::value_at(t, i);
                if (std::isnan(v)) continue;
                const uint64_t b = (uint64_t(z / 16) * ny + y / 16) * nx + x / 16;
                lo[b] = std::min(lo[b], v);
                hi[b] = std::max(hi[b], v);
            }
    std::vector<uint8_t> hidden(lo.size());
    for (uint32_t bz = 0; bz < nz; ++bz)
        for (uint32_t by = 0; by < ny; ++by)
            for (uint32_t bx = 0; bx < nx; ++bx) {
                double mn = kInf, mx = -kInf;
                for (int dz = -1; dz <= 1; ++dz)
                    for (int dy = -1; dy <= 1; ++dy)
                        for (int dx = -1; dx <= 1; ++dx) {
                            const int x = int(bx) + dx, y = int(by) + dy, z = int(bz) + dz;
                            if (x < 0 || y < 0 || z < 0 || x >= int(nx) || y >= int(ny) || z >= int(nz)) continue;
                            const uint64_t n = (uint64_t(z) * ny + uint64_t(y)) * nx + uint64_t(x);
                            mn = std::min(mn, lo[n]);
                            mx = std::max(mx, hi[n]);
                        }
                bool meets = false;
                for (const ValueInterval& v : visible) meets |= mn <= v.hi && v.lo <= mx;
                hidden[(uint64_t(bz) * ny + by) * nx + bx] = !meets;
            }
    return hidden;
}

struct Compared {
    uint64_t hidden = 0, visible_blocks = 0;
};

// Encodes t normally and with the scene at `keep`, and checks the promises of a scene
// encode against the normal one.
Compared check_scene_encode(const TestVolume& t, const std::vector<ValueInterval>& visible, double keep) {
    EncodeOptions normal = test::lossy(keep);
    EncodeOptions scened = normal;
    scened.scene.visible = visible;
    scened.scene.description = "{\"transfer_functions\":[{\"name\":\"test\"}]}";
    auto a = encode(t.view(), normal);
    auto b = encode(t.view(), scened);
    REQUIRE_MESSAGE(a.ok(), a.status().message());
    REQUIRE_MESSAGE(b.ok(), b.status().message());
    // Never larger but for the scene's own header bytes (and smaller once blocks are hidden).
    const uint64_t header_growth = 232 + (12 + 16 * visible.size() + scened.scene.description.size() + 7) / 8 * 8 - 128;
    CHECK(b->bytes.size() <= a->bytes.size() + header_growth);
    if (b->stats.hidden_blocks > 0) CHECK(b->bytes.size() <= a->bytes.size());
    CHECK(b->stats.threshold == a->stats.threshold);
    CHECK(a->stats.hidden_blocks == 0);
    CHECK(a->stats.dropped_details == 0);
    CHECK(b->stats.kept_details + b->stats.dropped_details == a->stats.kept_details);
    REQUIRE(validate(b->bytes.data(), b->bytes.size()).ok());

    auto ca = CompressedVolume::from_bytes(a->bytes.data(), a->bytes.size());
    auto cb = CompressedVolume::from_bytes(b->bytes.data(), b->bytes.size());
    REQUIRE(ca.ok());
    REQUIRE_MESSAGE(cb.ok(), cb.status().message());
    const VolumeInfo& ib = cb->info();
    CHECK(ib.version_minor == 2);
    REQUIRE(ib.scene_visible.size() == visible.size());
    for (size_t k = 0; k < visible.size(); ++k) {
        CHECK(ib.scene_visible[k].lo == visible[k].lo);
        CHECK(ib.scene_visible[k].hi == visible[k].hi);
    }
    CHECK(ib.scene_description == scened.scene.description);
    CHECK(ca->info().scene_visible.empty());
    CHECK(ib.kept_details == b->stats.kept_details);

    const std::vector<uint8_t> rule = hidden_by_rule(t, visible);
    const TestVolume da = test::decode_all(*ca), db = test::decode_all(*cb);
    const Dims d = t.dims, g = ib.block_grid;
    Compared out;
    uint64_t differing_seen = 0, hidden_with_details = 0, headers_differ = 0;
    for (uint32_t bz = 0; bz < g.z; ++bz)
        for (uint32_t by = 0; by < g.y; ++by)
            for (uint32_t bx = 0; bx < g.x; ++bx) {
                const uint64_t blk = (uint64_t(bz) * g.y + by) * g.x + bx;
                bool same = true, cells_flat = true;
                for (uint32_t z = 16 * bz; z < std::min(d.z, 16 * bz + 16); ++z)
                    for (uint32_t y = 16 * by; y < std::min(d.y, 16 * by + 16); ++y)
                        for (uint32_t x = 16 * bx; x < std::min(d.x, 16 * bx + 16); ++x) {
                            const uint64_t i = (uint64_t(z) * d.y + y) * d.x + x;
                            const size_t w = voxel_size(t.type);
                            same &= std::memcmp(&da.bytes[i * w], &db.bytes[i * w], w) == 0;
                            // Averages only: every voxel equals its cell's first voxel.
                            const uint64_t c = (uint64_t(z & ~3u) * d.y + (y & ~3u)) * d.x + (x & ~3u);
                            cells_flat &= std::memcmp(&db.bytes[i * w], &db.bytes[c * w], w) == 0;
                        }
                if (rule[blk]) {
                    ++out.hidden;
                    hidden_with_details += !cells_flat;
                } else {
                    ++out.visible_blocks;
                    differing_seen += !same;
                    headers_differ += ca->block_min(bx, by, bz) != cb->block_min(bx, by, bz) ||
                                      ca->block_max(bx, by, bz) != cb->block_max(bx, by, bz);
                }
            }
    CHECK_MESSAGE(differing_seen == 0, differing_seen, " seen blocks decode differently from the normal encode");
    CHECK_MESSAGE(headers_differ == 0, headers_differ, " seen blocks have other min-max headers");
    CHECK_MESSAGE(hidden_with_details == 0, hidden_with_details, " hidden blocks kept details");
    // (These inputs have no exact blocks, which the rule would count and the encoder not.)
    CHECK(b->stats.exact_blocks == 0);
    CHECK(b->stats.hidden_blocks == out.hidden);
    return out;
}

}  // namespace

TEST_CASE("scene: hidden blocks drop their details, every other block is as in the normal encode") {
    const TestVolume t = ct_phantom();
    const Compared c = check_scene_encode(t, {{-800, kInf}}, 7);
    CHECK(c.hidden > 20);
    CHECK(c.visible_blocks > 20);
    // Two intervals, one unbounded below; the bone range alone hides the fat slab too.
    const Compared two = check_scene_encode(t, {{-kInf, -2000}, {-16, kInf}}, 7);
    CHECK(two.hidden > c.hidden);
}

TEST_CASE("scene: a scene that hides nothing changes nothing but the header") {
    const TestVolume t = ct_phantom({48, 40, 20});
    EncodeOptions normal = test::lossy(7), all = normal;
    all.scene.visible = {{-kInf, kInf}};
    auto a = encode(t.view(), normal), b = encode(t.view(), all);
    REQUIRE(a.ok());
    REQUIRE(b.ok());
    CHECK(b->stats.hidden_blocks == 0);
    CHECK(b->stats.kept_details == a->stats.kept_details);
    // The same index, chunk table and payloads after the longer header.
    const uint32_t ha = 128, hb = 232 + 8 + 16 + 8;  // one interval, empty text
    REQUIRE(b->bytes.size() == a->bytes.size() + (hb - ha));
    uint32_t hsize;
    std::memcpy(&hsize, b->bytes.data() + 12, 4);
    CHECK(hsize == hb);
    auto ca = CompressedVolume::from_bytes(a->bytes.data(), a->bytes.size());
    auto cb = CompressedVolume::from_bytes(b->bytes.data(), b->bytes.size());
    REQUIRE(cb.ok());
    CHECK(test::decode_all(*ca).bytes == test::decode_all(*cb).bytes);
    CHECK(cb->info().scene_description.empty());
}

TEST_CASE("scene: without a scene the encoder writes minor 0 or 1 as before") {
    const TestVolume t = ct_phantom({40, 33, 17});
    auto a = encode(t.view(), test::lossy(7));
    REQUIRE(a.ok());
    auto ca = CompressedVolume::from_bytes(a->bytes.data(), a->bytes.size());
    REQUIRE(ca.ok());
    CHECK(ca->info().version_minor == 0);
    VolumeView placed = t.view();
    placed.origin[0] = 12.5;
    auto p = encode(placed, test::lossy(7));
    REQUIRE(p.ok());
    auto cp = CompressedVolume::from_bytes(p->bytes.data(), p->bytes.size());
    REQUIRE(cp.ok());
    CHECK(cp->info().version_minor == 1);
    CHECK(cp->info().scene_visible.empty());
    // With a scene, minor 2 keeps the placement too.
    EncodeOptions o = test::lossy(7);
    o.scene.visible = {{-800, kInf}};
    o.scene.description = "caf\xC3\xA9";
    auto s = encode(placed, o);
    REQUIRE(s.ok());
    auto cs = CompressedVolume::from_bytes(s->bytes.data(), s->bytes.size());
    REQUIRE(cs.ok());
    CHECK(cs->info().version_minor == 2);
    CHECK(cs->info().origin[0] == 12.5);
    CHECK(cs->info().scene_description == "caf\xC3\xA9");
    // Deterministic: a second encode without a scene gives the same bytes.
    auto n = encode(placed, test::lossy(7));
    REQUIRE(n.ok());
    CHECK(n->bytes == p->bytes);
}

TEST_CASE("scene: invalid scenes and lossless are refused") {
    const TestVolume t = ct_phantom({20, 20, 20});
    auto refused = [&](EncodeOptions o, const char* words) {
        auto e = encode(t.view(), o);
        REQUIRE(!e.ok());
        CHECK(e.status().code() == ErrorCode::kInvalidArgument);
        CHECK_MESSAGE(e.status().message().find(words) != std::string::npos, e.status().message());
    };
    EncodeOptions o = test::lossless();
    o.scene.visible = {{0, 1}};
    refused(o, "a scene drops details, so it needs a lossy encode");
    o = test::lossy(7);
    o.scene.visible = {{2, 1}};
    refused(o, "lo <= hi");
    o.scene.visible = {{std::nan(""), 1}};
    refused(o, "NaN");
    o.scene.visible.assign(1025, ValueInterval{0, 1});
    refused(o, "at most 1024");
    o.scene.visible = {{0, 1}};
    o.scene.description = std::string("a\0b", 3);
    refused(o, "NUL");
    o.scene.description = std::string(65536, 'x');
    refused(o, "exceed");
    o = test::lossy(7);
    o.spend_on_visible = true;
    refused(o, "needs a scene");
}

TEST_CASE("scene: exact blocks stay exact, NaN is left out of ranges") {
    // f32: a block with NaN (exact), next to low values; the scene shows high values only.
    TestVolume t = test::blank(VoxelType::kF32, {64, 16, 16});
    uint64_t i = 0;
    for (uint32_t z = 0; z < 16; ++z)
        for (uint32_t y = 0; y < 16; ++y)
            for (uint32_t x = 0; x < 64; ++x, ++i) t.set(i, float(x * 10 + hash3(x, y, z) % 7));
    t.set(3, std::numeric_limits<float>::quiet_NaN());
    EncodeOptions o = test::lossy(10);
    o.scene.visible = {{500, kInf}};
    auto e = encode(t.view(), o);
    REQUIRE_MESSAGE(e.ok(), e.status().message());
    CHECK(e->stats.exact_blocks == 1);
    CHECK(e->stats.hidden_blocks == 1);  // block 1 (values < 480 around it); block 0 is exact
    auto cv = CompressedVolume::from_bytes(e->bytes.data(), e->bytes.size());
    REQUIRE(cv.ok());
    const TestVolume d = test::decode_all(*cv);
    CHECK(std::isnan(voxel_of<float>(d, 3)));
    for (uint64_t k = 0; k < 16; ++k) CHECK((k == 3 || voxel_of<float>(d, k) == voxel_of<float>(t, k)));
}

TEST_CASE("scene: spending on visible blocks keeps as many details, none hidden") {
    const TestVolume t = ct_phantom();
    EncodeOptions normal = test::lossy(7), spend = normal;
    spend.scene.visible = {{-800, kInf}};
    spend.spend_on_visible = true;
    auto a = encode(t.view(), normal), b = encode(t.view(), spend);
    REQUIRE(a.ok());
    REQUIRE_MESSAGE(b.ok(), b.status().message());
    CHECK(b->stats.kept_details == a->stats.kept_details);
    CHECK(b->stats.hidden_blocks > 20);
    CHECK(b->stats.dropped_details > 0);
    CHECK(b->stats.threshold < a->stats.threshold);
    CHECK(validate(b->bytes.data(), b->bytes.size()).ok());
    // The seen part is closer to the original than in the normal encode.
    auto ca = CompressedVolume::from_bytes(a->bytes.data(), a->bytes.size());
    auto cb = CompressedVolume::from_bytes(b->bytes.data(), b->bytes.size());
    REQUIRE(cb.ok());
    const TestVolume da = test::decode_all(*ca), db = test::decode_all(*cb);
    const std::vector<uint8_t> hidden = hidden_by_rule(t, spend.scene.visible);
    double ea = 0, eb = 0;
    const Dims d = t.dims;
    uint64_t i = 0;
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x, ++i) {
                if (hidden[(uint64_t(z / 16) * 6 + y / 16) * 8 + x / 16]) continue;
                const double o = voxel_of<int16_t>(t, i);
                ea += std::pow(voxel_of<int16_t>(da, i) - o, 2);
                eb += std::pow(voxel_of<int16_t>(db, i) - o, 2);
            }
    CHECK(eb < ea);
}

TEST_CASE("scene: visible_intervals of the CT presets follow their opacity points") {
    for (const char* name : {"skin", "bone", "muscle"}) {
        CAPTURE(name);
        auto tf = render::transfer_function_preset(name);
        REQUIRE(tf.ok());
        const auto& p = tf->opacity;
        const std::vector<ValueInterval> v = render::visible_intervals(*tf);
        // Each preset is 0 up to some point and above 0 from there to its end: one interval,
        // from the last zero point before the first positive one, to +inf.
        size_t first = 0;
        while (first < p.size() && !(p[first].a > 0)) ++first;
        REQUIRE(first > 0);
        REQUIRE(first < p.size());
        REQUIRE(v.size() == 1);
        CHECK(v[0].lo == p[first - 1].x);
        CHECK(v[0].hi == kInf);
        for (size_t k = first; k < p.size(); ++k) CHECK(p[k].a > 0);
    }
    auto skin = render::transfer_function_preset("skin");
    CHECK(render::visible_intervals(*skin)[0].lo == -800);
    // A hand-made function: visible below -500 (constant beyond the first point), a bump
    // from 0 to 100 (0 at both ends: conservative, closed), and nothing beyond 200.
    render::TransferFunction tf;
    tf.opacity = {{-500, 0.3}, {-400, 0}, {0, 0}, {50, 0.5}, {100, 0}, {150, 0}, {150, 0.2}, {200, 0}};
    const std::vector<ValueInterval> v = render::visible_intervals(tf);
    REQUIRE(v.size() == 3);
    CHECK(v[0].lo == -kInf);
    CHECK(v[0].hi == -400);
    CHECK(v[1].lo == 0);
    CHECK(v[1].hi == 100);
    CHECK(v[2].lo == 150);
    CHECK(v[2].hi == 200);
}

TEST_CASE("scene: make_scene joins the intervals and names the functions") {
    auto skin = render::resolve_transfer_function("skin");
    auto bone = render::resolve_transfer_function("bone");
    REQUIRE(skin.ok());
    REQUIRE(bone.ok());
    const Scene s = render::make_scene({*skin, *bone});
    REQUIRE(s.visible.size() == 1);
    CHECK(s.visible[0].lo == -800);
    CHECK(s.visible[0].hi == kInf);
    CHECK(render::scene_names(s.description) == std::vector<std::string>{"skin", "bone"});
    CHECK(s.description.find("\"opacity\":[[") != std::string::npos);
    CHECK(render::scene_names("not json").empty());
    auto none = render::resolve_transfer_function("no-such-preset-or-file");
    CHECK(!none.ok());
    CHECK(none.status().message().find("neither a preset") != std::string::npos);
}

TEST_CASE("scene: scene_warning fires for a function that shows dropped blocks, not for the scene's own") {
    const TestVolume t = ct_phantom();
    auto bone = render::resolve_transfer_function("bone");
    auto muscle = render::resolve_transfer_function("muscle");
    auto skin = render::resolve_transfer_function("skin");
    REQUIRE(bone.ok());
    REQUIRE(muscle.ok());
    EncodeOptions o = test::lossy(7);
    o.scene = render::make_scene({*bone});
    auto e = encode(t.view(), o);
    REQUIRE(e.ok());
    CHECK(e->stats.hidden_blocks > 0);
    auto cv = CompressedVolume::from_bytes(e->bytes.data(), e->bytes.size());
    REQUIRE(cv.ok());
    CHECK(!render::scene_warning(*cv, *bone));
    // Muscle shows fat (-100 HU), which the bone scene hid in the slab.
    const auto w = render::scene_warning(*cv, *muscle);
    REQUIRE(w);
    CHECK_MESSAGE(w->find("transfer function 'muscle' shows values (") == 0, *w);
    CHECK_MESSAGE(w->find("this file was encoded for the scene bone; re-encode without --scene") != std::string::npos, *w);
    CHECK(w->find('\n') == std::string::npos);
    CHECK(render::scene_warning(*cv, *skin));
    // A file without a scene never warns.
    auto plain = encode(t.view(), test::lossy(7));
    auto pv = CompressedVolume::from_bytes(plain->bytes.data(), plain->bytes.size());
    REQUIRE(pv.ok());
    CHECK(!render::scene_warning(*pv, *muscle));
    CHECK(render::hidden_blocks(*pv).empty());
}

TEST_CASE("scene: rendered with its transfer functions, the scene file is no larger and at least as close") {
    // The image of each file against the render of the original volume, for the scene's own
    // functions; the check can fail (a scene of bone alone, rendered with skin, loses).
    const TestVolume t = ct_phantom({128, 128, 96});
    auto skin = render::resolve_transfer_function("skin");
    auto bone = render::resolve_transfer_function("bone");
    REQUIRE(skin.ok());
    REQUIRE(bone.ok());
    auto plain = encode(t.view(), test::lossy(7));
    REQUIRE(plain.ok());
    EncodeOptions o = test::lossy(7);
    o.scene = render::make_scene({*skin, *bone});
    auto aware = encode(t.view(), o);
    REQUIRE(aware.ok());
    REQUIRE(aware->stats.hidden_blocks > 0);
    CHECK(aware->bytes.size() <= plain->bytes.size());
    auto cp = CompressedVolume::from_bytes(plain->bytes.data(), plain->bytes.size());
    auto ca = CompressedVolume::from_bytes(aware->bytes.data(), aware->bytes.size());
    REQUIRE(cp.ok());
    REQUIRE(ca.ok());
    const double sp[3] = {1, 1, 1};
    render::RenderOptions ro;
    ro.width = ro.height = 96;
    ro.tile = 16;
    const render::Camera cam = render::camera_orbit({t.dims, sp}, 20, 15);
    for (const render::TransferFunction* tf : {&*skin, &*bone}) {
        auto ref = render::render(t.view(), cam, *tf, ro);
        auto ip = render::render(*cp, cam, *tf, ro);
        auto ia = render::render(*ca, cam, *tf, ro);
        REQUIRE(ref.ok());
        REQUIRE(ip.ok());
        REQUIRE(ia.ok());
        const double pp = render::image_psnr(*ref, *ip), pa = render::image_psnr(*ref, *ia);
        INFO(tf->name, ": normal ", pp, " dB, scene-aware ", pa, " dB");
        CHECK(pa >= pp);
        CHECK(!render::scene_warning(*ca, *tf));
    }
    // Bone alone hides the fat and soft tissue that skin shows: its image is worse, and warned.
    o.scene = render::make_scene({*bone});
    auto bone_only = encode(t.view(), o);
    REQUIRE(bone_only.ok());
    auto cb = CompressedVolume::from_bytes(bone_only->bytes.data(), bone_only->bytes.size());
    REQUIRE(cb.ok());
    auto ref = render::render(t.view(), cam, *skin, ro);
    auto ip = render::render(*cp, cam, *skin, ro);
    auto ib = render::render(*cb, cam, *skin, ro);
    REQUIRE(ref.ok());
    REQUIRE(ip.ok());
    REQUIRE(ib.ok());
    CHECK(render::image_psnr(*ref, *ib) < render::image_psnr(*ref, *ip));
    CHECK(render::scene_warning(*cb, *skin));
}

TEST_SUITE("data") {
    // headsq is not in HU (0 .. 3926): values of 3000 and above show dense bone only.
    TEST_CASE("scene: headsq at keep 7 with a scene of values >= 3000") {
        auto path = test::data_file("headsq.nrrd");
        if (!path) return;
        auto v = io::read_volume(*path, std::nullopt);
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        TestVolume t{v->type, v->dims, v->data};
        const Compared c = check_scene_encode(t, {{3000, kInf}}, 7);
        MESSAGE("headsq: ", c.hidden, " hidden blocks, ", c.visible_blocks, " seen");
        CHECK(c.hidden > 0);
        CHECK(c.visible_blocks > 0);
    }
}
