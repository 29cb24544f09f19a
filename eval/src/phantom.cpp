// Procedural CT head phantom.
//
// The anatomy is authored in millimetres for a 256 mm field centred on the origin and
// scaled to the requested size, so every size shows the same head. Each structure is an
// approximate signed distance (mm, negative inside); painting a value with a coverage of
// clamp(0.5 - d / voxel) gives a ~1 voxel partial-volume blend at every boundary, and
// later layers override earlier ones (painter's order). Rows are clipped analytically
// to the outer body, so the two thirds of the field that are air cost only their noise.
#include "wvol/eval/phantom.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <system_error>
#include <thread>
#include <vector>

#include "wvol/eval/timing.h"

namespace wvol::eval {
namespace {

constexpr float kField = 256.0f;  // model field of view, mm

struct V3 {
    float x, y, z;
};

float clamp01(float t) { return std::clamp(t, 0.0f, 1.0f); }
float sq(float v) { return v * v; }

// Polynomial smooth minimum; never more than k/4 below min(a, b).
float smin(float a, float b, float k) {
    float h = std::max(k - std::fabs(a - b), 0.0f) / k;
    return std::min(a, b) - h * h * k * 0.25f;
}

// Approximate distance to an ellipse / ellipsoid (k0 * (k0 - 1) / k1): exact on the
// surface, good near it, which is where shells and partial-volume edges are evaluated.
float ellipse_sdf(float qx, float qy, float a, float b) {
    float k0 = std::sqrt(sq(qx / a) + sq(qy / b));
    float k1 = std::sqrt(sq(qx / (a * a)) + sq(qy / (b * b)));
    return k1 > 0 ? k0 * (k0 - 1) / k1 : -std::min(a, b);
}

struct Ellipsoid {
    V3 c{}, inv{}, inv2{}, lo{}, hi{};
    float rmin = 1;

    Ellipsoid() = default;
    // `margin`: how far outside the surface sdf() may still matter (bounding box).
    Ellipsoid(V3 center, V3 r, float margin)
        : c(center),
          inv{1 / r.x, 1 / r.y, 1 / r.z},
          inv2{1 / (r.x * r.x), 1 / (r.y * r.y), 1 / (r.z * r.z)},
          lo{center.x - r.x - margin, center.y - r.y - margin, center.z - r.z - margin},
          hi{center.x + r.x + margin, center.y + r.y + margin, center.z + r.z + margin},
          rmin(std::min({r.x, r.y, r.z})) {}

    bool near(V3 p) const {
        return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z &&
               p.z <= hi.z;
    }
    float sdf(V3 p) const {
        float qx = p.x - c.x, qy = p.y - c.y, qz = p.z - c.z;
        float k0 = std::sqrt(sq(qx * inv.x) + sq(qy * inv.y) + sq(qz * inv.z));
        float k1 = std::sqrt(sq(qx * inv2.x) + sq(qy * inv2.y) + sq(qz * inv2.z));
        return k1 > 0 ? k0 * (k0 - 1) / k1 : -rmin;
    }
    // Half-width in x of the row (y, z) where sdf < d_max, or < 0 if the row misses.
    // For k0 > 1, sdf >= (k0 - 1) * rmin, so k0 < 1 + d_max / rmin bounds that set.
    float row_half_width(float y, float z, float d_max) const {
        float s = 1 + std::max(d_max, 0.0f) / rmin;
        float t = sq(s) - sq((y - c.y) * inv.y) - sq((z - c.z) * inv.z);
        return t > 0 ? std::sqrt(t) / inv.x : -1;
    }
};

float length3(float x, float y, float z) { return std::sqrt(x * x + y * y + z * z); }

// Distance to the segment a-b, minus radius r.
float capsule_sdf(V3 p, V3 a, V3 b, float r) {
    float bx = b.x - a.x, by = b.y - a.y, bz = b.z - a.z;
    float px = p.x - a.x, py = p.y - a.y, pz = p.z - a.z;
    float t = clamp01((px * bx + py * by + pz * bz) / (bx * bx + by * by + bz * bz));
    return length3(px - t * bx, py - t * by, pz - t * bz) - r;
}

// Hounsfield values.
constexpr float kAir = -1000, kSkin = 45, kFat = -100, kMuscle = 50, kCsf = 5, kGrey = 40,
                kWhite = 25, kDeepGrey = 38, kCortical = 1600, kDiploe = 550,
                kInnerTable = 1500, kFaceBone = 1100, kVitreous = 10, kSclera = 50,
                kLens = 120, kEnamel = 2900, kDentin = 1800, kPulp = 40, kVertCortex = 1000,
                kVertCancellous = 600, kDisc = 90, kCord = 35;

// A dental arch: teeth on the front of an ellipse in the xy plane.
struct Arch {
    float cy, a, b, zc, half_height;
    static constexpr int kTeeth = 14;
    static constexpr float kStep = 0.2f;  // radians between neighbouring teeth
};

class Head {
public:
    explicit Head(uint32_t size)
        : vs_(kField / float(size)), inv_vs_(float(size) / kField) {
        // Coverage is zero beyond half a voxel outside a surface: a voxel of bounding-box
        // margin is safe.
        const float m = vs_;
        cranium_ = Ellipsoid({0, 6, 26}, {76, 98, 88}, m);
        face_ = Ellipsoid({0, -28, -30}, {64, 64, 60}, m);
        jaw_ = Ellipsoid({0, -42, -92}, {52, 54, 30}, m);
        nose_ = Ellipsoid({0, -88, -22}, {10, 13, 19}, m);
        neck_ = Ellipsoid({0, 14, -120}, {54, 58, 90}, m);

        ventricle_ = Ellipsoid({11, 6, 48}, {7, 32, 11}, m);
        post_horn_ = Ellipsoid({19, 40, 42}, {5, 13, 7}, m);
        thalamus_ = Ellipsoid({9, 14, 32}, {10, 17, 12}, m);
        caudate_ = Ellipsoid({16, -14, 46}, {5, 9, 8}, m);
        third_ = Ellipsoid({0, 10, 32}, {1.8f, 14, 9}, m);
        calcs_[0] = {Ellipsoid({0, 30, 34}, {3, 3, 3}, m), 320};          // pineal
        calcs_[1] = {Ellipsoid({19, 38, 44}, {2, 2, 2}, m), 250};         // choroid plexus
        calcs_[2] = {Ellipsoid({-19, 38, 44}, {2, 2, 2}, m), 260};        // choroid plexus
        calcs_[3] = {Ellipsoid({-20, 0, 32}, {1.6f, 1.6f, 1.6f}, m), 380};  // pallidum

        frontal_sinus_ = Ellipsoid({0, -76, 28}, {16, 8, 10}, m);
        maxillary_ = Ellipsoid({24, -52, -28}, {14, 15, 13}, m);
        nasal_ = Ellipsoid({0, -58, -20}, {12, 26, 22}, m);  // includes a 2 mm bony wall
        nasopharynx_ = Ellipsoid({0, -30, -30}, {9, 12, 10}, m);
        ethmoid_ = Ellipsoid({0, -56, 6}, {9, 17, 11}, m);
        palate_ = Ellipsoid({0, -52, -46}, {28, 30, 2.5f}, m);
        orbit_ = Ellipsoid({32, -54, 0}, {18.5f, 18.5f, 18.5f}, m);
        eye_ = Ellipsoid({32, -64, 0}, {12, 12, 12}, m);
        lens_ = Ellipsoid({32, -73.5f, 0}, {4.5f, 2, 4.5f}, m);
    }

    // Clip the row (y, z) to where the outer body can be non-air: [x0, x1] in mm.
    bool row_extent(float y, float z, float& x0, float& x1) const {
        // The smooth unions below sit at most sum(k)/4 = 10.5 mm outside the minimum.
        const float d_max = 0.5f * vs_ + 10.5f + 1e-3f;
        float w = -1;
        for (const Ellipsoid* e : {&cranium_, &face_, &jaw_, &nose_, &neck_})
            w = std::max(w, e->row_half_width(y, z, d_max));
        if (w < 0) return false;
        x0 = -w;  // every body part is centred on x = 0
        x1 = w;
        return true;
    }

    // Noise-free HU at p (mm).
    float eval(V3 p) const {
        const float fz = floor_z(p.x, p.y);
        const float d_cran = cranium_.sdf(p);
        float d_body = smin(d_cran, face_.sdf(p), 18);
        d_body = smin(d_body, jaw_.sdf(p), 10);
        d_body = smin(d_body, neck_.sdf(p), 12);
        d_body = smin(d_body, nose_.sdf(p), 2);
        if (d_body > 0.5f * vs_) return kAir;

        float v = kAir;
        paint(v, d_body, kSkin);
        paint(v, d_body + 3, kFat);
        paint(v, d_body + 5, kMuscle);

        // Skull: vault shell following the cranium, closed below by a base plate at fz.
        if (d_cran < 0.5f * vs_ - 6.5f) {
            paint(v, std::max(d_cran + 6.5f, fz - 8 - p.z), kCortical);
            paint(v, std::max(d_cran + 8.5f, fz - 6 - p.z), kDiploe);
            paint(v, std::max(d_cran + 11.5f, fz - 2 - p.z), kInnerTable);
            float d_inner = std::max(d_cran + 13.5f, fz - p.z);
            if (d_inner < 0.5f * vs_) {
                paint(v, d_inner, kCsf);
                paint_brain(v, p, std::max(d_cran + 15, fz + 1.5f - p.z));
            }
        }
        paint_column(v, p);
        paint_face(v, p);
        return v;
    }

private:
    // Skull base height (mm): the anterior fossa sits high, above the orbits; the middle
    // (temporal) fossae behind it reach further forward laterally; posterior fossa low.
    static float floor_z(float x, float y) {
        float t = clamp01((y + 28 + 0.35f * std::fabs(x)) / 30);
        return 16 - 46 * t * t * (3 - 2 * t);
    }

    void paint(float& v, float d, float value) const {
        float a = clamp01(0.5f - d * inv_vs_);
        v += (value - v) * a;
    }

    void paint_brain(float& v, V3 p, float d_brain) const {
        if (d_brain > 0.5f * vs_) return;
        paint(v, d_brain, kGrey);
        // Folding: sulci are CSF clefts along the zero set of a domain-warped gyroid (a
        // labyrinth), lined by grey matter; white matter fills the gyri below the ribbon
        // and everything deeper than the sulci reach. The gyroid is sampled on a sphere
        // through the point's direction from the brain centre, so clefts run radially,
        // i.e. perpendicular to the surface, as real sulci do.
        const float depth = -d_brain;
        if (depth < 14 + vs_) {
            constexpr float k = 0.25f, radius = 70;
            float qx = p.x, qy = p.y - 6, qz = p.z - 30;
            float to_sphere = radius / std::max(length3(qx, qy, qz), 1.0f);
            qx *= to_sphere;
            qy *= to_sphere;
            qz *= to_sphere;
            float wx = k * (qx + 4 * std::sin(0.05f * qz + 1));
            float wy = k * (qy + 4 * std::sin(0.05f * qx + 2));
            float wz = k * (qz + 4 * std::sin(0.05f * qy + 3));
            float sx = std::sin(wx), cx = std::cos(wx), sy = std::sin(wy), cy = std::cos(wy);
            float sz = std::sin(wz), cz = std::cos(wz);
            float g = sx * cy + sy * cz + sz * cx;
            // Distance to the zero set ~ |g| / |tangential gradient| (warp neglected).
            float gx = cx * cy - sz * sx, gy = cy * cz - sx * sy, gz = cz * cx - sy * sz;
            float gn = (gx * qx + gy * qy + gz * qz) / radius;
            float gt = length3(gx - gn * qx / radius, gy - gn * qy / radius,
                               gz - gn * qz / radius);
            float ds = std::fabs(g) / (k * std::max(gt, 0.35f));  // mm to the sulcus
            paint(v, std::min(std::max(3 - ds, 2.5f - depth), 13 - depth), kWhite);
            paint(v, std::max(ds - 0.7f, depth - 10), kCsf);
        } else {
            v = kWhite;
        }

        // Interhemispheric fissure above the corpus callosum and at the poles; a little
        // off x = 0 (brains are not symmetric), so a mid-sagittal slice shows brain.
        float d_fiss = std::max(std::fabs(p.x + 1.5f) - 1,
                                std::min({66 - p.z, p.y + 45, 60 - p.y}));
        paint(v, std::max(d_fiss, d_brain), kCsf);

        // Deep structures, mirrored: one evaluation serves both hemispheres.
        V3 m{std::fabs(p.x), p.y, p.z};
        if (thalamus_.near(m)) paint(v, thalamus_.sdf(m), kDeepGrey);
        if (caudate_.near(m)) paint(v, caudate_.sdf(m), kDeepGrey);
        // The bodies diverge posteriorly (a shear, not a rotation: close enough here).
        V3 s{m.x - 0.15f * (m.y - 6), m.y, m.z};
        if (ventricle_.near(s)) {
            // Crescent: the thalamus indents the floor of the body of the ventricle.
            float d = std::max(ventricle_.sdf(s), -thalamus_.sdf(m) - 1);
            if (post_horn_.near(m)) d = smin(d, post_horn_.sdf(m), 3);
            paint(v, d, kCsf);
        } else if (post_horn_.near(m)) {
            paint(v, post_horn_.sdf(m), kCsf);
        }
        if (third_.near(p)) paint(v, third_.sdf(p), kCsf);
        for (const Calcification& c : calcs_)
            if (c.shape.near(p)) paint(v, c.shape.sdf(p), c.hu);
    }

    void paint_column(float& v, V3 p) const {
        if (std::fabs(p.x) > 25 || p.y < -14 || p.y > 52 || p.z > -15) return;
        const float top = -42, period = 17, half = 6.5f;  // C1.. bodies, 4 mm discs
        float t = p.z - (top - half);
        t -= period * std::round(t / period);  // offset from the nearest body centre
        float slab = std::max(std::fabs(t) - half, p.z - top);
        float rc = std::sqrt(sq(p.x) + sq(p.y - 22));  // from the canal axis

        float d_cyl = ellipse_sdf(p.x, p.y - 1, 15, 11);
        paint(v, std::max(d_cyl + 0.5f, p.z - top), kDisc);
        float d_vb = std::max(d_cyl, slab);
        paint(v, d_vb, kVertCortex);
        paint(v, d_vb + 1.5f, kVertCancellous);
        // Posterior arch and spinous process, thinner than the bodies.
        float arch = std::max(std::fabs(rc - 10.5f) - 2.5f, slab + 2);
        float spine = std::max({std::fabs(p.x) - 3, std::fabs(p.y - 40) - 8, slab + 3});
        paint(v, std::min(arch, spine), kVertCortex - 200);
        // The canal runs up through the skull base (foramen magnum) to the brainstem.
        paint(v, std::max(rc - 8, p.z + 26), kCsf);
        paint(v, std::max(rc - 5, p.z + 22), kCord);
    }

    // Distance to the tooth of `arch` whose angular slot contains p.
    static float tooth_sdf(V3 p, const Arch& arch) {
        float theta = std::atan2((p.y - arch.cy) / arch.b, p.x / arch.a);
        float k = (theta + std::numbers::pi_v<float> / 2) / Arch::kStep + 6.5f;
        int i = std::clamp(int(std::floor(k + 0.5f)), 0, Arch::kTeeth - 1);
        float th = -std::numbers::pi_v<float> / 2 + (float(i) - 6.5f) * Arch::kStep;
        float molar = std::fabs(float(i) - 6.5f) / 6.5f;  // back teeth are wider
        float r = 3.4f + 1.0f * molar;
        V3 c{arch.a * std::cos(th), arch.cy + arch.b * std::sin(th), arch.zc};
        return Ellipsoid(c, {r, r, arch.half_height}, 0).sdf(p);
    }

    void paint_teeth(float& v, V3 p, const Arch& arch) const {
        if (std::fabs(p.z - arch.zc) > arch.half_height + vs_) return;
        float d = tooth_sdf(p, arch);
        if (d > 0.5f * vs_) return;
        paint(v, d, kEnamel);
        paint(v, d + 1.2f, kDentin);
        paint(v, d + 3, kPulp);
    }

    // A bony tube along the front of an ellipse: alveolar ridge or mandible body.
    float arc_tube(V3 p, float cy, float a, float b, float zc, float w, float h) const {
        float rd = ellipse_sdf(p.x, p.y - cy, a, b);
        float d = (std::sqrt(sq(rd / w) + sq((p.z - zc) / h)) - 1) * std::min(w, h);
        return std::max(d, p.y - (cy + 6));
    }

    void paint_face(float& v, V3 p) const {
        if (p.y > -10 || p.z > 40 || p.z < -125) return;
        V3 m{std::fabs(p.x), p.y, p.z};
        if (frontal_sinus_.near(p)) {
            float d = frontal_sinus_.sdf(p);
            paint(v, d, kFaceBone);
            // Two cells either side of an off-centre septum, as sinuses are asymmetric.
            paint(v, std::max(d + 3, 1 - std::fabs(p.x - 3)), kAir);
        }
        if (maxillary_.near(m)) {
            float d = maxillary_.sdf(m);
            paint(v, d, kFaceBone);
            paint(v, d + 2, kAir);
        }
        if (nasal_.near(p)) {
            float d = nasal_.sdf(p);
            paint(v, d, kFaceBone - 300);
            paint(v, d + 2, kAir);
            paint(v, std::max(d + 2, std::fabs(p.x - 2) - 0.8f), 300);  // septum, deviated
        }
        if (ethmoid_.near(p)) {
            // Ethmoid air cells: a box of thin bony septa on a 5 mm grid.
            float d = ethmoid_.sdf(p);
            paint(v, d, kFaceBone - 400);
            float gy = std::fabs(p.y - 5 * std::round(p.y / 5));
            float gz = std::fabs(p.z - 2.5f - 5 * std::round((p.z - 2.5f) / 5));
            paint(v, std::max(d + 1.5f, 0.6f - std::min(gy, gz)), kAir);
        }
        if (nasopharynx_.near(p)) paint(v, nasopharynx_.sdf(p), kAir);
        if (p.y > -30 && p.y < -10 && p.z < -25)  // oro/hypopharynx airway
            paint(v, std::max(ellipse_sdf(p.x, p.y + 20, 9, 6), p.z + 32), kAir);
        if (orbit_.near(m)) {
            float d = orbit_.sdf(m);
            paint(v, std::max(d, -74 - m.y), kFaceBone);  // open in front
            paint(v, d + 2, kFat);
            float nerve = capsule_sdf(m, {30, -52, 0}, {16, -38, 3}, 2.2f);
            paint(v, std::max(nerve, d + 2), kCord);
            if (eye_.near(m)) {
                float de = eye_.sdf(m);
                paint(v, de, kSclera);
                paint(v, de + 1.2f, kVitreous);
                if (lens_.near(m)) paint(v, lens_.sdf(m), kLens);
            }
        }
        if (palate_.near(p)) paint(v, palate_.sdf(p), kFaceBone + 100);
        if (p.z < -40 && p.y < -25) {
            static constexpr Arch upper{-40, 34, 40, -63, 7};
            static constexpr Arch lower{-38, 36, 42, -77, 7};
            paint(v, arc_tube(p, -40, 34, 40, -52, 5.5f, 8), kFaceBone);  // alveolar ridge
            float d_mand = arc_tube(p, -38, 36, 42, -95, 6, 15);
            paint(v, d_mand, kCortical - 100);
            paint(v, d_mand + 2, kDiploe - 100);
            paint_teeth(v, p, upper);
            paint_teeth(v, p, lower);
        }
    }

    float vs_, inv_vs_;
    Ellipsoid cranium_, face_, jaw_, nose_, neck_;
    Ellipsoid ventricle_, post_horn_, thalamus_, caudate_, third_;
    struct Calcification {
        Ellipsoid shape;
        float hu = 0;
    } calcs_[4];
    Ellipsoid frontal_sinus_, maxillary_, nasal_, ethmoid_, nasopharynx_, palate_;
    Ellipsoid orbit_, eye_, lens_;
};

uint64_t splitmix64(uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

// Standard normals for global voxel indices [g0, g0 + n). Each pair (2k, 2k + 1) comes
// from one Box-Muller draw on hash(seed, k), so a value depends only on its index.
void fill_normals(uint64_t key, uint64_t g0, size_t n, float* out) {
    constexpr float kTwoPi = 2 * std::numbers::pi_v<float>;
    auto draw = [key](uint64_t pair, float& c, float& s) {
        uint64_t h = splitmix64(splitmix64(pair) ^ key);
        float u1 = (float(h >> 41) + 0.5f) * 0x1p-23f;  // (0, 1): log is finite
        float u2 = float(h & 0x7FFFFF) * 0x1p-23f;
        float r = std::sqrt(-2 * std::log(u1));
        c = r * std::cos(kTwoPi * u2);
        s = r * std::sin(kTwoPi * u2);
    };
    size_t i = 0;
    float c, s;
    if (n > 0 && (g0 & 1)) {  // the row starts on the second half of a pair
        draw(g0 >> 1, c, s);
        out[i++] = s;
    }
    for (; i + 1 < n; i += 2) {
        draw((g0 + i) >> 1, c, s);
        out[i] = c;
        out[i + 1] = s;
    }
    if (i < n) {
        draw((g0 + i) >> 1, c, s);
        out[i] = c;
    }
}

// Slices [z0, z1) into `out`, which holds slices from `zbase` on. The head is at the scale
// of the largest side (`nmax` voxels span kField), centred on every axis; for a cube this
// is the same arithmetic as one scale for all.
void fill_slab(const Head& head, Dims d, uint32_t nmax, uint64_t seed, uint32_t z0, uint32_t z1, uint32_t zbase,
               int16_t* out) {
    const float step = kField / float(nmax);
    auto coord = [&](uint32_t i, uint32_t n) {
        return (float(i) + 0.5f) * step - 0.5f * kField * (float(n) / float(nmax));
    };
    const uint64_t key = splitmix64(seed ^ 0x5EEDC0DEull);
    std::vector<float> noise(d.x);
    for (uint32_t z = z0; z < z1; ++z) {
        for (uint32_t y = 0; y < d.y; ++y) {
            const float py = coord(y, d.y), pz = coord(z, d.z);
            const uint64_t g0 = (uint64_t(z) * d.y + y) * d.x;
            fill_normals(key, g0, d.x, noise.data());
            float x0 = 0, x1 = -1;
            bool hit = head.row_extent(py, pz, x0, x1);
            int16_t* row = out + (uint64_t(z - zbase) * d.y + y) * d.x;
            for (uint32_t x = 0; x < d.x; ++x) {
                const float px = coord(x, d.x);
                float v = (hit && px >= x0 && px <= x1) ? head.eval({px, py, pz}) : kAir;
                // Air is quieter than tissue, as on a real scanner's reconstruction.
                float sigma = 3 + 5 * clamp01((v + 1000) / 200);
                float hu = std::clamp(v + sigma * noise[x], -1024.0f, 3071.0f);
                row[x] = int16_t(std::floor(hu + 0.5f));
            }
        }
    }
}

}  // namespace

Dims phantom_dims(const PhantomOptions& o) {
    return o.dims.x && o.dims.y && o.dims.z ? o.dims : Dims{o.size, o.size, o.size};
}

void head_phantom_slices(const PhantomOptions& options, uint32_t z0, uint32_t z1, int16_t* out) {
    const Dims d = phantom_dims(options);
    if (z1 <= z0 || d.count() == 0) return;
    const uint32_t nmax = std::max({d.x, d.y, d.z});
    const Head head(nmax);
    const uint32_t n = z1 - z0;
    const uint32_t threads = std::min<uint32_t>(uint32_t(resolve_threads(0)), n);
    auto part = [&](uint32_t t) { return z0 + uint32_t(uint64_t(n) * t / threads); };
    std::vector<std::thread> pool;
    uint32_t inline_from = threads;  // parts that could not get a thread run here
    for (uint32_t t = 1; t < threads; ++t) {
        try {
            pool.emplace_back(fill_slab, std::cref(head), d, nmax, options.seed, part(t), part(t + 1), z0, out);
        } catch (const std::system_error&) {
            inline_from = t;
            break;
        }
    }
    fill_slab(head, d, nmax, options.seed, part(0), part(1), z0, out);
    for (uint32_t t = inline_from; t < threads; ++t) fill_slab(head, d, nmax, options.seed, part(t), part(t + 1), z0, out);
    for (std::thread& th : pool) th.join();
}

io::Volume make_head_phantom(const PhantomOptions& options) {
    io::Volume vol;
    vol.type = VoxelType::kI16;
    vol.dims = phantom_dims(options);
    for (double& s : vol.spacing) s = 1.0;
    vol.data.resize(size_t(vol.dims.count()) * sizeof(int16_t));
    head_phantom_slices(options, 0, vol.dims.z, reinterpret_cast<int16_t*>(vol.data.data()));
    return vol;
}

}  // namespace wvol::eval
