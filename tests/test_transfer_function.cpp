// Tests for the renderer's transfer functions: the CT presets against VTK's curve, the
// ParaView JSON and Slicer presets.xml readers (and the inputs they must refuse), and the
// lookup table's visibility queries and opacity correction.
#include <doctest/doctest.h>

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "tf_table.h"
#include "wvol/render.h"

namespace fs = std::filesystem;
using wvol::ErrorCode;
using wvol::render::TransferFunction;
using wvol::render::detail::TfTable;
using wvol::render::detail::tf_color;
using wvol::render::detail::tf_max_opacity;
using wvol::render::detail::tf_opacity;

namespace {

using wvol::test::TempDir;


// VTK's vtkPiecewiseFunction::GetTable between two nodes, written out again from VTK's
// source for the test (independent of the library's copy).
double vtk_reference(double x, double x1, double y1, double x2, double y2, double mid, double sharp) {
    mid = std::min(std::max(mid, 0.00001), 0.99999);
    double s = (x - x1) / (x2 - x1);
    s = s < mid ? 0.5 * s / mid : 0.5 + 0.5 * (s - mid) / (1.0 - mid);
    if (sharp > 0.99) return s < 0.5 ? y1 : y2;
    if (sharp < 0.01) return (1 - s) * y1 + s * y2;
    if (s < 0.5) {
        s = 0.5 * std::pow(s * 2, 1.0 + 10 * sharp);
    } else if (s > 0.5) {
        s = 1.0 - 0.5 * std::pow((1.0 - s) * 2, 1 + 10 * sharp);
    }
    const double ss = s * s, sss = ss * s;
    const double h1 = 2 * sss - 3 * ss + 1, h2 = -2 * sss + 3 * ss, h3 = sss - 2 * ss + s, h4 = sss - ss;
    const double t = (1.0 - sharp) * (y2 - y1);
    const double v = h1 * y1 + h2 * y2 + h3 * t + h4 * t;
    return std::min(std::max(v, std::min(y1, y2)), std::max(y1, y2));
}

struct VtkNode {
    double x, y, mid, sharp;
};

double vtk_function(const std::vector<VtkNode>& n, double x) {
    if (x <= n.front().x) return n.front().y;
    for (size_t i = 1; i < n.size(); ++i) {
        if (x <= n[i].x) return vtk_reference(x, n[i - 1].x, n[i - 1].y, n[i].x, n[i].y, n[i - 1].mid, n[i - 1].sharp);
    }
    return n.back().y;
}

// FixedPointVolumeRayCastMapperCT.cxx, opacity and the three colour channels.
const std::vector<VtkNode> kSkinA = {{-3024, 0, .5, 0}, {-1000, 0, .5, 0}, {-500, 1, .33, .45}, {3071, 1, .5, 0}};
const std::vector<VtkNode> kBoneA = {{-3024, 0, .5, 0}, {-16, 0, .49, .61}, {641, .72, .5, 0}, {3071, .71, .5, 0}};
const std::vector<VtkNode> kMuscleA = {
    {-3024, 0, .5, 0}, {-155, 0, .5, .92}, {217, .68, .33, .45}, {420, .83, .5, 0}, {3071, .80, .5, 0}};
const std::vector<std::vector<VtkNode>> kSkinRgb = {
    {{-3024, 0, .5, 0}, {-1000, .62, .5, 0}, {-500, .88, .33, .45}, {3071, .83, .5, 0}},
    {{-3024, 0, .5, 0}, {-1000, .36, .5, 0}, {-500, .60, .33, .45}, {3071, .66, .5, 0}},
    {{-3024, 0, .5, 0}, {-1000, .18, .5, 0}, {-500, .29, .33, .45}, {3071, 1, .5, 0}}};
const std::vector<std::vector<VtkNode>> kBoneRgb = {
    {{-3024, 0, .5, 0}, {-16, .73, .49, .61}, {641, .90, .5, 0}, {3071, 1, .5, 0}},
    {{-3024, 0, .5, 0}, {-16, .25, .49, .61}, {641, .82, .5, 0}, {3071, 1, .5, 0}},
    {{-3024, 0, .5, 0}, {-16, .30, .49, .61}, {641, .56, .5, 0}, {3071, 1, .5, 0}}};
const std::vector<std::vector<VtkNode>> kMuscleRgb = {
    {{-3024, 0, .5, 0}, {-155, .55, .5, .92}, {217, .88, .33, .45}, {420, 1, .5, 0}, {3071, .83, .5, 0}},
    {{-3024, 0, .5, 0}, {-155, .25, .5, .92}, {217, .60, .33, .45}, {420, .94, .5, 0}, {3071, .66, .5, 0}},
    {{-3024, 0, .5, 0}, {-155, .15, .5, .92}, {217, .29, .33, .45}, {420, .95, .5, 0}, {3071, 1, .5, 0}}};

TransferFunction preset(const char* name) {
    auto tf = wvol::render::transfer_function_preset(name);
    REQUIRE(tf.ok());
    return *tf;
}

std::array<double, 3> color_at(const TransferFunction& tf, double x) {
    std::array<double, 3> c{};
    tf_color(tf, x, c.data());
    return c;
}

// The largest |TF - VTK| over a dense grid of [-3100, 3100] HU (opacity and colour).
double max_error(const TransferFunction& tf, const std::vector<VtkNode>& a,
                 const std::vector<std::vector<VtkNode>>& rgb, double opacity_floor = -1e9) {
    double worst = 0;
    for (int i = 0; i <= 620000; ++i) {
        const double x = -3100 + i * 0.01;
        const double want = x < opacity_floor ? 0.0 : vtk_function(a, x);
        worst = std::max(worst, std::abs(tf_opacity(tf, x) - want));
        const auto c = color_at(tf, x);
        for (int j = 0; j < 3; ++j) worst = std::max(worst, std::abs(c[size_t(j)] - vtk_function(rgb[size_t(j)], x)));
    }
    return worst;
}

bool sorted(const TransferFunction& tf) {
    for (size_t i = 1; i < tf.color.size(); ++i) {
        if (tf.color[i].x < tf.color[i - 1].x) return false;
    }
    for (size_t i = 1; i < tf.opacity.size(); ++i) {
        if (tf.opacity[i].x < tf.opacity[i - 1].x) return false;
    }
    return true;
}

}  // namespace

TEST_SUITE("transfer function") {

TEST_CASE("preset names, and an unknown name lists them") {
    CHECK(wvol::render::transfer_function_preset_names() == std::vector<std::string>{"skin", "bone", "muscle"});
    for (const auto& n : wvol::render::transfer_function_preset_names()) {
        auto tf = wvol::render::transfer_function_preset(n);
        REQUIRE(tf.ok());
        CHECK(tf->name == n);
        CHECK(sorted(*tf));
        CHECK(wvol::render::detail::validate_transfer_function(*tf).ok());
        CHECK(tf->shade);
        CHECK(tf->ambient == 0.1);
        CHECK(tf->diffuse == 0.9);
        CHECK(tf->specular == 0.2);
        CHECK(tf->specular_power == 10);
        CHECK(tf->opacity_unit_distance == 0.8919);
    }
    auto bad = wvol::render::transfer_function_preset("Skin");
    REQUIRE(!bad.ok());
    CHECK(bad.status().code() == ErrorCode::kInvalidArgument);
    CHECK(bad.status().message().find("'Skin'") != std::string::npos);
    CHECK(bad.status().message().find("skin, bone, muscle") != std::string::npos);
}

TEST_CASE("presets follow VTK's midpoint/sharpness curve") {
    const TransferFunction skin = preset("skin"), bone = preset("bone"), muscle = preset("muscle");

    // Nodes.
    CHECK(tf_opacity(bone, -3024) == 0);
    CHECK(tf_opacity(bone, -16) == 0);
    CHECK(tf_opacity(bone, 641) == doctest::Approx(0.72).epsilon(1e-12));
    CHECK(tf_opacity(bone, 3071) == doctest::Approx(0.71).epsilon(1e-12));
    CHECK(tf_opacity(bone, 5000) == doctest::Approx(0.71).epsilon(1e-12));  // constant beyond the ends
    CHECK(tf_opacity(muscle, -155) == 0);
    CHECK(tf_opacity(muscle, 217) == doctest::Approx(0.68).epsilon(1e-12));
    CHECK(tf_opacity(muscle, 420) == doctest::Approx(0.83).epsilon(1e-12));
    CHECK(tf_opacity(skin, -500) == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(color_at(bone, 641)[1] == doctest::Approx(0.82).epsilon(1e-12));
    CHECK(color_at(muscle, 420)[2] == doctest::Approx(0.95).epsilon(1e-12));

    // At a segment's midpoint, x1 + midpoint * (x2 - x1), VTK's curve passes through the
    // mean of the two node values, whatever the sharpness.
    CHECK(tf_opacity(bone, -16 + 0.49 * 657) == doctest::Approx(0.36).epsilon(1e-9));
    CHECK(tf_opacity(muscle, -155 + 0.5 * 372) == doctest::Approx(0.34).epsilon(1e-9));
    CHECK(tf_opacity(muscle, 217 + 0.33 * 203) == doctest::Approx(0.755).epsilon(1e-9));
    const auto c = color_at(skin, -500 + 0.33 * 3571);
    CHECK(c[0] == doctest::Approx(0.855).epsilon(1e-9));
    CHECK(c[1] == doctest::Approx(0.63).epsilon(1e-9));
    CHECK(c[2] == doctest::Approx(0.645).epsilon(1e-9));

    // Off the midpoint (values of VTK's formula, evaluated by hand: e.g. bone at 400 HU:
    // u = 416/657, s = 0.5 + 0.5 (u - 0.49) / 0.51 = 0.6403, sharpened to
    // 1 - 0.5 (2 (1 - s))^7.1 = 0.9000, Hermite with t = 0.39 * 0.72 -> 0.7035).
    CHECK(std::abs(tf_opacity(bone, 400) - 0.70351244) < 1e-3);
    CHECK(std::abs(tf_opacity(bone, 250) - 0.05625236) < 1e-3);
    CHECK(std::abs(tf_opacity(muscle, 100) - 0.67972299) < 1e-3);
    CHECK(std::abs(tf_opacity(muscle, 350) - 0.82889770) < 1e-3);
    CHECK(tf_opacity(skin, -700) == doctest::Approx(0.6).epsilon(1e-9));  // linear: sharpness 0 at -1000
    CHECK(std::abs(color_at(skin, 1000)[2] - 0.87013028) < 1e-3);

    // Everywhere, against VTK's formula.
    CHECK(max_error(bone, kBoneA, kBoneRgb) < 2e-4);
    CHECK(max_error(muscle, kMuscleA, kMuscleRgb) < 2e-4);
    CHECK(max_error(skin, kSkinA, kSkinRgb, -800) < 2e-4);
}

TEST_CASE("skin has no opacity below -800 HU") {
    const TransferFunction skin = preset("skin");
    CHECK(tf_opacity(skin, -3024) == 0);
    CHECK(tf_opacity(skin, -1000) == 0);
    CHECK(tf_opacity(skin, -900) == 0);  // VTK: 0.2
    CHECK(tf_opacity(skin, -800.001) == 0);
    // From -800 up it is VTK's function (0.4 there, a jump from 0).
    CHECK(tf_opacity(skin, -800) == doctest::Approx(0.4).epsilon(1e-9));
    CHECK(tf_opacity(skin, -600) == doctest::Approx(0.8).epsilon(1e-9));
    CHECK(tf_max_opacity(skin, -3024, -800.5) == 0);
    CHECK(tf_max_opacity(skin, -3024, -800) == doctest::Approx(0.4).epsilon(1e-9));
}

TEST_CASE("table lookups and the visibility query around the opacity onset") {
    const TransferFunction bone = preset("bone"), skin = preset("skin");
    // 4096 entries over [-1024, 3071]: one per HU.
    auto tb = TfTable::build(bone, -1024, 3071);
    REQUIRE(tb.ok());
    const TfTable& t = *tb;
    CHECK(t.size() == 4096);
    CHECK(t.entry_spacing() == 1.0);
    CHECK(t.index(-1024) == 0);
    CHECK(t.index(-1024.4f) == 0);
    CHECK(t.index(-1023.4f) == 1);
    CHECK(t.index(3071) == 4095);
    CHECK(t.index(1e30f) == 4095);
    CHECK(t.index(-1e30f) == 0);
    CHECK(t.index(std::numeric_limits<float>::quiet_NaN()) == 0);
    CHECK(t.index(std::numeric_limits<float>::infinity()) == 4095);
    CHECK(t.at(641).a == doctest::Approx(0.72).epsilon(1e-6));
    // Colours are sRGB-encoded in the TF and linear in the table: 0.82 is 0.63828.
    CHECK(t.at(641).g == doctest::Approx(std::pow((0.82 + 0.055) / 1.055, 2.4)).epsilon(1e-6));
    CHECK(wvol::render::detail::srgb_to_linear(0.0) == 0.0);
    CHECK(wvol::render::detail::srgb_to_linear(1.0) == doctest::Approx(1.0).epsilon(1e-12));
    CHECK(wvol::render::detail::srgb_to_linear(0.04) == doctest::Approx(0.04 / 12.92).epsilon(1e-12));
    CHECK(t.at_linear(640.5f).a == doctest::Approx(0.5f * (t.at(640).a + t.at(641).a)).epsilon(1e-6));
    CHECK(t.at_linear(1e30f).a == doctest::Approx(0.71).epsilon(1e-6));

    // Bone: opacity is 0 up to -16 HU and positive right after.
    CHECK(!t.visible(-1024, -20));
    CHECK(!t.visible(-500, -19));
    CHECK(t.visible(-500, -15.9));
    CHECK(t.visible(-15.9, -15.8));
    CHECK(t.visible(100, 200));
    CHECK(t.visible(-20, -10));
    CHECK(t.visible(-10, -20));  // either order
    CHECK(t.visible(std::numeric_limits<double>::quiet_NaN(), 0));
    CHECK(t.max_opacity(-1024, -20) == 0);
    CHECK(t.max_opacity(-1024, 3071) >= 0.72f);
    CHECK(t.max_opacity(700, 3071) >= float(tf_max_opacity(bone, 700, 3071)));
    CHECK(t.max_opacity(700, 3071) < 0.7199f);

    // Skin: the jump at -800 HU.
    auto ts = TfTable::build(skin, -1024, 3071);
    REQUIRE(ts.ok());
    CHECK(!ts->visible(-1024, -803));
    CHECK(ts->visible(-1024, -800));
    CHECK(ts->visible(-799, -798));
    CHECK(ts->at(-900).a == 0);
    CHECK(ts->at(-790).a == doctest::Approx(0.42).epsilon(1e-6));
}

TEST_CASE("visible() and max_opacity() never miss opacity of the continuous TF") {
    // A spike narrower than an entry, between two samples: the samples see 0.
    TransferFunction tf;
    tf.color = {{0, 1, 1, 1}};
    tf.opacity = {{0, 0}, {10.3, 0}, {10.4, 0.5}, {10.5, 0}};
    auto t = TfTable::build(tf, 0, 100, 11);  // samples at 0, 10, 20, ...
    REQUIRE(t.ok());
    CHECK(t->at(10).a == 0);
    CHECK(t->visible(10.4, 10.4));
    CHECK(t->max_opacity(10.35, 10.45) >= 0.5f);
    CHECK(!t->visible(30, 100));
    CHECK(!t->visible(-50, -10));  // below the table's range: entry 0, opacity 0

    // Random TFs and ranges: visible() and max_opacity() bound the exact TF and every
    // lookup of a value in the range.
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    for (int trial = 0; trial < 200; ++trial) {
        TransferFunction r;
        r.color = {{0, 0.5, 0.5, 0.5}};
        double x = -100 + 50 * u(rng);
        for (int k = 0; k < 8; ++k) {
            x += 30 * u(rng) * u(rng);
            r.opacity.push_back({x, u(rng) < 0.6 ? 0.0 : u(rng)});
        }
        const double lo = -120 + 40 * u(rng), hi = lo + 50 + 200 * u(rng);
        const uint32_t n = 2 + uint32_t(300 * u(rng));
        auto tr = TfTable::build(r, lo, hi, n);
        REQUIRE(tr.ok());
        for (int q = 0; q < 200; ++q) {
            double a = lo - 10 + (hi - lo + 20) * u(rng);
            double b = a + (u(rng) < 0.5 ? 0.0 : 20 * u(rng) * u(rng));
            // The table covers the data's range [lo, hi]; lookups clamp to it, so a range
            // beyond it is bounded by the TF over its clamped part.
            const double exact = tf_max_opacity(r, std::clamp(a, lo, hi), std::clamp(b, lo, hi));
            if (exact > 0) REQUIRE(tr->visible(a, b));
            REQUIRE(double(tr->max_opacity(a, b)) >= double(float(exact)) * (1 - 1e-6));
            for (int s = 0; s <= 16; ++s) {
                const float v = float(a + (b - a) * s / 16.0);
                if (v < a || v > b) continue;
                const float looked_up = tr->at(v).a;
                if (looked_up > 0) REQUIRE(tr->visible(a, b));
                REQUIRE(tr->max_opacity(a, b) >= looked_up);
                // The renderer's lookup blends the entry below v too: the widened range
                // must hold it, or a block whose samples show is skipped.
                const float blended = tr->at_linear(v).a;
                if (blended > 0) REQUIRE(tr->visible(a, b));
                REQUIRE(tr->max_opacity(a, b) >= blended);
            }
        }
    }
}

TEST_CASE("opacity correction for the step length") {
    const TransferFunction bone = preset("bone");
    auto base = TfTable::build(bone, -1024, 3071);
    REQUIRE(base.ok());
    const double unit = bone.opacity_unit_distance;
    auto same = base->for_step(unit);
    auto twice = base->for_step(2 * unit);
    auto half = base->for_step(0.5 * unit);
    REQUIRE(same.ok());
    REQUIRE(twice.ok());
    REQUIRE(half.ok());
    CHECK(twice->step_mm() == 2 * unit);
    for (float v : {-1024.f, -16.f, 0.f, 300.f, 641.f, 2000.f, 3071.f}) {
        const float a = base->at(v).a;
        CHECK(same->at(v).a == doctest::Approx(a).epsilon(1e-6));
        CHECK(twice->at(v).a == doctest::Approx(1 - (1 - a) * (1 - a)).epsilon(1e-6));
        CHECK(half->at(v).a == doctest::Approx(1 - std::sqrt(1 - a)).epsilon(1e-6));
        CHECK(twice->at(v).r == base->at(v).r);
    }
    CHECK(twice->max_opacity(641, 641) >= float(1 - (1 - 0.72) * (1 - 0.72)) * (1 - 1e-6f));
    CHECK(twice->visible(0, 100) == base->visible(0, 100));
    CHECK(!twice->visible(-1024, -20));
    CHECK(!base->for_step(0).ok());
    CHECK(!base->for_step(-1).ok());
    CHECK(!base->for_step(std::numeric_limits<double>::quiet_NaN()).ok());
    CHECK(!twice->for_step(1).ok());  // already corrected
    // Opacity 1 stays 1 at any step.
    auto skin = TfTable::build(preset("skin"), -1024, 3071);
    REQUIRE(skin.ok());
    CHECK(skin->for_step(0.1)->at(0).a == 1.0f);
}

TEST_CASE("table build refuses bad ranges and transfer functions") {
    const TransferFunction bone = preset("bone");
    CHECK(TfTable::build(bone, 10, 0).status().code() == ErrorCode::kInvalidArgument);
    CHECK(!TfTable::build(bone, std::numeric_limits<double>::quiet_NaN(), 0).ok());
    CHECK(!TfTable::build(bone, 0, std::numeric_limits<double>::infinity()).ok());
    CHECK(!TfTable::build(bone, 0, 1, 0).ok());
    auto one = TfTable::build(bone, 641, 641);  // a constant volume
    REQUIRE(one.ok());
    CHECK(one->size() == 1);
    CHECK(one->at(641).a == doctest::Approx(0.72).epsilon(1e-6));
    CHECK(one->visible(641, 641));
    TransferFunction empty;
    CHECK(!TfTable::build(empty, 0, 1).ok());
    TransferFunction unsorted = bone;
    std::swap(unsorted.opacity[1], unsorted.opacity[2]);
    auto st = wvol::render::detail::validate_transfer_function(unsorted);
    CHECK(st.code() == ErrorCode::kInvalidArgument);
    CHECK(st.message().find("opacity point 3") != std::string::npos);
}

TEST_CASE("ParaView JSON presets") {
    TempDir dir;
    const std::string path = dir.write("presets.json", R"([
      {
        "ColorSpace" : "RGB",
        "Name" : "Ramp",
        "RGBPoints" : [ -1000, 0, 0, 0,   0, 1, 0.5, 0.25,   1000, 1, 1, 1 ]
      },
      {
        "Name" : "CT-Bone-PV",
        "RGBPoints" : [ -16, 0.73, 0.25, 0.30,  641, 0.90, 0.82, 0.56 ],
        "Points" : [ -3024, 0, 0.5, 0,   -16, 0, 0.49, 0.61,   641, 0.72, 0.5, 0,   3071, 0.71, 0.5, 0 ]
      },
      {
        "Name" : "Steps",
        "RGBPoints" : [ 0, 0, 0, 0,  10, 1, 1, 1 ],
        "Points" : [ 0, 0, 0.25, 1,   10, 1, 0.5, 0,   20, 1, 0.5, 0,   20, 0, 0.5, 0 ]
      }
    ])");

    auto first = wvol::render::load_transfer_function(path);
    REQUIRE(first.ok());
    CHECK(first->name == "Ramp");
    REQUIRE(first->color.size() == 3);
    CHECK(first->color[1].x == 0);
    CHECK(first->color[1].g == 0.5);
    CHECK(first->color[1].b == 0.25);
    // No opacity Points: ParaView's default ramp over the colour range.
    CHECK(tf_opacity(*first, -1000) == 0);
    CHECK(tf_opacity(*first, 0) == doctest::Approx(0.5));
    CHECK(tf_opacity(*first, 1000) == 1);
    CHECK(first->opacity_unit_distance == 1);

    auto bone = wvol::render::load_transfer_function(path, "CT-Bone-PV");
    REQUIRE(bone.ok());
    CHECK(bone->name == "CT-Bone-PV");
    CHECK(bone->color.size() == 2);
    CHECK(bone->color[0].x == -16);
    CHECK(bone->color[1].r == 0.90);
    // The opacity is VTK's curve, as for the built-in bone preset.
    CHECK(tf_opacity(*bone, -16 + 0.49 * 657) == doctest::Approx(0.36).epsilon(1e-9));
    CHECK(std::abs(tf_opacity(*bone, 400) - 0.70351244) < 1e-3);
    double worst = 0;
    for (double x = -3100; x <= 3100; x += 0.05) worst = std::max(worst, std::abs(tf_opacity(*bone, x) - vtk_function(kBoneA, x)));
    CHECK(worst < 2e-4);

    // Sharpness 1 is a step at the midpoint (two points at one x); repeated x is a jump.
    auto steps = wvol::render::load_transfer_function(path, "Steps");
    REQUIRE(steps.ok());
    CHECK(tf_opacity(*steps, 2.49) == 0);
    CHECK(tf_opacity(*steps, 2.5) == 1);
    CHECK(tf_opacity(*steps, 19.99) == 1);
    CHECK(tf_opacity(*steps, 20) == 0);

    // A single object, not an array.
    const std::string single = dir.write("single.json", R"({"Name": "One", "RGBPoints": [0, 1, 0, 0],
        "Points": [0, 0.25, 0.5, 0]})");
    auto one = wvol::render::load_transfer_function(single);
    REQUIRE(one.ok());
    CHECK(one->name == "One");
    CHECK(tf_opacity(*one, -5) == 0.25);
    CHECK(color_at(*one, 7)[0] == 1);

    auto missing = wvol::render::load_transfer_function(path, "Cool to Warm");
    REQUIRE(!missing.ok());
    CHECK(missing.status().code() == ErrorCode::kInvalidArgument);
    CHECK(missing.status().message().find("'Cool to Warm'") != std::string::npos);
    CHECK(missing.status().message().find("Ramp, CT-Bone-PV, Steps") != std::string::npos);
}

TEST_CASE("3D Slicer presets.xml") {
    TempDir dir;
    // Two of Slicer's own presets (Modules/Loadable/VolumeRendering/Resources/presets.xml).
    const std::string path = dir.write("presets.xml", R"(<?xml version="1.0" encoding="utf-8"?>
<MRML>
  <VolumeProperty selected="false" hideFromEditors="false" name="CT-Bone" gradientOpacity="4 0 1 255 1"
    userTags="" specularPower="10" scalarOpacity="8 -3024 0 -16.4458 0 641.385 0.715686 3071 0.705882"
    id="vtkMRMLVolumePropertyNode3" specular="0.2" shade="1" ambient="0.1"
    colorTransfer="16 -3024 0 0 0 -16.4458 0.729412 0.254902 0.301961 641.385 0.905882 0.815686 0.552941 3071 1 1 1"
    selectable="true" diffuse="0.9" interpolation="1"/>
  <VolumeProperty selected="false" hideFromEditors="false" name="CT-Soft-Tissue" gradientOpacity="4 0 1 255 1"
    userTags="" specularPower="1" scalarOpacity="10 -2048 0 -167.01 0 -160 1 240 1 3661 1"
    id="vtkMRMLVolumePropertyNode20" specular="0" shade="0" ambient="0.2"
    colorTransfer="20 -2048 0 0 0 -167.01 0 0 0 -160 0.0556356 0.0556356 0.0556356 240 1 1 1 3661 1 1 1"
    selectable="true" diffuse="1" interpolation="1"/>
</MRML>
)");
    auto bone = wvol::render::load_transfer_function(path);
    REQUIRE(bone.ok());
    CHECK(bone->name == "CT-Bone");
    REQUIRE(bone->opacity.size() == 4);
    CHECK(bone->opacity[1].x == -16.4458);
    CHECK(bone->opacity[2].x == 641.385);
    CHECK(bone->opacity[2].a == 0.715686);
    REQUIRE(bone->color.size() == 4);
    CHECK(bone->color[1].x == -16.4458);
    CHECK(bone->color[1].r == 0.729412);
    CHECK(bone->color[2].b == 0.552941);
    CHECK(bone->shade);
    CHECK(bone->ambient == 0.1);
    CHECK(bone->diffuse == 0.9);
    CHECK(bone->specular == 0.2);
    CHECK(bone->specular_power == 10);
    CHECK(bone->opacity_unit_distance == 1);

    auto soft = wvol::render::load_transfer_function(path, "CT-Soft-Tissue");
    REQUIRE(soft.ok());
    CHECK(soft->opacity.size() == 5);
    CHECK(soft->color.size() == 5);
    CHECK(!soft->shade);
    CHECK(soft->ambient == 0.2);
    CHECK(soft->specular == 0);
    CHECK(soft->specular_power == 1);
    CHECK(tf_opacity(*soft, -163.505) == doctest::Approx(0.5));

    auto missing = wvol::render::load_transfer_function(path, "CT-AAA");
    REQUIRE(!missing.ok());
    CHECK(missing.status().code() == ErrorCode::kInvalidArgument);
    CHECK(missing.status().message().find("CT-Bone, CT-Soft-Tissue") != std::string::npos);
}

TEST_CASE("transfer function files that must fail") {
    TempDir dir;
    struct Case {
        const char* what;
        const char* file;
        std::string text;
        const char* in_message;
    };
    const std::string vp = R"(<MRML><VolumeProperty name="P" )";
    const Case cases[] = {
        {"garbage", "g.txt", "hello, world", "not a ParaView JSON preset"},
        {"binary", "b.bin", std::string("\x01\x02\x03", 3), "byte 0x01"},
        {"empty", "e.json", "  \n", "empty"},
        {"truncated JSON", "t.json", R"([{"Name": "A", "RGBPoints": [0, 1)", "invalid JSON"},
        {"JSON scalar", "s.json", "[3]", "not a JSON object"},
        {"deep JSON", "d.json", std::string(100000, '['), "nested deeper"},
        {"empty array", "ea.json", "[]", "no presets"},
        {"no RGBPoints", "n.json", R"([{"Name": "A", "Points": [0, 0, 0.5, 0]}])", "'A': no RGBPoints"},
        {"RGBPoints not numbers", "nn.json", R"({"Name": "A", "RGBPoints": [0, 1, "x", 1]})", "RGBPoints[2]"},
        {"RGBPoints length", "l.json", R"({"Name": "A", "RGBPoints": [0, 1, 1]})", "multiple of 4"},
        {"unsorted RGBPoints", "u.json", R"({"Name": "A", "RGBPoints": [5, 1, 1, 1, 4, 0, 0, 0]})",
         "not sorted"},
        {"unsorted Points", "up.json",
         R"({"Name": "A", "RGBPoints": [0, 1, 1, 1], "Points": [0, 0, 0.5, 0, -1, 1, 0.5, 0]})",
         "Points: points are not sorted"},
        {"infinite number", "inf.json", R"({"Name": "A", "RGBPoints": [1e999, 1, 1, 1]})", ""},
        {"colour above 1", "c.json", R"({"Name": "A", "RGBPoints": [0, 1.5, 1, 1]})", "outside [0, 1]"},
        {"sharpness above 1", "sh.json", R"({"Name": "A", "RGBPoints": [0, 1, 1, 1], "Points": [0, 0, 0.5, 2]})",
         "sharpness"},
        {"invalid XML", "x.xml", "<MRML><VolumeProperty name=\"A\"></MRML>", "invalid XML at line 1"},
        {"no VolumeProperty", "nv.xml", "<MRML><Other/></MRML>", "no VolumeProperty"},
        {"no scalarOpacity", "ns.xml", vp + R"(colorTransfer="4 0 1 1 1"/></MRML>)", "'P': no scalarOpacity"},
        {"no colorTransfer", "nc.xml", vp + R"(scalarOpacity="2 0 1"/></MRML>)", "no colorTransfer"},
        {"count too high", "ct.xml", vp + R"(scalarOpacity="4 0 1" colorTransfer="4 0 1 1 1"/></MRML>)",
         "declares 4 numbers but holds 2"},
        {"odd opacity", "od.xml", vp + R"(scalarOpacity="3 0 1 2" colorTransfer="4 0 1 1 1"/></MRML>)",
         "multiple of 2"},
        {"NaN", "nan.xml", vp + R"(scalarOpacity="4 0 0 10 nan" colorTransfer="4 0 1 1 1"/></MRML>)",
         "not finite"},
        {"not a number", "nan2.xml", vp + R"(scalarOpacity="2 0 one" colorTransfer="4 0 1 1 1"/></MRML>)",
         "'one' is not a number"},
        {"unsorted XML", "ux.xml", vp + R"(scalarOpacity="4 10 0 0 1" colorTransfer="4 0 1 1 1"/></MRML>)",
         "not sorted"},
        {"bad ambient", "am.xml",
         vp + R"(scalarOpacity="2 0 1" colorTransfer="4 0 1 1 1" ambient="0.1x"/></MRML>)", "ambient"},
        {"ambient above 1", "am2.xml",
         vp + R"(scalarOpacity="2 0 1" colorTransfer="4 0 1 1 1" ambient="3"/></MRML>)", "ambient 3"},
        {"bad gradientOpacity", "go.xml",
         vp + R"(scalarOpacity="2 0 1" colorTransfer="4 0 1 1 1" gradientOpacity="4 0 1"/></MRML>)",
         "gradientOpacity"},
    };
    for (const Case& c : cases) {
        INFO(std::string(c.what));
        auto r = wvol::render::load_transfer_function(dir.write(c.file, c.text));
        REQUIRE(!r.ok());
        INFO(r.status().message());
        CHECK((r.status().code() == ErrorCode::kCorrupt || r.status().code() == ErrorCode::kTooLarge));
        CHECK(r.status().message().find(c.in_message) != std::string::npos);
        // The text itself, in memory: the same refusal.
        auto t = wvol::render::parse_transfer_function(c.text);
        REQUIRE(!t.ok());
        CHECK(t.status().code() == r.status().code());
        CHECK(t.status().message() == r.status().message());
    }

    // Unknown preset name in a good file is kInvalidArgument (above); I/O failures are kIo.
    auto none = wvol::render::load_transfer_function((dir.path / "absent.json").string());
    CHECK(none.status().code() == ErrorCode::kIo);
    auto directory = wvol::render::load_transfer_function(dir.path.string());
    CHECK(directory.status().code() == ErrorCode::kIo);
    // Over the size cap: refused before reading (a sparse file).
    const std::string big = dir.write("big.json", "[");
    fs::resize_file(big, (size_t(16) << 20) + 1);
    auto too_big = wvol::render::load_transfer_function(big);
    CHECK(too_big.status().code() == ErrorCode::kTooLarge);
}

namespace {

// `tf`'s points as a ParaView JSON preset, every number exact (shortest round trip).
std::string paraview_text(const TransferFunction& tf) {
    auto n = [](double v) {
        char b[32];
        const auto r = std::to_chars(b, b + sizeof b, v);
        return std::string(b, r.ptr);
    };
    std::string rgb, a;
    for (const auto& p : tf.color)
        rgb += (rgb.empty() ? "" : ", ") + n(p.x) + ", " + n(p.r) + ", " + n(p.g) + ", " + n(p.b);
    for (const auto& p : tf.opacity) a += (a.empty() ? "" : ", ") + n(p.x) + ", " + n(p.a) + ", 0.5, 0";
    // A byte order mark and white space first, as an editor may leave them.
    return "\xEF\xBB\xBF\n  {\"Name\": \"" + tf.name + "\", \"RGBPoints\": [" + rgb + "], \"Points\": [" + a +
           "]}";
}

}  // namespace

TEST_CASE("parse_transfer_function: a preset written out as text reads back the same") {
    for (const char* name : {"skin", "bone", "muscle"}) {
        INFO(name);
        const TransferFunction tf = preset(name);
        const std::string text = paraview_text(tf);
        auto back = wvol::render::parse_transfer_function(text);
        REQUIRE_MESSAGE(back.ok(), back.status().message());
        CHECK(back->name == tf.name);
        REQUIRE(back->color.size() == tf.color.size());
        REQUIRE(back->opacity.size() == tf.opacity.size());
        for (size_t i = 0; i < tf.color.size(); ++i) {
            CHECK(back->color[i].x == tf.color[i].x);
            CHECK(back->color[i].r == tf.color[i].r);
            CHECK(back->color[i].g == tf.color[i].g);
            CHECK(back->color[i].b == tf.color[i].b);
        }
        for (size_t i = 0; i < tf.opacity.size(); ++i) {
            CHECK(back->opacity[i].x == tf.opacity[i].x);
            CHECK(back->opacity[i].a == tf.opacity[i].a);
        }
        // As a file, the same text gives the same function.
        TempDir dir;
        auto file = wvol::render::load_transfer_function(dir.write("tf.json", text));
        REQUIRE(file.ok());
        CHECK(file->opacity.size() == back->opacity.size());
        CHECK(tf_opacity(*file, 300) == tf_opacity(*back, 300));
    }
    // XML text too, and a preset picked by name.
    const std::string xml = R"(<MRML>
        <VolumeProperty name="A" scalarOpacity="2 0 1" colorTransfer="4 0 1 1 1"/>
        <VolumeProperty name="B" scalarOpacity="4 0 0 100 0.5" colorTransfer="4 0 1 0 0" shade="0"/></MRML>)";
    auto b = wvol::render::parse_transfer_function(xml, "B");
    REQUIRE(b.ok());
    CHECK(b->name == "B");
    CHECK(!b->shade);
    CHECK(tf_opacity(*b, 50) == doctest::Approx(0.25));
}

TEST_CASE("parse_transfer_function: text that must fail, whatever the bytes") {
    using wvol::render::parse_transfer_function;
    const std::string good = R"({"Name": "A", "RGBPoints": [0, 1, 1, 1]})";
    REQUIRE(parse_transfer_function(good).ok());
    // Nothing, too much, or a name the text does not hold: the caller's mistake.
    CHECK(parse_transfer_function("").status().code() == ErrorCode::kInvalidArgument);
    CHECK(parse_transfer_function(std::string_view()).status().code() == ErrorCode::kInvalidArgument);
    const std::string padded = good + std::string((size_t(1) << 20) + 1 - good.size(), ' ');
    auto huge = parse_transfer_function(padded);
    CHECK(huge.status().code() == ErrorCode::kInvalidArgument);
    CHECK(huge.status().message().find("1 MiB") != std::string::npos);
    CHECK(parse_transfer_function(padded.substr(0, size_t(1) << 20)).ok());  // exactly 1 MiB is fine
    CHECK(parse_transfer_function(good, "B").status().code() == ErrorCode::kInvalidArgument);
    // Damaged text: a clean kCorrupt, never a crash.
    const std::string corrupt[] = {
        " \t\n",
        std::string("\0\0\0", 3),
        [] {
            std::string nul = R"({"Name": "A", "RGB#Points": [0, 1, 1, 1]})";
            nul[nul.find('#')] = '\0';
            return nul;
        }(),
        std::string(200000, '<'),
        [] {
            std::string deep;
            for (int i = 0; i < 20000; ++i) deep += "<a>";
            return deep;
        }(),
        std::string(300000, '{'),
        "[" + std::string(500000, '"'),
        good.substr(0, good.size() / 2),
        // Entities are not expanded (tinyxml2 has no DTD), so no billion laughs.
        R"(<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;">]><x>&b;</x>)",
    };
    for (const std::string& text : corrupt) {
        INFO(text.substr(0, 40));
        auto r = parse_transfer_function(text);
        REQUIRE(!r.ok());
        CHECK(r.status().code() == ErrorCode::kCorrupt);
    }
    // Random bytes behind each format's first character: any answer but a crash.
    std::mt19937 rng(7);
    int refused = 0;
    for (int n = 0; n < 3000; ++n) {
        std::string text(1, "{[<"[n % 3]);
        const size_t len = rng() % 200;
        const std::string alphabet =
            "{}[]<>/=\",:0123456789.-e \n\"RGBPointsNamescalarOpacitycolorTransferVolumeProperty";
        for (size_t i = 0; i < len; ++i)
            text += (rng() % 4 == 0) ? char(rng() % 256) : alphabet[rng() % alphabet.size()];
        refused += !parse_transfer_function(text).ok();
    }
    CHECK(refused > 0);
}

}  // TEST_SUITE
