// What the transfer-function files share (internal to wvol_render): the messages that
// name a preset and its bad values, and the checks of what a file holds.
#pragma once

#include <cmath>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "vtk_curve.h"
#include "wvol/render.h"
#include "wvol/status.h"

namespace wvol::render::detail {

inline constexpr size_t kMaxPoints = 65536;  // per function, as read

inline Status invalid(std::string message) { return Status(ErrorCode::kInvalidArgument, std::move(message)); }
// 9 significant digits.
std::string num(double v);
std::string quoted(const std::string& s);
// "preset 'name'", or "preset 3" (1-based) for one without a name.
std::string label(const std::string& name, size_t index);
// "no preset named 'x' (the file holds: a, b, c)".
Status not_found(const std::string& name, const std::vector<std::string>& names);
inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

// Checks nodes read from a file; `where` names the preset and field.
template <size_t K>
Status check_nodes(const std::vector<Node<K>>& nodes, const std::string& where, const char* value_name) {
    if (nodes.empty()) return Status::Corrupt(where + ": no points");
    for (size_t i = 0; i < nodes.size(); ++i) {
        const Node<K>& n = nodes[i];
        const std::string at = where + ": point " + std::to_string(i + 1) + " (x = " + num(n.x) + ")";
        if (!std::isfinite(n.x))
            return Status::Corrupt(where + ": point " + std::to_string(i + 1) + ": x is not finite");
        for (double y : n.y) {
            if (!std::isfinite(y)) return Status::Corrupt(at + ": " + value_name + " is not finite");
            if (y < 0 || y > 1)
                return Status::Corrupt(at + ": " + value_name + " " + num(y) + " is outside [0, 1]");
        }
        if (!std::isfinite(n.midpoint) || n.midpoint < 0 || n.midpoint > 1) {
            return Status::Corrupt(at + ": midpoint " + num(n.midpoint) + " is outside [0, 1]");
        }
        if (!std::isfinite(n.sharpness) || n.sharpness < 0 || n.sharpness > 1) {
            return Status::Corrupt(at + ": sharpness " + num(n.sharpness) + " is outside [0, 1]");
        }
        if (i > 0 && n.x < nodes[i - 1].x) {
            return Status::Corrupt(where + ": points are not sorted by x (point " + std::to_string(i + 1) +
                                   " at " + num(n.x) + " follows " + num(nodes[i - 1].x) + ")");
        }
    }
    return Status::Ok();
}

// The checks of validate_transfer_function(), messages without the name.
Status check_transfer_function(const TransferFunction& tf);
// The last check of both readers (it catches shading terms out of range).
Result<TransferFunction> finish(TransferFunction tf, const std::string& where);

// The readers, on a file's whole text; `name` as for load_transfer_function().
Result<TransferFunction> load_paraview(std::string_view text, const std::string& name);
Result<TransferFunction> load_slicer(std::string_view text, const std::string& name);
// The reader the text's first character (past a UTF-8 byte order mark and white space)
// names, without parse_transfer_function()'s limits on the size: load_transfer_function()
// has its own for files.
Result<TransferFunction> parse_any(std::string_view text, const std::string& name);

}  // namespace wvol::render::detail
