// wvol eval: how figures are written, in tables, CSV, JSON and the tools' text. Every
// number the tools and engines print goes through these, so one figure reads the same
// everywhere.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "wvol/types.h"

namespace wvol::eval {

// printf into a string.
std::string strf(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

// `v` by the printf format `f` (one double conversion); non-finite as "nan", "inf", "-inf".
std::string format_number(double v, const char* f = "%g");

// A table cell: "-" for NaN (not measured), otherwise format_number.
std::string format_cell(double v, const char* f);

// The reports' figures: four significant digits unless told otherwise.
inline std::string figure(double v, const char* f = "%.4g") { return format_number(v, f); }

// A table cell of dB or ratios: two decimals, "-" when not measured.
inline std::string cell2(double v) { return format_cell(v, "%.2f"); }

// 1234567 -> "1,234,567".
std::string with_commas(uint64_t v);

// "128.45 MB" style sizes (decimal units, as zstd prints).
std::string human_bytes(double bytes);

// "256x256x113 i16".
std::string volume_shape(const Dims& dims, VoxelType type);

// JSON has no infinity: non-finite numbers become the strings "inf", "-inf", "nan".
nlohmann::json json_number(double v);

}  // namespace wvol::eval
