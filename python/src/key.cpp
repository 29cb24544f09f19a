// numpy's indexing rules for the keys a Volume takes (key.h).
#include "key.h"

#include <numeric>
#include <string>

namespace wvol::python {
namespace {

[[noreturn]] void index_error(const std::string& message) {
    throw py::index_error(message);
}

uint32_t checked_index(Py_ssize_t i, uint32_t n, int axis) {
    const Py_ssize_t at = i < 0 ? i + Py_ssize_t(n) : i;
    if (at < 0 || at >= Py_ssize_t(n))
        index_error("index " + std::to_string(i) + " is out of bounds for axis " + std::to_string(axis) +
                    " with size " + std::to_string(n));
    return uint32_t(at);
}

bool is_integer(py::handle item) {
    return PyIndex_Check(item.ptr()) && !PyBool_Check(item.ptr()) &&
           !(py::isinstance<py::array>(item) && py::reinterpret_borrow<py::array>(item).ndim() > 0);
}

AxisSelection from_slice(py::handle item, uint32_t n) {
    Py_ssize_t start = 0, stop = 0, step = 0, length = 0;
    if (PySlice_GetIndicesEx(item.ptr(), Py_ssize_t(n), &start, &stop, &step, &length) != 0)
        throw py::error_already_set();
    AxisSelection a;
    a.index.resize(size_t(length));
    for (Py_ssize_t k = 0; k < length; ++k) a.index[size_t(k)] = uint32_t(start + k * step);
    return a;
}

AxisSelection from_sequence(py::handle item, uint32_t n, int axis) {
    py::array array = py::module_::import("numpy").attr("asarray")(item);
    if (array.dtype().kind() == 'b')
        index_error("boolean masks are not supported by wvol.Volume; use np.asarray(v)[mask]");
    if (array.ndim() != 1)
        index_error("an index array must be 1-D (got " + std::to_string(array.ndim()) + "-D)");
    if (array.size() > 0 && array.dtype().kind() != 'i' && array.dtype().kind() != 'u')
        index_error("arrays used as indices must be of integer type");
    auto values = py::array_t<int64_t, py::array::forcecast>::ensure(array);
    if (!values) throw py::error_already_set();
    AxisSelection a;
    a.index.reserve(size_t(values.size()));
    for (py::ssize_t k = 0; k < values.size(); ++k) a.index.push_back(checked_index(values.at(k), n, axis));
    return a;
}

}  // namespace

Selection parse_key(py::handle key, const uint32_t shape[3]) {
    py::tuple items = py::isinstance<py::tuple>(key) ? py::reinterpret_borrow<py::tuple>(key) : py::make_tuple(key);
    // Where an Ellipsis stands, as many full slices as the other items leave.
    int ellipsis = -1, used = 0;
    for (size_t i = 0; i < items.size(); ++i) {
        if (items[i].ptr() == Py_Ellipsis) {
            if (ellipsis >= 0) index_error("an index can only have a single ellipsis ('...')");
            ellipsis = int(i);
        } else if (items[i].is_none()) {
            index_error("wvol.Volume does not take np.newaxis (None); add the axis to the result");
        } else {
            ++used;
        }
    }
    if (used > 3)
        index_error("too many indices for array: array is 3-dimensional, but " + std::to_string(used) +
                    " were indexed");
    Selection sel;
    int axis = 0, arrays = 0;
    auto full = [&](int a) {
        sel.axis[a].index.resize(shape[a]);
        std::iota(sel.axis[a].index.begin(), sel.axis[a].index.end(), 0u);
    };
    for (size_t i = 0; i < items.size(); ++i) {
        py::handle item = items[i];
        if (int(i) == ellipsis) {
            for (int k = 0; k < 3 - used; ++k) full(axis++);
        } else if (PySlice_Check(item.ptr())) {
            sel.axis[axis] = from_slice(item, shape[axis]);
            ++axis;
        } else if (PyBool_Check(item.ptr())) {
            index_error("boolean indices are not supported by wvol.Volume");
        } else if (is_integer(item)) {
            const Py_ssize_t i_value = PyNumber_AsSsize_t(item.ptr(), PyExc_IndexError);
            if (i_value == -1 && PyErr_Occurred()) throw py::error_already_set();
            sel.axis[axis].index = {checked_index(i_value, shape[axis], axis)};
            sel.axis[axis].drop = true;
            ++axis;
        } else if ((py::isinstance<py::sequence>(item) && !py::isinstance<py::str>(item)) ||
                   py::isinstance<py::array>(item)) {
            if (++arrays > 1)
                index_error("wvol.Volume takes at most one index array; index the result for more");
            sel.axis[axis] = from_sequence(item, shape[axis], axis);
            sel.array_axis = axis;
            ++axis;
        } else {
            index_error("only integers, slices (`:`), ellipsis (`...`) and integer arrays are valid indices");
        }
    }
    while (axis < 3) full(axis++);
    return sel;
}

}  // namespace wvol::python
