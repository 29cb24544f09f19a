#include "tile_pool.h"

#include <algorithm>
#include <vector>

namespace wvol::render {

std::vector<uint32_t> tile_order(uint32_t tiles_x, uint32_t tiles_y) {
    // The Hilbert curve over the enclosing power-of-two square, cells outside left out:
    // consecutive cells stay neighbours, so a run of them is a compact patch.
    uint32_t side = 1;
    while (side < std::max(tiles_x, tiles_y)) side *= 2;
    std::vector<uint32_t> order;
    order.reserve(size_t(tiles_x) * tiles_y);
    for (uint64_t d = 0; d < uint64_t(side) * side; ++d) {
        uint32_t x = 0, y = 0;
        uint64_t t = d;
        for (uint32_t s = 1; s < side; s *= 2) {
            const uint32_t rx = uint32_t(1 & (t / 2)), ry = uint32_t(1 & (t ^ rx));
            if (ry == 0) {
                if (rx == 1) {
                    x = s - 1 - x;
                    y = s - 1 - y;
                }
                std::swap(x, y);
            }
            x += s * rx;
            y += s * ry;
            t /= 4;
        }
        if (x < tiles_x && y < tiles_y) order.push_back(y * tiles_x + x);
    }
    return order;
}

uint64_t tile_run_length(uint64_t left, uint64_t row, uint64_t workers) {
    const uint64_t share = left / (4 * std::max<uint64_t>(workers, 1));
    return std::clamp<uint64_t>(share, 1, std::max<uint64_t>(2 * row, 1));
}

namespace detail {

bool LocalPool::take(uint64_t tiles, uint64_t row, int workers, uint64_t& first, uint64_t& count) {
    first = next_.load(std::memory_order_relaxed);
    do {
        if (first >= tiles) return false;
        count = tile_run_length(tiles - first, row, uint64_t(std::max(workers, 1)));
    } while (!next_.compare_exchange_weak(first, first + count, std::memory_order_relaxed));
    return true;
}

}  // namespace detail
}  // namespace wvol::render
