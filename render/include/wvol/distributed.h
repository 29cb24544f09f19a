// wvol render: distributed rendering over MPI (the paper's scheme). The compressed volume
// is replicated on every rank, ranks take tiles from one dynamic pool (a TilePool for
// VolumeRenderer::render), and finished tiles go to rank 0. The same session serves the
// tools' encode over ranks (encode_group).
//
// Library wvol_render_mpi, apart from wvol_render so that the renderer needs no MPI. Built
// without WVOL_WITH_MPI, or in a process not started by mpirun/mpiexec, it is a one-rank
// stand-in and nothing here touches MPI.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wvol/render.h"
#include "wvol/wvol.h"

namespace wvol::render {

class Distributed {
public:
    // Starts MPI when the process was launched by an MPI launcher (and MPI is built in).
    Distributed();
    ~Distributed();  // MPI_Finalize
    Distributed(const Distributed&) = delete;
    Distributed& operator=(const Distributed&) = delete;

    bool active() const { return size_ > 1; }
    int rank() const { return rank_; }
    int size() const { return size_; }

    // True on every rank if `ok` holds on every rank. When not, the lowest failing rank's
    // `message` is printed once (by that rank) and every rank returns false.
    bool agree(bool ok, const std::string& message);

    // The file's bytes on every rank: rank 0 reads, then broadcasts (false on every rank,
    // with one message, if rank 0 cannot read it).
    bool broadcast_file(const std::string& path, std::vector<uint8_t>& bytes, const std::string& tool);

    // A tile pool shared by all ranks (a counter in an MPI window on rank 0, advanced with
    // MPI_Fetch_and_op); `threads_total` is the number of rendering threads over all ranks.
    // Time spent in it counts as communication.
    std::unique_ptr<TilePool> make_pool(int threads_total);
    // Collective: the pool made last starts again at tile 0 (for the next frame).
    void reset_pool();
    double pool_seconds() const;  // since the last reset

    // Copies the tiles other ranks rendered into rank 0's image (they are 0 in it).
    // Collective; rank 0's image is complete afterwards.
    void gather_tiles(Image& image, uint32_t tile, const std::vector<RenderStats::TileTime>& mine);

    // Per-rank numbers, gathered on rank 0 (empty elsewhere).
    std::vector<double> gather(double value);
    int sum(int value);
    void barrier();

    // The tools' other uses of the ranks (distributed_encode.cpp): the collectives of a
    // streaming encode over all ranks (wvol.h, EncodeGroup); rank 0's string on every
    // rank; and a failure the other ranks cannot learn of in time (they wait in a
    // collective): `message` printed by this rank, then the whole job ended with exit 1.
    std::unique_ptr<EncodeGroup> encode_group();
    std::string broadcast(const std::string& from_rank0);
    [[noreturn]] void abort(const std::string& message);

private:
    int rank_ = 0, size_ = 1;
    bool started_ = false;
    struct Pool;
    Pool* pool_ = nullptr;
    std::vector<uint64_t> ids_, all_ids_;  // gather_tiles' buffers, kept between frames
    std::vector<float> pixels_, all_px_;
};

}  // namespace wvol::render
