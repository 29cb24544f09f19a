// Reading a numpy-style selection from a compressed volume, decoding only the cells it
// covers. No Python here: the caller parses the key, releases the GIL, and calls read().
#pragma once

#include <cstdint>
#include <vector>

#include "wvol/wvol.h"

namespace wvol::python {

// The indices one axis selects, in output order (a slice's, reversed for a negative step;
// a list's as given, repeats allowed); `drop` for an integer index, which removes the axis.
struct AxisSelection {
    std::vector<uint32_t> index;
    bool drop = false;
};

// A selection over the volume's axes in numpy order: [0] is z, [1] y, [2] x.
struct Selection {
    AxisSelection axis[3];
    // The axis an index array picks along (-1: none). numpy puts that axis of the result
    // first when integers stand apart from it, with a slice between (a[2, :, [0, 1]]).
    int array_axis = -1;
    uint64_t count() const {
        return uint64_t(axis[0].index.size()) * axis[1].index.size() * axis[2].index.size();
    }
    // Where the array's axis goes in the result: its place among the kept axes, or 0.
    int array_result_axis() const;
    // Every axis one ascending run with step 1: a box the codec decodes straight into the output.
    bool is_box() const;
};

// 0 (all cores) as a count.
int resolve_threads(int threads);

// Decodes the selected values at `level` into `out` (count() values of the volume's type,
// z slowest, x fastest). Indices must be inside dims_at_level(level). A box goes to the
// codec's region() whole, on `threads` threads; any other selection is cut into runs of
// consecutive cells per axis, pieces no larger than a block along z and y, each decoded
// by region() once and copied out, the pieces shared among the threads. So a strided or
// listed selection decodes only the cells holding selected values, each cell once.
Status read_selection(const CompressedVolume& volume, int level, const Selection& selection, void* out,
                      int threads);

}  // namespace wvol::python
