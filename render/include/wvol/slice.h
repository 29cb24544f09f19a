// wvol render: slice views of a compressed volume in the patient frame, and a histogram
// of its values, both decoded through random access (only the cells they need).
//
// Slices are planes of the patient frame (LPS: +x toward the patient's left, +y
// posterior, +z superior), shown in the radiological convention:
//
//   axis       image right        image down         normal (slice index grows along)
//   axial      +x (patient left)  +y (posterior)     +z (superior)
//   coronal    +x (patient left)  -z (inferior)      +y (posterior)
//   sagittal   +y (posterior)     -z (inferior)      +x (patient left)
//
// So an axial image shows the patient's right on the left of the screen and anterior at
// the top, as if looking up from the feet; coronal and sagittal have superior at the top.
//
// When the volume's direction is a signed permutation (index axes along the patient
// axes, possibly flipped or exchanged), a slice is an exact index plane: its pixels are
// voxels, flipped and transposed into the convention above. Otherwise (an oblique
// direction) it is resampled: a patient-aligned plane, interpolated trilinearly in index
// space.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "wvol/status.h"
#include "wvol/wvol.h"

namespace wvol::render {

enum class SliceAxis : uint8_t { kAxial = 0, kCoronal = 1, kSagittal = 2 };

// "axial", "coronal", "sagittal".
const char* slice_axis_name(SliceAxis axis);

// Slices larger than this many pixels are refused (kTooLarge): 16384^2 floats are 1 GiB.
inline constexpr uint64_t kMaxSlicePixels = uint64_t(16384) * 16384;

// Where the slices of one axis lie. Pixel (u, v) of slice k (u, v, k may be fractional:
// a cursor between pixel centres) has its centre at the patient point
//     corner + u * right + v * down + k * normal           (mm, LPS)
// and at the continuous voxel index (voxel (i, j, l) is at index (i, j, l))
//     index_corner + u * index_right + v * index_down + k * index_normal.
// patient_point() and voxel_index() below do this arithmetic.
struct SliceGeometry {
    SliceAxis axis = SliceAxis::kAxial;
    uint32_t width = 0, height = 0;  // pixels of every slice of this axis
    uint32_t count = 0;              // slice positions, indices 0 .. count - 1
    // Patient mm of pixel (0, 0) of slice 0, and per pixel / per slice step. right, down
    // and normal point along the patient axes of the table above; their lengths are the
    // pixel's width, height and the slice spacing. Exact slices have the voxels' spacing,
    // so pixels need not be square: show them with aspect |down| / |right|.
    double corner[3] = {0, 0, 0};
    double right[3] = {0, 0, 0}, down[3] = {0, 0, 0}, normal[3] = {0, 0, 0};
    // The same map in continuous voxel index. Exact slices: signed unit vectors along
    // index axes, and an integer corner.
    double index_corner[3] = {0, 0, 0};
    double index_right[3] = {0, 0, 0}, index_down[3] = {0, 0, 0}, index_normal[3] = {0, 0, 0};
    // false: every slice is an exact index plane (the direction is a signed permutation
    // within 1e-6; its vectors above are then taken as exactly axis-aligned). true: the
    // direction is oblique; pixels are squares of the smallest spacing, slices one
    // smallest spacing apart, and the planes span the bounding box of the volume's eight
    // corner voxel centres in patient space.
    bool resampled = false;
};

// The slice geometry of `axis`, from the header alone (no decoding). kTooLarge when a
// slice would exceed kMaxSlicePixels or an extent 2^32 - 1; kInvalidArgument for a
// singular direction or a spacing that is not finite and positive (open() refuses both).
Result<SliceGeometry> slice_geometry(const VolumeInfo& info, SliceAxis axis);

// The patient point (mm) and the continuous voxel index of slice pixel (u, v) of slice k.
inline std::array<double, 3> patient_point(const SliceGeometry& g, double u, double v, double k) {
    std::array<double, 3> p;
    for (int a = 0; a < 3; ++a) p[a] = g.corner[a] + u * g.right[a] + v * g.down[a] + k * g.normal[a];
    return p;
}
inline std::array<double, 3> voxel_index(const SliceGeometry& g, double u, double v, double k) {
    std::array<double, 3> q;
    for (int a = 0; a < 3; ++a)
        q[a] = g.index_corner[a] + u * g.index_right[a] + v * g.index_down[a] + k * g.index_normal[a];
    return q;
}

struct SliceImage {
    uint32_t width = 0, height = 0;
    // width * height values, row-major, top row first (v = 0), left pixel first (u = 0).
    // Exact slices: the voxels themselves (every voxel type fits a float exactly).
    // Resampled: trilinear interpolation of the decoded voxels; NaN outside the volume
    // (beyond the outermost voxel centres).
    std::vector<float> values;
    // 4^3 cells decoded for this slice: those the plane touches (resampled: with the
    // neighbours its interpolation reads at cell borders), each once.
    uint64_t cells_decoded = 0;
};

// Slice `index` (0 .. slice_geometry(...).count - 1) of `axis`, decoded at level 0 with up
// to `threads` threads (at least 1). kInvalidArgument for an index out of range,
// kTooLarge as slice_geometry().
Result<SliceImage> slice(const CompressedVolume& v, SliceAxis axis, uint32_t index, int threads = 1);

// An approximate histogram of the volume's values, without a full decode: the range
// comes from the block min-max headers and the counts from the cell averages (level 2,
// one coefficient per 4^3 cell), each cell counted as many times as it has voxels inside
// the volume. So the counts sum to the voxel count (less cells whose average is NaN),
// but they are those of a volume smoothed over 4^3 cells: narrow peaks are widened and
// the tails are shorter than the voxels'. Good for a window/level starting point, not
// for measurement.
struct Histogram {
    // The lowest block_min and the highest block_max over all blocks (finite values
    // only; 0 and 0 when no block has one). Bin b covers
    // [lo + b * w, lo + (b + 1) * w), w = (hi - lo) / bins; the last bin includes hi.
    // Averages below lo or above hi (only infinities) count in the first or last bin.
    double lo = 0, hi = 0;
    std::vector<uint64_t> counts;  // `bins` entries
};

// The lowest finite block_min and the highest finite block_max over all blocks, from the
// headers alone (0 and 0 when no block has a finite one): Histogram's range.
ValueInterval header_value_range(const CompressedVolume& v);

// `bins` is 1 .. 2^20 (else kInvalidArgument). Up to `threads` threads each decode one
// block layer of cell averages at a time, so memory is a layer's cells (4 per block
// column) and `bins` counts per thread.
Result<Histogram> histogram(const CompressedVolume& v, uint32_t bins = 256, int threads = 1);

// The bin of `value` in `h` (clamped to the first and last); for NaN, -1.
int64_t histogram_bin(const Histogram& h, double value);

}  // namespace wvol::render
