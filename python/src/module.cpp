// The compiled half of the `wvol` Python package (python/wvol/__init__.py is the other).
#include "bindings.h"

PYBIND11_MODULE(_wvol, m) {
    m.doc() = "wvol: wavelet-compressed volumes with random access (the compiled core; use `import wvol`)";
    m.attr("format_version") = pybind11::make_tuple(wvol::kFormatMajor, wvol::kFormatMinor);
    wvol::python::bind_errors(m);
    wvol::python::bind_volume(m);
    wvol::python::bind_encode(m);
    wvol::python::bind_render(m);
}
