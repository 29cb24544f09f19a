#include "wvol/distributed.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "wvol/volume_io.h"

#if WVOL_WITH_MPI
#include <mpi.h>
#endif

namespace wvol::render {

namespace {
// Set by the launchers of Open MPI, MPICH/Hydra and PMIx: a plain run never starts MPI.
bool launched_by_mpi() {
    return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
}
}  // namespace

#if WVOL_WITH_MPI

namespace {
double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

struct Distributed::Pool final : TilePool {
    MPI_Win win = MPI_WIN_NULL;
    uint64_t* counter = nullptr;  // on rank 0
    int threads_total = 1;
    std::mutex mu;                // MPI is initialized for serialized calls
    bool exhausted = false;
    double seconds = 0;

    int rank = 0;
    Pool(int ranks_rank, int threads) : threads_total(std::max(threads, 1)), rank(ranks_rank) {
        MPI_Win_allocate(ranks_rank == 0 ? MPI_Aint(sizeof(uint64_t)) : 0, sizeof(uint64_t), MPI_INFO_NULL,
                         MPI_COMM_WORLD, &counter, &win);
        reset();
    }
    // Collective: the counter back to 0 for the next frame.
    void reset() {
        if (rank == 0) {
            MPI_Win_lock(MPI_LOCK_EXCLUSIVE, 0, 0, win);
            *counter = 0;
            MPI_Win_unlock(0, win);
        }
        exhausted = false;
        seconds = 0;
        MPI_Barrier(MPI_COMM_WORLD);
    }
    ~Pool() override { MPI_Win_free(&win); }

    // The same guided runs as the threaded pool: read the counter, then add a share of what
    // is left to it atomically. Another rank may move it in between; then the run is a
    // little longer than its share, never overlapping another (the add is atomic).
    bool take(uint64_t tiles, uint64_t row, int, uint64_t& first, uint64_t& count) override {
        std::lock_guard<std::mutex> lock(mu);
        if (exhausted) return false;
        const double t0 = now_s();
        const uint64_t zero = 0;
        uint64_t current = 0;
        MPI_Win_lock(MPI_LOCK_SHARED, 0, 0, win);
        MPI_Fetch_and_op(&zero, &current, MPI_UINT64_T, 0, 0, MPI_NO_OP, win);
        MPI_Win_flush(0, win);
        const uint64_t n = current >= tiles ? 1 : tile_run_length(tiles - current, row, uint64_t(threads_total));
        MPI_Fetch_and_op(&n, &first, MPI_UINT64_T, 0, 0, MPI_SUM, win);
        MPI_Win_unlock(0, win);
        seconds += now_s() - t0;
        if (first >= tiles) {
            exhausted = true;
            return false;
        }
        count = std::min(n, tiles - first);
        return true;
    }
};

Distributed::Distributed() {
    if (!launched_by_mpi()) return;
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided);
    started_ = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Distributed::~Distributed() {
    if (started_) MPI_Finalize();
}

bool Distributed::agree(bool ok, const std::string& message) {
    if (!active()) {
        if (!ok && !message.empty()) std::fprintf(stderr, "%s\n", message.c_str());
        return ok;
    }
    const int mine = ok ? INT_MAX : rank_;
    int lowest = INT_MAX;
    MPI_Allreduce(&mine, &lowest, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (lowest == INT_MAX) return true;
    if (lowest == rank_ && !message.empty()) {
        if (rank_ == 0)
            std::fprintf(stderr, "%s\n", message.c_str());
        else
            std::fprintf(stderr, "%s (rank %d)\n", message.c_str(), rank_);
    }
    return false;
}

bool Distributed::broadcast_file(const std::string& path, std::vector<uint8_t>& bytes, const std::string& tool) {
    std::string message;
    uint64_t size = 0;
    if (rank_ == 0) {
        auto r = io::read_file(path);
        if (r.ok()) {
            bytes = std::move(r).value();
            size = bytes.size();
        } else {
            message = tool + ": " + path + ": " + r.status().message();
        }
    }
    // Rank 0 alone can fail here: everyone learns it from the size broadcast.
    uint64_t header[2] = {message.empty() ? 1u : 0u, size};
    MPI_Bcast(header, 2, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    if (!header[0]) {
        if (rank_ == 0) std::fprintf(stderr, "%s\n", message.c_str());
        return false;
    }
    if (rank_ != 0) bytes.resize(header[1]);
    constexpr uint64_t kChunk = uint64_t(1) << 30;  // counts are ints
    for (uint64_t off = 0; off < header[1]; off += kChunk) {
        const int n = int(std::min(kChunk, header[1] - off));
        MPI_Bcast(bytes.data() + off, n, MPI_BYTE, 0, MPI_COMM_WORLD);
    }
    return true;
}

std::unique_ptr<TilePool> Distributed::make_pool(int threads_total) {
    auto p = std::make_unique<Pool>(rank_, threads_total);
    pool_ = p.get();
    return p;
}

void Distributed::reset_pool() {
    if (pool_) pool_->reset();
}

double Distributed::pool_seconds() const { return pool_ ? pool_->seconds : 0.0; }

void Distributed::gather_tiles(Image& image, uint32_t tile,
                               const std::vector<RenderStats::TileTime>& mine) {
    if (!active()) return;
    const uint32_t ntx = (image.width + tile - 1) / tile;
    auto rect = [&](uint64_t t, uint32_t& x0, uint32_t& y0, uint32_t& w, uint32_t& h) {
        x0 = uint32_t(t % ntx) * tile;
        y0 = uint32_t(t / ntx) * tile;
        w = std::min(tile, image.width - x0);
        h = std::min(tile, image.height - y0);
    };
    // Each rank sends its tile indices and their pixels, row by row, in that order.
    // The buffers live as long as this object: fresh pages each frame cost milliseconds
    // of faults on a VM, more than the transfer itself.
    std::vector<uint64_t>& ids = ids_;
    std::vector<float>& pixels = pixels_;
    ids.clear();
    pixels.clear();
    // Tiles whose pixels are all zero bits (empty space: most tiles of a CT image) go as
    // their index alone, flagged: rank 0's image starts out zero.
    constexpr uint64_t kEmpty = uint64_t(1) << 63;
    for (const auto& tt : mine) {
        if (rank_ == 0) continue;  // rank 0's tiles are in place already
        uint32_t x0, y0, w, h;
        rect(tt.tile, x0, y0, w, h);
        bool empty = true;
        for (uint32_t y = 0; y < h && empty; ++y) {
            const float* row = &image.rgba[(size_t(y0 + y) * image.width + x0) * 4];
            for (size_t i = 0; i < size_t(w) * 4 && empty; ++i) empty = std::bit_cast<uint32_t>(row[i]) == 0;
        }
        ids.push_back(empty ? tt.tile | kEmpty : tt.tile);
        if (empty) continue;
        for (uint32_t y = 0; y < h; ++y) {
            const float* row = &image.rgba[(size_t(y0 + y) * image.width + x0) * 4];
            pixels.insert(pixels.end(), row, row + size_t(w) * 4);
        }
    }
    const int nid = int(ids.size()), npx = int(pixels.size());
    std::vector<int> id_counts(static_cast<size_t>(size_)), px_counts(static_cast<size_t>(size_));
    MPI_Gather(&nid, 1, MPI_INT, id_counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    MPI_Gather(&npx, 1, MPI_INT, px_counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::vector<int> id_displ(static_cast<size_t>(size_), 0), px_displ(static_cast<size_t>(size_), 0);
    for (int r = 1; r < size_; ++r) {
        id_displ[size_t(r)] = id_displ[size_t(r) - 1] + id_counts[size_t(r) - 1];
        px_displ[size_t(r)] = px_displ[size_t(r) - 1] + px_counts[size_t(r) - 1];
    }
    std::vector<uint64_t>& all_ids = all_ids_;
    std::vector<float>& all_px = all_px_;
    if (rank_ == 0) {
        all_ids.resize(size_t(id_displ.back() + id_counts.back()));
        all_px.resize(size_t(px_displ.back() + px_counts.back()));
    }
    MPI_Gatherv(ids.data(), nid, MPI_UINT64_T, all_ids.data(), id_counts.data(), id_displ.data(), MPI_UINT64_T, 0,
                MPI_COMM_WORLD);
    MPI_Gatherv(pixels.data(), npx, MPI_FLOAT, all_px.data(), px_counts.data(), px_displ.data(), MPI_FLOAT, 0,
                MPI_COMM_WORLD);
    if (rank_ != 0) return;
    size_t at = 0;
    for (uint64_t t : all_ids) {
        if (t & kEmpty) continue;
        uint32_t x0, y0, w, h;
        rect(t, x0, y0, w, h);
        for (uint32_t y = 0; y < h; ++y) {
            std::memcpy(&image.rgba[(size_t(y0 + y) * image.width + x0) * 4], &all_px[at], size_t(w) * 4 * sizeof(float));
            at += size_t(w) * 4;
        }
    }
}

std::vector<double> Distributed::gather(double value) {
    std::vector<double> all(rank_ == 0 ? size_t(size_) : 0);
    if (!active()) return {value};
    MPI_Gather(&value, 1, MPI_DOUBLE, all.data(), 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
    return all;
}

int Distributed::sum(int value) {
    if (!active()) return value;
    int total = 0;
    MPI_Allreduce(&value, &total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    return total;
}

void Distributed::barrier() {
    if (active()) MPI_Barrier(MPI_COMM_WORLD);
}

#else  // one rank, no MPI

struct Distributed::Pool {};

Distributed::Distributed() {
    if (launched_by_mpi())
        std::fprintf(stderr, "wvol: started by an MPI launcher, but built without MPI (WVOL_WITH_MPI): "
                             "every process renders the whole image on its own\n");
}
Distributed::~Distributed() = default;
bool Distributed::agree(bool ok, const std::string& message) {
    if (!ok && !message.empty()) std::fprintf(stderr, "%s\n", message.c_str());
    return ok;
}
bool Distributed::broadcast_file(const std::string&, std::vector<uint8_t>&, const std::string&) { return false; }
std::unique_ptr<TilePool> Distributed::make_pool(int) { return nullptr; }
void Distributed::reset_pool() {}
double Distributed::pool_seconds() const { return 0; }
void Distributed::gather_tiles(Image&, uint32_t, const std::vector<RenderStats::TileTime>&) {}
std::vector<double> Distributed::gather(double value) { return {value}; }
int Distributed::sum(int value) { return value; }
void Distributed::barrier() {}

#endif

}  // namespace wvol::render
