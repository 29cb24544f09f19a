// wvol render: direct volume rendering of .wvol files (and raw volumes) by the method of
// Ihm & Park (../shared/seeds/000): the image is cut into tiles handed out from a dynamic
// pool; per tile, the unit blocks in its view volume are listed front to back from a
// min-max octree, blocks the transfer function makes invisible are skipped, the rays of
// a block's footprint advance through it together (object order), and an image-space
// quadtree of opaque pixels gives early ray termination.
//
// Coordinates. A Camera is in the patient frame, millimetres, as a volume's geometry is
// (wvol/types.h): DICOM LPS, +x to the patient's left, +y posterior, +z superior, voxel
// (i, j, k) at origin + direction * diag(spacing) * (i, j, k). So a picture shows the
// patient, not the index grid: a volume stored with a mirrored axis (det direction < 0),
// permuted axes or an oblique direction renders as the same anatomy stored plainly
// would. Images are stored top row first.
//
// Inside, the renderer works in the volume's own frame v = D^-1 (p - origin) (D the
// direction), where voxel (i, j, k) lies at spacing * (i, j, k): the camera's eye and
// target map as points; its image basis (forward, right = forward x up, the true up) is
// made in the patient frame and maps as vectors, so a mirrored direction does not mirror
// the image. For an orthonormal direction (flips, permutations, oblique rotations) this
// is exact. For a non-orthogonal (sheared) one the rays still go through the right
// patient points, but lengths are measured in the volume's frame: the step along a ray
// (RenderOptions::step), the opacity's unit distance and the shading's gradient are those
// of the unsheared grid. A file without geometry has origin 0 and the identity direction,
// which is the index grid scaled by the spacing.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "wvol/status.h"
#include "wvol/types.h"
#include "wvol/wvol.h"

namespace wvol::render {

struct Vec3 {
    double x = 0, y = 0, z = 0;
};

// ---------------------------------------------------------------------------------
// Transfer functions
// ---------------------------------------------------------------------------------

// Piecewise-linear colour and opacity over the voxel value (e.g. Hounsfield units),
// constant beyond the end points. Opacity is given per `opacity_unit_distance` mm, as in
// VTK's vtkVolumeProperty: a sample taken over a step of d mm gets
// alpha = 1 - (1 - a)^(d / unit).
struct TransferFunction {
    struct ColorPoint {
        double x, r, g, b;  // sRGB-encoded in [0, 1], as ParaView, Slicer and VTK presets give them
    };
    struct OpacityPoint {
        double x, a;  // a in [0, 1]
    };
    std::string name;
    std::vector<ColorPoint> color;      // sorted by x, at least one point
    std::vector<OpacityPoint> opacity;  // sorted by x, at least one point
    double opacity_unit_distance = 1;
    // Phong shading with the gradient (central differences) as normal.
    bool shade = true;
    double ambient = 0.1, diffuse = 0.9, specular = 0.2, specular_power = 10;
};

// Built-in CT presets in Hounsfield units: "skin", "bone", "muscle" (after VTK's
// FixedPointVolumeRayCastMapperCT example; skin has no opacity below -800 HU).
Result<TransferFunction> transfer_function_preset(std::string_view name);

// A ParaView JSON preset (RGBPoints, opacity Points with midpoint/sharpness) or a 3D
// Slicer presets.xml VolumeProperty. `name` picks one preset of a file holding several
// (empty: the first). Errors name the problem (kInvalidArgument / kIo / kCorrupt).
Result<TransferFunction> load_transfer_function(const std::string& path, const std::string& name = "");

// The same from text in memory, e.g. a file dropped into a viewer, with the format told
// by the first character past a UTF-8 byte order mark and white space ('{' or '[' JSON,
// '<' XML), as load_transfer_function() tells a file's. For bytes nobody vetted: empty
// text, text over 1 MiB and a `name` it does not hold are kInvalidArgument; anything else
// that is not a good preset is kCorrupt (kTooLarge past 65536 points), never a crash.
Result<TransferFunction> parse_transfer_function(std::string_view text, const std::string& name = "");

// Names of the built-in presets, for --help.
std::vector<std::string> transfer_function_preset_names();

// ---------------------------------------------------------------------------------
// Camera
// ---------------------------------------------------------------------------------

// A pinhole or orthographic camera in the patient frame (LPS, mm; see Coordinates above).
// `up` need not be orthogonal to the view direction, only not parallel to it.
struct Camera {
    Vec3 eye{0, 0, -1}, at{0, 0, 0}, up{0, 1, 0};
    bool orthographic = false;
    double fov_deg = 30;        // perspective: vertical field of view (VTK's ViewAngle)
    double ortho_half_height = 1;  // orthographic: half the view height in mm (VTK's ParallelScale)
};

// Where a volume's voxels lie in the patient frame (as VolumeView says): what the named
// views frame. Converts from a file's VolumeInfo and from a VolumeView; (dims, spacing)
// alone is the default placement (origin 0, the identity direction).
struct VolumeGeometry {
    Dims dims;
    double spacing[3] = {1, 1, 1};
    double origin[3] = {0, 0, 0};
    double direction[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major, column c: index axis c

    VolumeGeometry() = default;
    VolumeGeometry(const VolumeInfo& info);  // NOLINT: implicit by design
    VolumeGeometry(const VolumeView& view);  // NOLINT: implicit by design
    VolumeGeometry(const Dims& dims, const double spacing[3]);
};

// A camera that frames the whole volume from a named side: it looks at the centre of the
// voxel-centre box, in the patient frame, from far enough that the sphere through the
// box's corners fills the vertical field of view (orthographic: ortho_half_height is its
// radius). Directions are the patient's, whatever the volume's direction: "front" looks
// from anterior (-y) towards +y with +z up; "back", "left", "right", "top", "bottom"
// likewise.
Result<Camera> camera_view(const VolumeGeometry& geometry, std::string_view view, double fov_deg = 30,
                           bool orthographic = false);
// Orbit from the front view: azimuth about +z, then elevation towards +z, in degrees.
Camera camera_orbit(const VolumeGeometry& geometry, double azimuth_deg, double elevation_deg,
                    double fov_deg = 30, bool orthographic = false);

// ---------------------------------------------------------------------------------
// Rendering
// ---------------------------------------------------------------------------------

enum class Method : uint8_t {
    kObjectOrder,  // the paper's renderer: tiles, octree, per-block footprints, quadtree
    kRayOrder,     // the reference: every ray on its own through the volume's voxel access
};

// How the object-order renderer takes a block's samples at level 0. kAvx2 marches 8 rays
// at once (AVX2, dispatched at run time, with the same roundings as the scalar loop: on
// one machine both give the same image to the bit); kAuto takes it where the CPU has
// AVX2 and the build has it (CMake WVOL_SIMD), else kScalar.
enum class Kernel : uint8_t { kAuto, kScalar, kAvx2 };
// Whether `kernel` can run here (kAuto and kScalar always can).
bool kernel_available(Kernel kernel);

// Level of detail per unit block: 0 renders the voxels, 1 the 8^3 level-1 averages, 2 the
// 4^3 cell averages (CompressedVolume's levels), each decoding only its level's
// coefficients. A coarse block is sampled from its own grid of averages, at 2^level times
// the step along the ray, each sample's opacity corrected for the length it stands for
// (TransferFunction::opacity_unit_distance), so it costs fewer samples as well as less
// decoding. Where levels meet, the finer block blends towards the coarser one's averages
// over a few voxels from their shared face (render/src/level_grid.h): every tile, thread
// and rank samples one continuous field, with no crack or step at the face. kLodAuto
// picks, per block and frame, the coarsest level whose averaged voxel (2^level voxels)
// projects to at most `lod_error` pixels at the block's nearest depth.
inline constexpr int kLodAuto = -1;

struct RenderOptions {
    uint32_t width = 512, height = 1024;  // the paper's image size
    uint32_t tile = 32;                   // 16 or 32
    int threads = 0;                      // 0: all cores
    double step = 1;                      // sample distance along a ray, in voxels (min spacing)
    double ert_threshold = 0.99;          // early ray termination opacity; >= 1 disables it
    Method method = Method::kObjectOrder;
    Kernel kernel = Kernel::kAuto;        // object order, level 0; kAvx2 where unavailable is an error
    int lod = 0;                          // 0, 1, 2 or kLodAuto (object order only)
    double lod_error = 1;                 // kLodAuto: pixel budget of an averaged voxel's footprint
    // Per block (BlockGrid id order), the level each block renders at, overriding `lod`:
    // for callers with a plan of their own (a region of interest kept fine) and for tests.
    // Empty: `lod` decides. Else exactly one entry of 0, 1 or 2 per block.
    std::vector<uint8_t> lod_blocks;
    // kLodAuto with a VolumeRenderer: a frame time to stay within, in milliseconds (0: none).
    // Each frame's time sets the next one's pixel budget (RenderStats::lod_error_px,
    // never below lod_error): over the budget, blocks coarsen, the smallest on screen
    // first; well under it, they refine again. The first frame uses lod_error.
    double budget_ms = 0;
    // A caller's way to stop a frame in flight (a viewer whose camera has moved on): read
    // by each render thread before it takes each tile. Once it reads true, the threads
    // take no more tiles and render() returns ErrorCode::kCancelled, no image and no
    // stats; set before the call, nothing is rendered. Under a shared TilePool only this
    // process stops. Null: never cancelled. Must outlive the call.
    const std::atomic<bool>* cancel = nullptr;
};

struct RenderStats {
    double seconds_octree = 0, seconds_render = 0;
    uint64_t tiles = 0;
    std::vector<uint64_t> tiles_per_thread;
    uint64_t blocks_listed = 0;          // blocks in tiles' front-to-back lists
    uint64_t blocks_skipped_tf = 0;      // listed blocks (or octree subtrees' blocks) invisible under the TF
    uint64_t blocks_skipped_opaque = 0;  // footprint already opaque in the quadtree
    uint64_t blocks_decoded = 0;         // block decodes (each voxel at most once per tile)
    uint64_t cells_decoded = 0;          // cell decodes, at any level (at most 64 per decoded block)
    uint64_t cells_at_level[3] = {0, 0, 0};  // cells_decoded by level: 64, 8 and 1 coefficients each
    uint64_t blocks_at_level[3] = {0, 0, 0}; // blocks_decoded by the level they were rendered at
    // Decode work in coefficients: 64 per cell at level 0, 8 at level 1, 1 at level 2 (a
    // coarse block also decodes its neighbours' averages, for the blend across its faces).
    uint64_t coefficients_decoded = 0;
    // The largest on-screen footprint (pixels) of an averaged voxel among the decoded blocks
    // rendered at level 1 or 2; 0 when none was. Under kLodAuto it is <= lod_error.
    double lod_footprint_px = 0;
    // The pixel budget kLodAuto used this frame: lod_error, or more under budget_ms.
    double lod_error_px = 0;
    uint64_t samples = 0;                // trilinear samples taken
    uint64_t samples_shaded = 0;         // of those, with opacity > 0: shaded and composited
    bool simd = false;                   // the AVX2 kernel took the level-0 samples
    uint64_t samples_at_level[3] = {0, 0, 0};  // samples by the level of the block they lie in
    uint64_t rays_terminated = 0;        // rays stopped by early ray termination
    uint64_t tiles_stopped_opaque = 0;   // tiles whose block list stopped at an opaque root
    // Every tile this call rendered (index: row-major over the image's tiles), with its time,
    // in the order this call's threads took them.
    struct TileTime {
        uint64_t tile;
        double seconds;
    };
    std::vector<TileTime> tile_times;
};

// Where a render's threads take their tiles from. By default one pool per render() call,
// shared by its threads; a distributed render shares one across processes (wvol render
// under mpirun), and then each process renders only the tiles it takes.
class TilePool {
public:
    virtual ~TilePool() = default;
    // Hands out a run [first, first + count) of the `tiles` positions in tile_order()
    // (`row` tiles to an image row), count >= 1, none twice; false when none are left.
    // `workers` is how many threads of this process take tiles. Called by several threads
    // at once.
    virtual bool take(uint64_t tiles, uint64_t row, int workers, uint64_t& first, uint64_t& count) = 0;
};

// The order in which pools hand out tiles: a Hilbert curve over the tiles_x x tiles_y grid,
// as row-major tile indices (y * tiles_x + x). A run of consecutive entries is a compact
// patch of the image, whose tiles list mostly the same blocks.
std::vector<uint32_t> tile_order(uint32_t tiles_x, uint32_t tiles_y);

// How many consecutive tiles a pool hands out when `left` remain for `workers` threads in
// all: a quarter of a fair share, at most two rows, at least one. Runs keep neighbouring
// tiles (which list the same blocks) in one thread's caches; the cap keeps one run from
// holding a costly patch of the image (the head) while other threads idle.
uint64_t tile_run_length(uint64_t left, uint64_t row, uint64_t workers);

// Linear, premultiplied RGBA, top row first. Written to PNG or EXR by
// wvol::io::write_rgba_image (formats/io/include/wvol/image_io.h).
struct Image {
    uint32_t width = 0, height = 0;
    std::vector<float> rgba;
};

// Renders a compressed volume (through its public random-access API).
Result<Image> render(const CompressedVolume& volume, const Camera& camera, const TransferFunction& tf,
                     const RenderOptions& options, RenderStats* stats = nullptr);
// Renders an uncompressed volume with the same renderer (the baseline and the reference).
Result<Image> render(const VolumeView& volume, const Camera& camera, const TransferFunction& tf,
                     const RenderOptions& options, RenderStats* stats = nullptr);

// A renderer bound to one volume, for many frames (an orbit, a TF being edited): it keeps
// the block ranges, the octree and each thread's scratch memory between calls, so a frame
// pays for rendering, not for allocating and faulting in tens of MB per thread. Nothing
// decoded is carried over: every frame decodes the blocks it needs. The volume must
// outlive the renderer. One render() at a time per object; separate objects may render
// the same volume concurrently.
class VolumeRenderer {
public:
    explicit VolumeRenderer(const CompressedVolume& volume);
    explicit VolumeRenderer(const VolumeView& volume);  // render() fails if volume.data is null
    ~VolumeRenderer();
    VolumeRenderer(VolumeRenderer&&) noexcept;
    VolumeRenderer& operator=(VolumeRenderer&&) noexcept;

    // With a `pool`, only the tiles taken from it are rendered; the rest of the image is 0.
    Result<Image> render(const Camera& camera, const TransferFunction& tf, const RenderOptions& options,
                         RenderStats* stats = nullptr, TilePool* pool = nullptr);

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// PSNR in dB of `test` against `reference` over premultiplied RGB in [0, 1] (peak 1);
// +inf for identical images. Sizes must match (else NaN).
double image_psnr(const Image& reference, const Image& test);

}  // namespace wvol::render
