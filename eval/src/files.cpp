#include "wvol/eval/files.h"

#include <sys/stat.h>

#include <filesystem>

namespace wvol::eval {

std::string join_path(const std::string& dir, const std::string& name) {
    if (dir.empty()) return name;
    return dir.back() == '/' ? dir + name : dir + "/" + name;
}

bool path_exists(const std::string& path) {
    struct stat st;
    return ::stat(path.c_str(), &st) == 0;
}

bool is_directory(const std::string& path) {
    struct stat st;
    return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

Status make_directory(const std::string& dir) {
    std::error_code ec;
    if (std::filesystem::is_directory(dir, ec)) return Status::Ok();
    std::filesystem::create_directories(dir, ec);
    if (ec) return Status(ErrorCode::kIo, "cannot create the directory: " + ec.message());
    if (!std::filesystem::is_directory(dir, ec)) return Status(ErrorCode::kIo, "is not a directory");
    return Status::Ok();
}

}  // namespace wvol::eval
