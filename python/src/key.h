// numpy's basic indexing, turned into a Selection (selection.h).
#pragma once

#include <cstdint>

#include "bindings.h"
#include "selection.h"

namespace wvol::python {

// `key` as numpy reads it on a 3-D array of `shape` (z, y, x): integers (negative from
// the end; an integer removes its axis), slices with any step, one Ellipsis, and at most
// one 1-D sequence of integers (numpy's integer-array indexing, which with one array is
// the same as picking along that axis). Raises IndexError as numpy does: too many
// indices, out of bounds, None, booleans.
Selection parse_key(py::handle key, const uint32_t shape[3]);

}  // namespace wvol::python
