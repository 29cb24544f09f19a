// A transfer function from text: the format told by its first character, and the limits
// for text nobody vetted (a file dropped into a viewer).
#include <cstdio>
#include <string>
#include <string_view>

#include "tf_util.h"
#include "wvol/render.h"

namespace wvol::render {
namespace detail {

Result<TransferFunction> parse_any(std::string_view s, const std::string& name) {
    size_t i = 0;
    if (s.substr(0, 3) == "\xEF\xBB\xBF") i = 3;  // UTF-8 byte order mark
    while (i < s.size() && is_space(s[i])) ++i;
    if (i == s.size()) return Status::Corrupt("the transfer function is empty (nothing but white space)");
    if (s[i] == '<') return load_slicer(s, name);
    if (s[i] == '[' || s[i] == '{') return load_paraview(s, name);
    const unsigned char c = static_cast<unsigned char>(s[i]);
    char shown[16];
    if (c >= 0x20 && c < 0x7f) {
        std::snprintf(shown, sizeof shown, "'%c'", c);
    } else {
        std::snprintf(shown, sizeof shown, "byte 0x%02x", c);
    }
    return Status::Corrupt(
        std::string("not a ParaView JSON preset nor a 3D Slicer presets.xml (it starts with ") + shown + ")");
}

}  // namespace detail

Result<TransferFunction> parse_transfer_function(std::string_view text, const std::string& name) {
    // Presets are kilobytes; the cap bounds what the parsers build from a stranger's bytes.
    constexpr size_t kMaxTextBytes = size_t(1) << 20;
    if (text.empty()) return detail::invalid("transfer function text is empty");
    if (text.size() > kMaxTextBytes)
        return detail::invalid("transfer function text is " + std::to_string(text.size()) +
                               " bytes, more than the 1 MiB a preset may be");
    return detail::parse_any(text, name);
}

}  // namespace wvol::render
