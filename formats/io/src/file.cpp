// Whole-file reads and crash-safe writes (temporary file, fsync, rename).
#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include "endian.h"
#include "wvol/volume_io.h"

namespace wvol::io {
namespace detail {

Status errno_status(const std::string& what, int err) {
    switch (err) {
        case ENOSPC:
            return Status(ErrorCode::kNoSpace, "no space left on device");
#ifdef EDQUOT
        case EDQUOT:
            return Status(ErrorCode::kNoSpace, "no space left on device (disk quota exceeded)");
#endif
        case EFBIG:
            return Status(ErrorCode::kNoSpace, "file size limit exceeded");
        default:
            return Status(ErrorCode::kIo, what + ": " + std::strerror(err));
    }
}

InputFile::~InputFile() {
    if (fd_ >= 0) ::close(fd_);
}

Status InputFile::open(const std::string& path, const std::string& what) {
    what_ = what;
    const std::string name = what.empty() ? "" : " " + what;
    int fd;
    do {
        fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    } while (fd < 0 && errno == EINTR);
    if (fd < 0) return errno_status("cannot open" + name, errno);
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        int err = errno;
        ::close(fd);
        return errno_status("cannot stat" + name, err);
    }
    if (S_ISDIR(st.st_mode)) {
        ::close(fd);
        return Status(ErrorCode::kIo, (what.empty() ? "" : what + " ") + "is a directory");
    }
    fd_ = fd;
    regular_ = S_ISREG(st.st_mode);
    size_ = regular_ ? uint64_t(st.st_size) : 0;
    return Status::Ok();
}

// Non-regular files (pipes) cannot seek: they are read sequentially and `offset` must
// continue where the previous read ended.
Result<size_t> InputFile::read_at(uint64_t offset, void* buf, size_t n) {
    auto* p = static_cast<uint8_t*>(buf);
    size_t done = 0;
    while (done < n) {
        // Linux transfers at most ~2 GiB per call; keep chunks well below that.
        const size_t chunk = std::min<size_t>(n - done, size_t(1) << 30);
        ssize_t got = regular_ ? ::pread(fd_, p + done, chunk, off_t(offset + done))
                               : ::read(fd_, p + done, chunk);
        if (got < 0) {
            if (errno == EINTR) continue;
            return errno_status(what_.empty() ? "read failed" : "cannot read " + what_, errno);
        }
        if (got == 0) break;
        done += size_t(got);
    }
    return done;
}

}  // namespace detail

Result<std::vector<uint8_t>> read_file(const std::string& path, uint64_t max_bytes) {
    detail::InputFile file;
    WVOL_RETURN_IF_ERROR(file.open(path));
    auto too_large = [&](uint64_t n) {
        return Status(ErrorCode::kTooLarge, "file has " + std::to_string(n) +
                                                " bytes, more than the limit of " +
                                                std::to_string(max_bytes));
    };
    try {
        std::vector<uint8_t> out;
        if (file.regular()) {
            if (file.size() > max_bytes) return too_large(file.size());
            out.resize(size_t(file.size()));
            auto got = file.read_at(0, out.data(), out.size());
            if (!got.ok()) return got.status();
            out.resize(*got);  // the file shrank while we read it
            return out;
        }
        // Pipes and devices report no size: grow until end of file.
        size_t used = 0;
        for (;;) {
            if (used == out.size()) out.resize(std::max<size_t>(out.size() * 2, 1 << 16));
            auto got = file.read_at(used, out.data() + used, out.size() - used);
            if (!got.ok()) return got.status();
            used += *got;
            if (used > max_bytes) return too_large(used);
            if (used < out.size()) break;
        }
        out.resize(used);
        return out;
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate memory to read the file");
    }
}

namespace {

Status already_exists() {
    return Status(ErrorCode::kIo, "already exists (use -f to overwrite)");
}

bool path_exists(const std::string& path) {
    struct stat st {};
    return ::lstat(path.c_str(), &st) == 0;  // a dangling symlink counts as existing
}

// Moves `temp` to `path` only if nothing is there; the check and the move are one
// step where the filesystem allows it, so a file created meanwhile is never replaced.
Status rename_noreplace(const std::string& temp, const std::string& path) {
    int err = 0;
#ifdef RENAME_NOREPLACE
    if (::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE) == 0) {
        return Status::Ok();
    }
    err = errno;
    if (err == EEXIST) return already_exists();
    if (err != EINVAL && err != ENOSYS && err != EOPNOTSUPP) {
        return detail::errno_status("cannot rename the temporary file into place", err);
    }
#endif
    if (::link(temp.c_str(), path.c_str()) == 0) {
        ::unlink(temp.c_str());
        return Status::Ok();
    }
    err = errno;
    if (err == EEXIST) return already_exists();
    if (err != EPERM && err != EOPNOTSUPP && err != ENOSYS && err != EMLINK) {
        return detail::errno_status("cannot link the temporary file into place", err);
    }
    // No hard links here (e.g. FAT): check, then rename; a narrow race remains.
    if (path_exists(path)) return already_exists();
    if (::rename(temp.c_str(), path.c_str()) != 0) {
        return detail::errno_status("cannot rename the temporary file into place", errno);
    }
    return Status::Ok();
}

// Makes the rename itself durable. Best effort: the new file is already in place, and
// some filesystems refuse fsync on directories.
void sync_directory_of(const std::string& path) {
    const size_t slash = path.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : path.substr(0, slash + 1);
    int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) return;
    ::fsync(fd);
    ::close(fd);
}

// Removes the temporaries that earlier processes, since killed (SIGKILL, power loss),
// left for this same output: names `stem` + PID + "." + N whose PID no longer runs.
// Another output's temporaries, and live writers', are never touched.
void remove_stale_temporaries(const std::string& dir, const std::string& stem_name) {
    DIR* d = ::opendir(dir.empty() ? "." : dir.c_str());
    if (!d) return;
    while (const dirent* e = ::readdir(d)) {
        const char* name = e->d_name;
        if (std::strncmp(name, stem_name.c_str(), stem_name.size()) != 0) continue;
        const char* p = name + stem_name.size();
        char* end = nullptr;
        errno = 0;
        const long pid = std::strtol(p, &end, 10);
        if (errno || end == p || *end != '.' || pid <= 0 || pid == long(::getpid())) continue;
        const char* counter = end + 1;
        if (!*counter || std::strspn(counter, "0123456789") != std::strlen(counter)) continue;
        if (::kill(pid_t(pid), 0) == 0 || errno != ESRCH) continue;  // alive, or not ours to judge
        ::unlink((dir + name).c_str());
    }
    ::closedir(d);
}

}  // namespace

AtomicFile::~AtomicFile() { abandon(); }

Status AtomicFile::open(const std::string& path, const WriteOptions& options) {
    abandon();
    if (path.empty()) return Status(ErrorCode::kInvalidArgument, "empty output path");
    const size_t slash = path.rfind('/');
    const std::string prefix = slash == std::string::npos ? "" : path.substr(0, slash + 1);
    std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
    if (base.empty() || base == "." || base == "..") {
        return Status(ErrorCode::kInvalidArgument, "output path names a directory");
    }
    if (!options.overwrite && path_exists(path)) return already_exists();
    // Leave room for the suffix within NAME_MAX (255).
    if (base.size() > 200) base.resize(200);

    static std::atomic<unsigned> counter{0};
    remove_stale_temporaries(prefix, "." + base + ".tmp.");
    const std::string stem = prefix + "." + base + ".tmp." + std::to_string(::getpid()) + ".";
    for (int attempt = 0; attempt < 1000; ++attempt) {
        std::string temp = stem + std::to_string(counter.fetch_add(1));
        int fd = ::open(temp.c_str(), O_CREAT | O_EXCL | O_WRONLY | O_CLOEXEC, 0644);
        if (fd >= 0) {
            path_ = path;
            temp_path_ = std::move(temp);
            fd_ = fd;
            overwrite_ = options.overwrite;
            return Status::Ok();
        }
        // A leftover from an earlier process with our pid: take the next name.
        if (errno != EEXIST && errno != EINTR) {
            return detail::errno_status("cannot create a temporary file in its directory",
                                        errno);
        }
    }
    return Status(ErrorCode::kIo, "cannot find a free temporary file name");
}

Status AtomicFile::write(const void* bytes, size_t size) {
    if (fd_ < 0) return Status(ErrorCode::kInvalidArgument, "write to an output that is not open");
    const auto* p = static_cast<const uint8_t*>(bytes);
    while (size > 0) {
        const size_t chunk = std::min<size_t>(size, size_t(1) << 30);
        ssize_t n = ::write(fd_, p, chunk);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            int err = n < 0 ? errno : EIO;
            abandon();  // free the space at once; the caller gets the reason
            return detail::errno_status("write failed", err);
        }
        p += n;
        size -= size_t(n);
    }
    return Status::Ok();
}

Status AtomicFile::write_at(uint64_t offset, const void* bytes, size_t size) {
    if (fd_ < 0) return Status(ErrorCode::kInvalidArgument, "write to an output that is not open");
    const auto* p = static_cast<const uint8_t*>(bytes);
    while (size > 0) {
        const size_t chunk = std::min<size_t>(size, size_t(1) << 30);
        ssize_t n = ::pwrite(fd_, p, chunk, off_t(offset));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            int err = n < 0 ? errno : EIO;
            abandon();
            return detail::errno_status("write failed", err);
        }
        p += n;
        offset += uint64_t(n);
        size -= size_t(n);
    }
    return Status::Ok();
}

Status AtomicFile::commit() {
    if (fd_ < 0) return Status(ErrorCode::kInvalidArgument, "commit of an output that is not open");
    // Delayed allocation can report ENOSPC only here, so fsync errors are real errors.
    while (::fsync(fd_) != 0) {
        if (errno == EINTR) continue;
        int err = errno;
        abandon();
        return detail::errno_status("fsync failed", err);
    }
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0 && errno != EINTR) {
        int err = errno;
        abandon();
        return detail::errno_status("close failed", err);
    }
    Status st = Status::Ok();
    if (overwrite_) {
        if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
            st = detail::errno_status("cannot rename the temporary file into place", errno);
        }
    } else {
        st = rename_noreplace(temp_path_, path_);
    }
    if (!st.ok()) {
        abandon();
        return st;
    }
    temp_path_.clear();
    sync_directory_of(path_);
    return Status::Ok();
}

void AtomicFile::abandon() {
    if (fd_ >= 0) {
        ::close(fd_);
        fd_ = -1;
    }
    if (!temp_path_.empty()) {
        ::unlink(temp_path_.c_str());
        temp_path_.clear();
    }
}

Status write_file_atomic(const std::string& path, const void* bytes, size_t size,
                         const WriteOptions& options) {
    AtomicFile file;
    WVOL_RETURN_IF_ERROR(file.open(path, options));
    WVOL_RETURN_IF_ERROR(file.write(bytes, size));
    return file.commit();  // on failure the destructor removes the temporary
}

}  // namespace wvol::io
