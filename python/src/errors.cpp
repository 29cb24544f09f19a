// Library errors as Python exceptions (bindings.h, StatusError).
#include "bindings.h"

namespace wvol::python {

void bind_errors(py::module_& m) {
    // Created here, not in Python, so that the module raises it before __init__.py runs.
    static py::handle error_type = PyErr_NewExceptionWithDoc(
        "wvol.Error",
        "An error reading or writing a .wvol file; `.code` is the library's error name "
        "(e.g. 'checksum-mismatch', 'io', 'truncated').",
        PyExc_Exception, nullptr);
    m.attr("Error") = error_type;
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const StatusError& e) {
            const std::string text =
                e.context.empty() ? e.status.message() : e.context + ": " + e.status.message();
            if (e.status.code() == ErrorCode::kInvalidArgument) {
                PyErr_SetString(PyExc_ValueError, text.c_str());
                return;
            }
            py::object error = py::reinterpret_borrow<py::object>(error_type)(text);
            error.attr("code") = error_code_name(e.status.code());
            PyErr_SetObject(error_type.ptr(), error.ptr());
        }
    });
}

}  // namespace wvol::python
