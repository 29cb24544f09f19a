// The pieces of the `wvol` Python module (module.cpp puts them together).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <string>

#include "wvol/wvol.h"

namespace wvol::python {

namespace py = pybind11;

// A Status that is not ok, on its way to Python: kInvalidArgument becomes ValueError, any
// other code wvol.Error (with `.code`, the code's stable name); `context` (a file name)
// starts the message.
struct StatusError {
    Status status;
    std::string context;
};
[[noreturn]] inline void raise(Status status, std::string context = "") {
    throw StatusError{std::move(status), std::move(context)};
}
template <class T>
T take(Result<T> result, const std::string& context = "") {
    if (!result.ok()) raise(result.status(), context);
    return std::move(result).value();
}
inline void check(const Status& status, const std::string& context = "") {
    if (!status.ok()) raise(status, context);
}

// An open file at one level of detail. Levels share the file's one CompressedVolume.
struct Volume {
    std::shared_ptr<const CompressedVolume> file;
    std::string path;
    int level = 0;
    int threads = 0;  // for slicing and np.asarray; 0: all cores
};

py::dtype dtype_of(VoxelType type);

void bind_errors(py::module_& m);
void bind_volume(py::module_& m);
void bind_encode(py::module_& m);
void bind_render(py::module_& m);

}  // namespace wvol::python
