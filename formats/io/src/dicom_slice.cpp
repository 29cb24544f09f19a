// Scanning one slice file: its structure checked, its header read by GDCM, its attributes
// parsed here from the values GDCM reads (never its ImageHelper heuristics).
#include "dicom_slice.h"

#include <gdcmDataSet.h>
#include <gdcmFileMetaInformation.h>
#include <gdcmReader.h>
#include <gdcmTag.h>

#include <cmath>
#include <cstring>
#include <string_view>
#include <utility>

#include "text.h"

namespace wvol::io::detail::dicom {
namespace {

const char* const kDicomdirClass = "1.2.840.10008.1.3.10";

gdcm::Tag tag(const Field& f) {
    return gdcm::Tag(f.group, f.element);
}

// Reads one slice file's attributes; `file` (the name in the directory) goes into messages.
class Attributes {
public:
    Attributes(const gdcm::DataSet& ds, std::string file) : ds_(ds), file_(std::move(file)) {}

    bool has(const Field& f) const {
        return ds_.FindDataElement(tag(f)) && !ds_.GetDataElement(tag(f)).IsEmpty();
    }

    // A text value (VR IS, DS, UI, CS, LO...), trimmed; nullopt when absent or empty.
    std::optional<std::string> text(const Field& f) const {
        if (!ds_.FindDataElement(tag(f))) return std::nullopt;
        const gdcm::ByteValue* bv = ds_.GetDataElement(tag(f)).GetByteValue();
        if (!bv || bv->GetLength() == 0 || !bv->GetPointer()) return std::nullopt;
        const std::string_view s = trim_padding(std::string_view(bv->GetPointer(), bv->GetLength()));
        if (s.empty()) return std::nullopt;
        return std::string(s);
    }

    // A US value, read as GDCM holds it (host order, whatever the transfer syntax).
    Result<std::optional<uint16_t>> us(const Field& f) const {
        if (!ds_.FindDataElement(tag(f))) return std::optional<uint16_t>();
        const gdcm::ByteValue* bv = ds_.GetDataElement(tag(f)).GetByteValue();
        if (!bv || bv->GetLength() == 0) return std::optional<uint16_t>();
        if (bv->GetLength() != 2 || !bv->GetPointer()) {
            return bad(f, std::to_string(bv->GetLength()) + " bytes where a US value has 2");
        }
        uint16_t v;
        std::memcpy(&v, bv->GetPointer(), 2);
        return std::optional<uint16_t>(v);
    }

    Result<uint16_t> required_us(const Field& f) const {
        auto v = us(f);
        if (!v.ok()) return v.status();
        if (!*v) return Status::Corrupt(where() + "misses " + f.name);
        return **v;
    }

    // `count` backslash-separated decimal strings (VR DS), all finite.
    template <size_t N>
    Result<std::optional<std::array<double, N>>> decimals(const Field& f) const {
        auto s = text(f);
        if (!s) return std::optional<std::array<double, N>>();
        std::array<double, N> out{};
        std::string_view rest = *s;
        for (size_t i = 0; i < N; ++i) {
            const size_t sep = rest.find('\\');
            if ((sep == std::string_view::npos) != (i == N - 1)) {
                return bad(
                    f, quote(*s) + " does not have " + std::to_string(N) + (N == 1 ? " value" : " values"));
            }
            auto v = parse_decimal(rest.substr(0, sep));
            if (!v || !std::isfinite(*v)) return bad(f, quote(*s) + " is not a number");
            out[i] = *v;
            if (sep != std::string_view::npos) rest.remove_prefix(sep + 1);
        }
        return std::optional<std::array<double, N>>(out);
    }

    Result<std::optional<double>> decimal(const Field& f) const {
        auto v = decimals<1>(f);
        if (!v.ok()) return v.status();
        if (!*v) return std::optional<double>();
        return std::optional<double>((**v)[0]);
    }

    // An integer string (VR IS).
    Result<std::optional<int64_t>> integer(const Field& f) const {
        auto s = text(f);
        if (!s) return std::optional<int64_t>();
        std::string_view t = *s;
        if (!t.empty() && t.front() == '+') t.remove_prefix(1);
        int64_t v = 0;
        auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
        if (ec != std::errc() || p != t.data() + t.size()) return bad(f, quote(*s) + " is not an integer");
        return std::optional<int64_t>(v);
    }

    std::string where() const { return "slice file " + file_ + " "; }
    Status bad(const Field& f, const std::string& why) const {
        return Status::Corrupt(where() + "has a bad " + f.name + ": " + why);
    }

private:
    static std::optional<double> parse_decimal(std::string_view s) {
        s = trim_padding(s);
        if (!s.empty() && s.front() == '+') s.remove_prefix(1);
        double v = 0;
        auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
        if (s.empty() || ec != std::errc() || p != s.data() + s.size()) return std::nullopt;
        return v;
    }

    const gdcm::DataSet& ds_;
    std::string file_;
};

// Single frame, Rows and Columns, one grey sample.
Status read_image_size(const Attributes& a, Slice& s) {
    auto frames = a.integer(kNumberOfFrames);
    if (!frames.ok()) return frames.status();
    if (*frames && **frames > 1) {
        return unsupported(a.where() + "is a multi-frame image (" + std::to_string(**frames) +
                           " frames): multi-frame DICOM is not supported, only series of "
                           "single-frame slices");
    }
    auto rows = a.required_us(kRows);
    if (!rows.ok()) return rows.status();
    auto columns = a.required_us(kColumns);
    if (!columns.ok()) return columns.status();
    if (*rows == 0 || *columns == 0) {
        return Status::Corrupt(a.where() + "has Rows " + std::to_string(*rows) + " and Columns " +
                               std::to_string(*columns) + " (both must be at least 1)");
    }
    s.rows = *rows;
    s.columns = *columns;

    auto samples = a.us(kSamplesPerPixel);
    if (!samples.ok()) return samples.status();
    if (*samples && **samples != 1) {
        return unsupported(a.where() + "has SamplesPerPixel " + std::to_string(**samples) +
                           " (colour): only single-sample (grey) images are supported");
    }
    // Grey values only: a palette's indices are no modality values.
    if (auto photometric = a.text(kPhotometric);
        photometric && *photometric != "MONOCHROME1" && *photometric != "MONOCHROME2") {
        return unsupported(a.where() + "has PhotometricInterpretation " + quote(*photometric) +
                           ": only MONOCHROME1 and MONOCHROME2 are supported");
    }
    return Status::Ok();
}

Status read_pixel_layout(const Attributes& a, Slice& s) {
    auto allocated = a.required_us(kBitsAllocated);
    if (!allocated.ok()) return allocated.status();
    if (*allocated != 8 && *allocated != 16) {
        return unsupported(a.where() + "has BitsAllocated " + std::to_string(*allocated) +
                           ": only 8 and 16 are supported");
    }
    auto stored = a.us(kBitsStored);
    if (!stored.ok()) return stored.status();
    const uint16_t bits_stored = stored->value_or(*allocated);
    if (bits_stored == 0 || bits_stored > *allocated) {
        return Status::Corrupt(a.where() + "has BitsStored " + std::to_string(bits_stored) +
                               " with BitsAllocated " + std::to_string(*allocated));
    }
    auto high = a.us(kHighBit);
    if (!high.ok()) return high.status();
    const uint16_t high_bit = high->value_or(uint16_t(bits_stored - 1));
    if (high_bit != bits_stored - 1) {
        return unsupported(a.where() + "has HighBit " + std::to_string(high_bit) + " with BitsStored " +
                           std::to_string(bits_stored) + ": only HighBit = BitsStored - 1 is supported");
    }
    auto representation = a.required_us(kPixelRepresentation);
    if (!representation.ok()) return representation.status();
    if (*representation > 1) {
        return Status::Corrupt(a.where() + "has PixelRepresentation " + std::to_string(*representation) +
                               " (0 unsigned or 1 signed)");
    }
    s.pixels = PixelLayout{*allocated, bits_stored, high_bit, *representation == 1};
    return Status::Ok();
}

// Position, orientation, spacings and instance number, each optional here.
Status read_geometry(const Attributes& a, Slice& s) {
    auto position = a.decimals<3>(kPosition);
    if (!position.ok()) return position.status();
    s.position = *position;
    auto orientation = a.decimals<6>(kOrientation);
    if (!orientation.ok()) return orientation.status();
    s.orientation = *orientation;
    auto spacing = a.decimals<2>(kPixelSpacing);
    if (!spacing.ok()) return spacing.status();
    if (*spacing && !((**spacing)[0] > 0 && (**spacing)[1] > 0)) {
        return a.bad(kPixelSpacing, "spacings must be positive");
    }
    s.pixel_spacing = *spacing;
    auto thickness = a.decimal(kSliceThickness);
    if (!thickness.ok()) return thickness.status();
    if (*thickness && **thickness > 0) s.slice_thickness = *thickness;
    auto between = a.decimal(kSpacingBetweenSlices);
    if (!between.ok()) return between.status();
    if (*between && **between > 0) s.spacing_between = *between;
    auto instance = a.integer(kInstanceNumber);
    if (!instance.ok()) return instance.status();
    s.instance = *instance;
    return Status::Ok();
}

Status read_rescale(const Attributes& a, Slice& s) {
    auto slope = a.decimal(kRescaleSlope);
    if (!slope.ok()) return slope.status();
    auto intercept = a.decimal(kRescaleIntercept);
    if (!intercept.ok()) return intercept.status();
    s.slope = slope->value_or(1.0);
    s.intercept = intercept->value_or(0.0);
    if (s.slope == 0) return a.bad(kRescaleSlope, "0 maps every voxel to the intercept");
    return Status::Ok();
}

}  // namespace

Result<std::optional<Slice>> scan_file(const std::string& path, const std::string& file,
                                       std::string& skip_reason) {
    InputFile in;
    WVOL_RETURN_IF_ERROR(in.open(path, "slice file " + file));
    Slice s;
    auto part10 = check_structure(in, file, s.storage);
    if (!part10.ok()) return part10.status();
    if (!*part10) {
        skip_reason = "not a DICOM file (no DICM magic after a 128-byte preamble)";
        return std::optional<Slice>();
    }
    gdcm::Reader reader;
    reader.SetFileName(path.c_str());
    // The header only: the pixels are decoded later, one slice at a time.
    if (!reader.ReadUpToTag(tag(kPixelData))) {
        return Status::Corrupt("GDCM cannot parse the header of slice file " + file);
    }
    const gdcm::File& f = reader.GetFile();
    Attributes meta(f.GetHeader(), file);
    if (meta.text(kMediaStorageClass) == kDicomdirClass) {
        skip_reason = "a DICOMDIR (an index of files, not an image)";
        return std::optional<Slice>();
    }
    Attributes a(f.GetDataSet(), file);
    if (!a.has(kRows) && !a.has(kColumns)) {
        skip_reason = "DICOM without an image (no Rows and Columns)";
        return std::optional<Slice>();
    }
    s.file = file;
    s.path = path;
    WVOL_RETURN_IF_ERROR(read_image_size(a, s));
    WVOL_RETURN_IF_ERROR(read_pixel_layout(a, s));
    WVOL_RETURN_IF_ERROR(read_geometry(a, s));
    WVOL_RETURN_IF_ERROR(read_rescale(a, s));
    s.series_uid = a.text(kSeriesUid).value_or("");
    s.series_description = a.text(kSeriesDescription).value_or("");
    return std::optional<Slice>(std::move(s));
}

}  // namespace wvol::io::detail::dicom
