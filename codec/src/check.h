// One validity check per line, as zstd's RETURN_ERROR_IF (lib/common/error_private.h):
//
//   WVOL_CORRUPT_IF(c.offset != at, "chunk ", ci, " is not where the table says");
//
// The message is built from its pieces only when the check fails, so a check costs its
// comparison alone on the way through a valid file.
#pragma once

#include <string>
#include <string_view>
#include <type_traits>

#include "wvol/status.h"

namespace wvol::detail {

inline void append_piece(std::string& out, std::string_view text) { out += text; }

// Integers, written in decimal exactly as std::to_string writes them (uint8_t as a number);
// bool and char are left out, as a piece of either is more likely a slip than meant.
template <class T>
concept Number = std::is_integral_v<T> && !std::is_same_v<T, bool> && !std::is_same_v<T, char>;

template <Number T>
void append_piece(std::string& out, T value) {
    out += std::to_string(value);
}

template <class... Pieces>
std::string message(const Pieces&... pieces) {
    std::string out;
    (append_piece(out, pieces), ...);
    return out;
}

}  // namespace wvol::detail

// Returns Status(code, message(pieces...)) from the enclosing function when `cond` holds.
#define WVOL_ERROR_IF(cond, code, ...)                                                 \
    do {                                                                               \
        if (cond) return ::wvol::Status((code), ::wvol::detail::message(__VA_ARGS__)); \
    } while (0)

#define WVOL_CORRUPT_IF(cond, ...) WVOL_ERROR_IF(cond, ::wvol::ErrorCode::kCorrupt, __VA_ARGS__)
