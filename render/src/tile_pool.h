// The threads' own tile pool (internal to wvol_render); tile_order() and
// tile_run_length() (wvol/render.h) are the order and the runs every pool hands out.
#pragma once

#include <atomic>
#include <cstdint>

#include "wvol/render.h"

namespace wvol::render::detail {

// Guided self-scheduling: a thread takes a run of consecutive tiles (tile_run_length) that
// shrinks to one tile at the end. Single tiles handed out in turn would make every thread
// decode every block; the shrinking runs still balance the load.
class LocalPool final : public TilePool {
public:
    bool take(uint64_t tiles, uint64_t row, int workers, uint64_t& first, uint64_t& count) override;

private:
    std::atomic<uint64_t> next_{0};
};

}  // namespace wvol::render::detail
