// DICOM series reading through GDCM: a directory of single-frame slices (or one slice file
// given alone), grouped by SeriesInstanceUID, sorted by position along the slice normal,
// rescaled to modality units.
//
// The parts, in the order a read goes through them:
//   dicom_structure  the Part 10 magic, and the element structure walk every file passes
//                    before GDCM sees it
//   dicom_slice      a file's attributes, parsed here from the values GDCM reads
//   dicom_arrange    the series' grid and geometry, and the warnings about its gaps
//   dicom_pixels     native and RLE pixel data, decoded here
//   dicom_gdcm       the other compressed syntaxes, decoded by GDCM in a child process
// This file lists the directory, chooses the series and rescales the stored values.
#include "dicom_structure.h"
#include "voxel_data.h"
#include "wvol/volume_io.h"

namespace wvol::io {

// Format detection needs no GDCM: without it a DICOM file is refused as such.
bool is_dicom_file(const std::string& path) {
    detail::InputFile in;
    if (!in.open(path).ok() || !in.regular()) return false;
    auto part10 = detail::dicom::has_part10_magic(in);
    return part10.ok() && *part10;
}

}  // namespace wvol::io

#ifdef WVOL_WITH_GDCM

#include <gdcmTrace.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "dicom_arrange.h"
#include "dicom_pixels.h"
#include "dicom_slice.h"
#include "text.h"

namespace wvol::io {
namespace {

namespace fs = std::filesystem;
using namespace detail::dicom;

// Skipped files are listed one by one up to this count, then summed up.
constexpr size_t kMaxSkipWarnings = 10;

using SeriesMap = std::map<std::string, std::vector<Slice>>;

// Name order only makes the warnings and the choice among equal keys repeatable.
Result<std::vector<std::string>> sorted_names(const std::string& directory) {
    std::error_code ec;
    std::vector<std::string> names;
    fs::directory_iterator it(directory, ec);
    if (ec) return detail::errno_status("cannot list the DICOM directory", ec.value());
    for (; it != fs::directory_iterator(); it.increment(ec)) {
        if (ec) return detail::errno_status("cannot list the DICOM directory", ec.value());
        names.push_back(it->path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
}

// Every image slice in the directory by series; other files are skipped with a warning.
Result<SeriesMap> scan_directory(const std::string& directory, DicomReport& report) {
    auto names = sorted_names(directory);
    if (!names.ok()) return names.status();
    SeriesMap series;
    size_t skipped = 0;
    std::string first_skip;
    auto skip = [&](const std::string& name, const std::string& why) {
        ++skipped;
        if (first_skip.empty()) first_skip = name + ": " + why;
        if (skipped <= kMaxSkipWarnings) report.warnings.push_back("skipped " + name + ": " + why);
    };
    std::error_code ec;
    for (const std::string& name : *names) {
        const std::string path = (fs::path(directory) / name).string();
        if (!fs::is_regular_file(path, ec)) {
            skip(name, fs::is_directory(path, ec) ? "a subdirectory (not searched)" : "not a regular file");
            continue;
        }
        std::string reason;
        auto slice = guarded(name, [&] { return scan_file(path, name, reason); });
        if (!slice.ok()) return slice.status();
        if (!*slice) {
            skip(name, reason);
            continue;
        }
        series[(*slice)->series_uid].push_back(std::move(**slice));
    }
    if (skipped > kMaxSkipWarnings) {
        report.warnings.push_back("skipped " + std::to_string(skipped - kMaxSkipWarnings) +
                                  " more files that are not DICOM image slices");
    }
    if (series.empty()) {
        return Status::Corrupt("no DICOM image slices in the directory" +
                               (first_skip.empty()
                                    ? std::string(" (it is empty)")
                                    : " (" + std::to_string(skipped) + (skipped == 1 ? " file" : " files") +
                                          " skipped; " + first_skip + ")"));
    }
    return series;
}

// A slice file given alone: a series of one, when it is an image.
Result<SeriesMap> scan_one_file(const std::string& path) {
    const std::string name = fs::path(path).filename().string();
    std::string reason;
    auto slice = guarded(name, [&] { return scan_file(path, name, reason); });
    if (!slice.ok()) return slice.status();
    if (!*slice) {
        return Status(ErrorCode::kInvalidArgument,
                      "not a DICOM image slice (" + reason +
                          "): a DICOM series is read from the directory of its slices");
    }
    SeriesMap series;
    series[(*slice)->series_uid].push_back(std::move(**slice));
    return series;
}

std::string series_name(const std::string& uid) {
    return uid.empty() ? std::string("(no SeriesInstanceUID)") : uid;
}

// "1.2.3 (40 slices, "CT HEAD"), 1.2.4 (1 slice)"
std::string series_listing(const SeriesMap& series) {
    std::string out;
    for (const auto& [uid, slices] : series) {
        if (!out.empty()) out += ", ";
        out += series_name(uid) + " (" + std::to_string(slices.size()) +
               (slices.size() == 1 ? " slice" : " slices");
        if (!slices.front().series_description.empty())
            out += ", " + detail::quote(slices.front().series_description);
        out += ")";
    }
    return out;
}

// The series options.series_uid names, else the only one; `where` is "directory" or "file".
Result<std::vector<Slice>*> choose_series(SeriesMap& series, const DicomOptions& options, const char* where) {
    if (!options.series_uid.empty()) {
        auto found = series.find(options.series_uid);
        if (found == series.end()) {
            return Status(ErrorCode::kInvalidArgument, "no series " + options.series_uid + " in the " +
                                                           where + "; it holds " + series_listing(series));
        }
        return &found->second;
    }
    if (series.size() > 1) {
        return Status(ErrorCode::kInvalidArgument, "the directory holds " + std::to_string(series.size()) +
                                                       " series: " + series_listing(series) +
                                                       "; choose one with --series UID");
    }
    return &series.begin()->second;
}

bool integral(double d) {
    return std::floor(d) == d && std::fabs(d) < 2147483648.0;
}

// Slice s's stored values into `stage` (a slice of 16-bit words, `buffer` its scratch);
// whether its rescaled values fit i16 (integral slope and intercept, values in range).
Result<bool> decode_one(const Slice& s, std::vector<char>& buffer, uint16_t* stage) {
    auto range = guarded(s.file, [&] { return decode_slice(s, buffer, stage); });
    if (!range.ok()) return range.status();
    const double a = s.slope * range->first + s.intercept;
    const double b = s.slope * range->second + s.intercept;
    const double lo = std::min(a, b), hi = std::max(a, b);
    if (!(lo >= -FLT_MAX && hi <= FLT_MAX)) {
        return Status::Corrupt("slice file " + s.file + ": RescaleSlope " + number(s.slope) +
                               " and RescaleIntercept " + number(s.intercept) +
                               " take values beyond the float range");
    }
    return integral(s.slope) && integral(s.intercept) && lo >= -32768 && hi <= 32767;
}

Status slice_buffer(const Slice& first, std::vector<char>& buffer) {
    try {
        buffer.resize(size_t(first.columns) * first.rows * (first.pixels.bits_allocated / 8));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "cannot allocate a slice buffer");
    }
    return Status::Ok();
}

// Decodes every slice's stored values into `stage`, slice k at k * stride words (stride 0:
// each over the last, to look at them only); returns whether the rescaled values all fit i16.
Result<bool> decode_slices(const std::vector<Slice>& slices, uint16_t* stage, size_t stride) {
    std::vector<char> buffer;
    WVOL_RETURN_IF_ERROR(slice_buffer(slices.front(), buffer));
    bool fits_i16 = true;
    for (size_t k = 0; k < slices.size(); ++k) {
        auto fits = decode_one(slices[k], buffer, stage + k * stride);
        if (!fits.ok()) return fits.status();
        fits_i16 = fits_i16 && *fits;
    }
    return fits_i16;
}

// A slice's staged stored values in modality units, as i16 or f32, into `out`. The f32
// values are written from the end, so `out` may start where `stage` does (widening in place).
void rescale_slice(const Slice& s, bool is_signed, VoxelType type, const uint16_t* stage, size_t pixels,
                   uint8_t* out) {
    auto stored = [&](size_t i) { return is_signed ? int32_t(int16_t(stage[i])) : int32_t(stage[i]); };
    if (type == VoxelType::kI16) {
        const int64_t slope = int64_t(s.slope), intercept = int64_t(s.intercept);
        for (size_t i = 0; i < pixels; ++i) {
            const int16_t v = int16_t(stored(i) * slope + intercept);
            std::memcpy(out + 2 * i, &v, 2);
        }
        return;
    }
    for (size_t i = pixels; i-- > 0;) {
        const float v = float(stored(i) * s.slope + s.intercept);
        std::memcpy(out + 4 * i, &v, 4);
    }
}

// The staged 16-bit stored values of v.data, rescaled to modality units: in place as i16
// when they fit, else widened to f32.
Status rescale(const std::vector<Slice>& slices, const uint64_t sizes[3], bool fits_i16,
               const ReadLimits& limits, Volume& v) {
    const size_t pixels = size_t(sizes[0]) * sizes[1];
    const bool is_signed = slices.front().pixels.is_signed;
    v.type = fits_i16 ? VoxelType::kI16 : VoxelType::kF32;
    if (!fits_i16) {
        auto float_bytes = detail::checked_volume_bytes(sizes, VoxelType::kF32, limits);
        if (!float_bytes.ok()) return float_bytes.status();
        WVOL_RETURN_IF_ERROR(detail::allocate(v.data, *float_bytes));
    }
    const size_t width = voxel_size(v.type);
    // Widened from the last slice, so that no 16-bit word is overwritten before it is read.
    for (size_t k = slices.size(); k-- > 0;) {
        const auto* stage = reinterpret_cast<const uint16_t*>(v.data.data()) + k * pixels;
        rescale_slice(slices[k], is_signed, v.type, stage, pixels, v.data.data() + k * pixels * width);
    }
    return Status::Ok();
}

// The slices of a directory, or of one file given alone.
Result<SeriesMap> scan(const std::string& path, DicomReport& report, Source& source) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec) return detail::errno_status("cannot open the DICOM directory", ec.value());
    if (fs::is_directory(st)) {
        source = Source::kDirectory;
        return scan_directory(path, report);
    }
    if (fs::is_regular_file(st) && is_dicom_file(path)) {
        source = Source::kOneFile;
        return scan_one_file(path);
    }
    return Status(ErrorCode::kInvalidArgument,
                  "not a directory: a DICOM series is read from the directory of its slices");
}

// The chosen series' slices, sorted and checked, and the volume's dims and geometry.
struct Series {
    std::vector<Slice> slices;
    uint64_t sizes[3] = {0, 0, 0};
    Volume shape;  // no data
};

Result<Series> open_series(const std::string& path, const DicomOptions& options, const ReadLimits& limits,
                           DicomReport& report) {
    Source source = Source::kDirectory;
    auto series = scan(path, report, source);
    if (!series.ok()) return series.status();
    auto chosen = choose_series(*series, options, source == Source::kOneFile ? "file" : "directory");
    if (!chosen.ok()) return chosen.status();
    Series out;
    out.slices = std::move(**chosen);
    std::vector<Slice>& slices = out.slices;
    report.series_uid = slices.front().series_uid;
    report.slices = slices.size();
    WVOL_RETURN_IF_ERROR(check_agreement(slices));
    out.sizes[0] = slices.front().columns, out.sizes[1] = slices.front().rows, out.sizes[2] = slices.size();
    // Stored values are staged as 16-bit words, then rescaled in place or widened to f32.
    auto staged_bytes = detail::checked_volume_bytes(out.sizes, VoxelType::kI16, limits);
    if (!staged_bytes.ok()) return staged_bytes.status();
    out.shape.dims = Dims{uint32_t(out.sizes[0]), uint32_t(out.sizes[1]), uint32_t(out.sizes[2])};
    WVOL_RETURN_IF_ERROR(arrange(slices, source, out.shape, report));
    return out;
}

Result<Volume> read_series(const std::string& path, const DicomOptions& options, const ReadLimits& limits,
                           DicomReport& report) {
    auto series = open_series(path, options, limits, report);
    if (!series.ok()) return series.status();
    Volume v = std::move(series->shape);
    WVOL_RETURN_IF_ERROR(detail::allocate(v.data, size_t(v.dims.count()) * 2));
    auto fits_i16 = decode_slices(series->slices, reinterpret_cast<uint16_t*>(v.data.data()),
                                  size_t(series->sizes[0]) * series->sizes[1]);
    if (!fits_i16.ok()) return fits_i16.status();
    WVOL_RETURN_IF_ERROR(rescale(series->slices, series->sizes, *fits_i16, limits, v));
    return v;
}

// A series slab by slab: at open every slice is decoded once to choose the type as
// read_series does; a read decodes its slices again and rescales them.
class DicomSlabs final : public detail::SlabSource {
public:
    explicit DicomSlabs(Series series) : s_(std::move(series)) {}

    Status choose_type(const ReadLimits& limits) {
        WVOL_RETURN_IF_ERROR(slice_buffer(s_.slices.front(), buffer_));
        WVOL_RETURN_IF_ERROR(detail::allocate(stage_, size_t(pixels()) * 2));
        auto fits_i16 = decode_slices(s_.slices, reinterpret_cast<uint16_t*>(stage_.data()), 0);
        if (!fits_i16.ok()) return fits_i16.status();
        s_.shape.type = *fits_i16 ? VoxelType::kI16 : VoxelType::kF32;
        if (!*fits_i16) {
            auto float_bytes = detail::checked_volume_bytes(s_.sizes, VoxelType::kF32, limits);
            if (!float_bytes.ok()) return float_bytes.status();
        }
        return Status::Ok();
    }
    const Volume& shape() const { return s_.shape; }

    Status read(uint32_t z0, uint32_t nz, void* out) override {
        const size_t bytes = pixels() * voxel_size(s_.shape.type);
        for (uint32_t k = z0; k < z0 + nz; ++k) {
            auto* stage = reinterpret_cast<uint16_t*>(stage_.data());
            auto fits = decode_one(s_.slices[k], buffer_, stage);
            if (!fits.ok()) return fits.status();
            rescale_slice(s_.slices[k], s_.slices.front().pixels.is_signed, s_.shape.type, stage, pixels(),
                          static_cast<uint8_t*>(out) + (k - z0) * bytes);
        }
        return Status::Ok();
    }

private:
    size_t pixels() const { return size_t(s_.sizes[0]) * s_.sizes[1]; }
    Series s_;
    std::vector<char> buffer_;
    std::vector<uint8_t> stage_;
};

}  // namespace

bool dicom_supported() {
    return true;
}

// GDCM prints its own warnings and errors to stderr; ours come back as values.
void quiet_gdcm() {
    static const bool quiet = [] {
        gdcm::Trace::WarningOff();
        gdcm::Trace::ErrorOff();
        gdcm::Trace::DebugOff();
        return true;
    }();
    (void)quiet;
}

namespace detail {

Result<std::unique_ptr<SlabSource>> open_dicom_stream(const std::string& path, const DicomOptions& options,
                                                      const ReadLimits& limits, Volume& shape,
                                                      DicomReport& report) {
    quiet_gdcm();
    report = DicomReport{};
    try {
        auto series = open_series(path, options, limits, report);
        if (!series.ok()) return series.status();
        auto slabs = std::make_unique<DicomSlabs>(std::move(series).value());
        WVOL_RETURN_IF_ERROR(slabs->choose_type(limits));
        shape = slabs->shape();
        return std::unique_ptr<SlabSource>(std::move(slabs));
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory reading the DICOM series");
    } catch (const std::exception& e) {
        return Status::Corrupt(std::string("reading the DICOM series failed: ") + e.what());
    }
}

}  // namespace detail

Result<Volume> read_dicom_series(const std::string& directory, const DicomOptions& options,
                                 const ReadLimits& limits, DicomReport* report) {
    quiet_gdcm();
    DicomReport local;
    DicomReport& r = report ? *report : local;
    r = DicomReport{};
    try {
        return read_series(directory, options, limits, r);
    } catch (const std::bad_alloc&) {
        return Status(ErrorCode::kOutOfMemory, "out of memory reading the DICOM series");
    } catch (const std::exception& e) {
        return Status::Corrupt(std::string("reading the DICOM series failed: ") + e.what());
    }
}

}  // namespace wvol::io

#else  // !WVOL_WITH_GDCM

namespace wvol::io {

bool dicom_supported() {
    return false;
}

Result<Volume> read_dicom_series(const std::string&, const DicomOptions&, const ReadLimits&, DicomReport*) {
    return Status(ErrorCode::kUnsupported,
                  "this build has no DICOM support: install libgdcm-dev and reconfigure");
}

namespace detail {
Result<std::unique_ptr<SlabSource>> open_dicom_stream(const std::string&, const DicomOptions&, const ReadLimits&,
                                                      Volume&, DicomReport&) {
    return Status(ErrorCode::kUnsupported,
                  "this build has no DICOM support: install libgdcm-dev and reconfigure");
}
}  // namespace detail

}  // namespace wvol::io

#endif
