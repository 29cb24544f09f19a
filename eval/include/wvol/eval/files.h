// wvol eval: where the engines' outputs go.
#pragma once

#include <string>

#include "wvol/status.h"

namespace wvol::eval {

// "dir" + "/" + name (no doubled slash; just `name` when dir is empty).
std::string join_path(const std::string& dir, const std::string& name);

bool path_exists(const std::string& path);
bool is_directory(const std::string& path);

// Creates `dir` and its parents when missing; kIo when it cannot, or when it is a file.
Status make_directory(const std::string& dir);

}  // namespace wvol::eval
