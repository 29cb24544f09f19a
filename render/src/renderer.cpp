// A frame from start to end: the options checked, the transfer function's table, the
// octree and the level-of-detail plan, then the threads taking tiles from a pool, and
// their stats summed. VolumeRenderer keeps what does not change between frames.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <system_error>
#include <thread>

#include "frame.h"
#include "lod.h"
#include "minmax_octree.h"
#include "object_order.h"
#include "ray_order.h"
#include "source.h"
#include "tf_table.h"
#include "tile_pool.h"
#include "worker.h"
#include "wvol/render.h"

namespace wvol::render {
namespace {

using namespace detail;

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// What a VolumeRenderer keeps between frames: the source with its block ranges, the
// octree (it depends on the volume alone) and the workers' scratch memory.
struct State {
    std::unique_ptr<Source> src;
    MinMaxOctree tree;
    bool tree_built = false;
    std::vector<float> jmin, jmax;  // the source's joined cell ranges (LodPlan)
    std::vector<std::unique_ptr<Worker>> workers;
    // The last frame's table and what it was built from: an unchanged TF and step reuse it
    // (building one evaluates the TF's exact maxima for 4096 bins, milliseconds a frame).
    std::optional<TfTable> table;
    TransferFunction table_tf;
    double table_dt = 0;
    LodState lod;
};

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

// The range the table spans: the volume's decoded range (finite block headers only: NaN
// voxels map to entry 0 and infinities clamp to the ends), snapped outwards to a grid of
// a sixteenth of the span (a power of two), so files of the same volume whose decoded
// extremes differ a little (another keep, a scene) get the same table, and the same
// image where their voxels agree.
void table_range(const Source& src, double& lo, double& hi) {
    lo = INFINITY;
    hi = -INFINITY;
    for (uint64_t b = 0; b < src.blocks(); ++b) {
        if (std::isfinite(src.bmin[b]) && src.bmin[b] < lo) lo = src.bmin[b];
        if (std::isfinite(src.bmax[b]) && src.bmax[b] > hi) hi = src.bmax[b];
    }
    if (!(lo <= hi)) lo = hi = 0;
    if (hi > lo) {
        const double grid = std::exp2(std::ceil(std::log2((hi - lo) / 16)));
        lo = std::floor(lo / grid) * grid;
        hi = std::ceil(hi / grid) * grid;
    }
}

// state.table for `tf` and a step of dt_mm: the last frame's when they are unchanged.
Status update_table(State& state, const TransferFunction& tf, double dt_mm) {
    if (state.table && state.table_dt == dt_mm && same_tf(state.table_tf, tf)) return Status::Ok();
    state.table.reset();
    double lo, hi;
    table_range(*state.src, lo, hi);
    auto table = TfTable::build(tf, lo, hi);
    if (!table.ok()) return table.status();
    auto stepped = table->for_step(dt_mm);
    if (!stepped.ok()) return stepped.status();
    state.table = std::move(stepped).value();
    state.table_tf = tf;
    state.table_dt = dt_mm;
    return Status::Ok();
}

// The octree and the cell ranges the object-order renderer culls with: while any block is
// coarse, those widened by the level-of-detail plan (all at level 0, as for a large
// image: the plain ones, with their tighter culling).
void plan_culling(State& state, const Frame& f, const MinMaxOctree*& tree, LodPlan& lod) {
    const Source& src = *state.src;
    tree = &state.tree;
    if (f.opt.method != Method::kObjectOrder) return;
    if (!state.tree_built) {
        join_ranges(src.grid, src.range_shift, src.cmin, src.cmax, 0, state.jmin, state.jmax);
        state.tree.build(src.grid, src.range_shift, state.jmin, state.jmax);
        state.tree_built = true;
    }
    lod = {nullptr, nullptr, state.jmin.data(), state.jmax.data(), src.range_shift};
    if ((f.opt.lod != 0 || !f.opt.lod_blocks.empty()) && state.lod.plan(f)) {
        state.lod.build_ranges(src);
        lod = state.lod.view();
        tree = &state.lod.tree;
    }
}

// What the threads of one frame share.
struct TileJob {
    State& state;
    const Frame& frame;
    const ObjectOrder& object_order;
    TilePool& pool;
    const std::vector<uint32_t>& order;  // tile_order()
    uint32_t tiles_x;
    uint64_t tiles;
    int threads;
    Image& img;
    std::vector<RenderStats>& per_thread;
    std::atomic<bool>& stopped;  // a thread left tiles untaken: RenderOptions::cancel was set
};

bool cancel_requested(const RenderOptions& opt) {
    return opt.cancel && opt.cancel->load(std::memory_order_relaxed);
}

// Thread t's share of the frame: runs of tiles from the pool until none are left.
void take_tiles(const TileJob& job, int t) {
    const RenderOptions& opt = job.frame.opt;
    Worker* w = nullptr;
    if (opt.method == Method::kObjectOrder) {
        // Each thread allocates (and first touches) its own worker's memory.
        auto& slot = job.state.workers[size_t(t)];
        if (!slot) slot = std::make_unique<Worker>(job.frame.src.blocks(), opt.tile);
        w = slot.get();
        w->begin_frame(opt.tile);
    }
    RenderStats& st = w ? w->stats : job.per_thread[size_t(t)];
    uint64_t mine = 0;
    std::vector<RenderStats::TileTime> times;
    // Cancelled: the tiles of a run already taken are dropped with the rest of the frame.
    auto take = [&](uint64_t& first, uint64_t& n) {
        return !job.stopped.load(std::memory_order_relaxed) &&
               job.pool.take(job.tiles, job.tiles_x, job.threads, first, n);
    };
    for (uint64_t first, n; take(first, n);) {
        for (uint64_t k = first; k < std::min(first + n, job.tiles); ++k) {
            if (cancel_requested(opt)) {
                job.stopped.store(true, std::memory_order_relaxed);
                break;
            }
            const auto tt = Clock::now();
            const uint32_t i = job.order[k];
            const uint32_t tx0 = i % job.tiles_x * opt.tile, ty0 = i / job.tiles_x * opt.tile;
            if (w)
                job.object_order.render_tile(*w, tx0, ty0, job.img);
            else
                render_ray_order(job.frame, tx0, ty0, job.img, st);
            times.push_back({i, since(tt)});
            ++mine;
        }
    }
    st.tiles = mine;
    st.tile_times = std::move(times);
    if (w) job.per_thread[size_t(t)] = w->stats;
}

// The calling thread and job.threads - 1 more. Tiles are pulled from the pool, so if the
// system refuses a thread the others take its share.
void run_threads(const TileJob& job) {
    std::vector<std::thread> pool;
    for (int t = 1; t < job.threads; ++t) {
        try {
            pool.emplace_back(take_tiles, std::cref(job), t);
        } catch (const std::system_error&) {
            break;
        } catch (const std::bad_alloc&) {
            break;
        }
    }
    take_tiles(job, 0);
    for (auto& th : pool) th.join();
}

void add_stats(const RenderStats& s, RenderStats& total) {
    total.tiles += s.tiles;
    total.tiles_per_thread.push_back(s.tiles);
    total.blocks_listed += s.blocks_listed;
    total.blocks_skipped_tf += s.blocks_skipped_tf;
    total.blocks_skipped_opaque += s.blocks_skipped_opaque;
    total.blocks_decoded += s.blocks_decoded;
    total.cells_decoded += s.cells_decoded;
    for (int l = 0; l < 3; ++l) {
        total.cells_at_level[l] += s.cells_at_level[l];
        total.blocks_at_level[l] += s.blocks_at_level[l];
        total.samples_at_level[l] += s.samples_at_level[l];
    }
    total.lod_footprint_px = std::max(total.lod_footprint_px, s.lod_footprint_px);
    total.coefficients_decoded += s.coefficients_decoded;
    total.samples += s.samples;
    total.samples_shaded += s.samples_shaded;
    total.rays_terminated += s.rays_terminated;
    total.tiles_stopped_opaque += s.tiles_stopped_opaque;
    total.tile_times.insert(total.tile_times.end(), s.tile_times.begin(), s.tile_times.end());
}

Result<Image> run(State& state, const Camera& cam, const TransferFunction& tf, const RenderOptions& opt,
                  RenderStats* stats_out, TilePool* shared_pool) {
    const Source& src = *state.src;
    WVOL_RETURN_IF_ERROR(check_frame(opt, cam, tf, src));
    WVOL_RETURN_IF_ERROR(validate_transfer_function(tf));
    const Status cancelled(ErrorCode::kCancelled, "the frame was cancelled");
    if (cancel_requested(opt)) return cancelled;
    const auto t0 = Clock::now();
    // Look the transfer function up in a table for the step's opacity.
    const double dt_mm = opt.step * std::min({src.spacing[0], src.spacing[1], src.spacing[2]});
    WVOL_RETURN_IF_ERROR(update_table(state, tf, dt_mm));
    const Frame frame(src, cam, tf, opt, *state.table, dt_mm);
    // Choose the octree and cell ranges to cull with, after the levels of detail.
    const MinMaxOctree* tree;
    LodPlan lod;
    plan_culling(state, frame, tree, lod);
    const double frame_error_px = state.lod.error_px;
    RenderStats stats;
    stats.seconds_octree = since(t0);

    // Render the tiles on the threads, in tile_order(), taken from the pool in runs.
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
    std::vector<RenderStats> per(static_cast<size_t>(threads));
    const auto t1 = Clock::now();
    const ObjectOrder object_order(frame, *tree, lod);
    if (opt.method == Method::kObjectOrder && state.workers.size() < size_t(threads))
        state.workers.resize(size_t(threads));
    std::atomic<bool> stopped{false};
    run_threads({state, frame, object_order, shared_pool ? *shared_pool : local_pool, order, ntx, ntiles,
                 threads, img, per, stopped});
    // A frame whose every tile was rendered before the flag was set is whole: kept. A
    // cancelled one's time says nothing of the frame time: budget_ms's control never sees it.
    if (stopped.load()) return cancelled;
    stats.seconds_render = since(t1);
    state.lod.frame_took(opt, since(t0));
    for (const RenderStats& s : per) add_stats(s, stats);
    if (opt.lod == kLodAuto) stats.lod_error_px = frame_error_px;
    stats.simd = frame.simd;
    if (stats_out) *stats_out = std::move(stats);
    return img;
}

}  // namespace

struct VolumeRenderer::Impl {
    State state;
};

VolumeRenderer::VolumeRenderer(const CompressedVolume& volume) : impl_(std::make_unique<Impl>()) {
    impl_->state.src = make_source(volume);
}
VolumeRenderer::VolumeRenderer(const VolumeView& volume) : impl_(std::make_unique<Impl>()) {
    if (volume.data) impl_->state.src = make_source(volume);
}
VolumeRenderer::~VolumeRenderer() = default;
VolumeRenderer::VolumeRenderer(VolumeRenderer&&) noexcept = default;
VolumeRenderer& VolumeRenderer::operator=(VolumeRenderer&&) noexcept = default;

Result<Image> VolumeRenderer::render(const Camera& camera, const TransferFunction& tf,
                                     const RenderOptions& options, RenderStats* stats, TilePool* pool) {
    if (!impl_->state.src) return Status(ErrorCode::kInvalidArgument, "no voxel data");
    auto img = run(impl_->state, camera, tf, options, stats, pool);
    // A lazily opened file's damaged chunk read as zeros: the image is not the volume's.
    if (img.ok()) WVOL_RETURN_IF_ERROR(impl_->state.src->read_error());
    return img;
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
            const double d =
                std::clamp(double(a.rgba[i + c]), 0.0, 1.0) - std::clamp(double(b.rgba[i + c]), 0.0, 1.0);
            se += d * d;
            ++n;
        }
    if (se == 0) return std::numeric_limits<double>::infinity();
    return 10 * std::log10(double(n) / se);
}

}  // namespace wvol::render
