// From the scanned slices of one series to the volume's grid and geometry
// (dicom_arrange.h).
#include "dicom_arrange.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace wvol::io::detail::dicom {
namespace {

// Agreement between slices: IOP components are direction cosines (1e-3 is about 0.06
// degrees); PixelSpacing is compared relative to its size.
constexpr double kOrientationTolerance = 1e-3;
constexpr double kSpacingTolerance = 1e-4;
// Positions closer than this along the normal are the same slice.
constexpr double kDuplicateGapMm = 1e-3;
// Slices named in the uneven-spacing warning; the rest are counted.
constexpr size_t kMaxNamedSlices = 10;

// "0.5\0.75": values as a DS attribute holds them, for messages.
template <class V>
std::string values(const V& v, size_t n) {
    std::string out;
    // Appended piecewise: `"\\" + std::string` trips GCC 12's -Wrestrict false positive.
    for (size_t i = 0; i < n; ++i) {
        if (i) out += '\\';
        out += number(v[i]);
    }
    return out;
}

// Unit row and column directions from ImageOrientationPatient.
Result<std::array<Vec3, 2>> axes(const Slice& s) {
    const auto& o = *s.orientation;
    Vec3 row{o[0], o[1], o[2]}, col{o[3], o[4], o[5]};
    const double lr = std::sqrt(dot(row, row)), lc = std::sqrt(dot(col, col));
    if (!(std::fabs(lr - 1) < 0.01 && std::fabs(lc - 1) < 0.01) || std::fabs(dot(row, col)) > 0.01) {
        return Status::Corrupt("slice file " + s.file + " has a bad ImageOrientationPatient: " +
                               "its row and column directions are not orthogonal unit vectors");
    }
    for (auto& v : row) v /= lr;
    for (auto& v : col) v /= lc;
    return std::array<Vec3, 2>{row, col};
}

// A z spacing from the header, for when positions cannot give one.
double declared_spacing(const Slice& first, Source source, DicomReport& report) {
    if (source == Source::kOneFile) {
        const std::string alone =
            "read as a one-slice volume (a series is read from the directory of its slices)";
        if (first.slice_thickness) {
            report.warnings.push_back(alone + ": z spacing is its SliceThickness, " +
                                      number(*first.slice_thickness) + " mm");
            return *first.slice_thickness;
        }
        report.warnings.push_back(alone + ": no SliceThickness, z spacing set to 1 mm");
        return 1.0;
    }
    if (first.spacing_between) return *first.spacing_between;
    if (first.slice_thickness) return *first.slice_thickness;
    report.warnings.push_back("no SpacingBetweenSlices or SliceThickness: z spacing set to 1 mm");
    return 1.0;
}

// Without positions only the instance numbers can order the slices, and only the header
// can say how far apart they are.
Status arrange_without_positions(std::vector<Slice>& slices, Source source, Volume& v, DicomReport& report) {
    if (slices.size() > 1) {
        for (Slice& s : slices) {
            if (!s.instance) {
                return Status::Corrupt("slice file " + s.file + " has neither ImagePositionPatient " +
                                       "nor InstanceNumber: the slices cannot be ordered");
            }
            s.key = double(*s.instance);
        }
        std::stable_sort(slices.begin(), slices.end(),
                         [](const Slice& a, const Slice& b) { return a.key < b.key; });
        for (size_t i = 1; i < slices.size(); ++i) {
            if (slices[i].key == slices[i - 1].key) {
                return Status::Corrupt("slice files " + slices[i - 1].file + " and " + slices[i].file +
                                       " have the same InstanceNumber and no ImagePositionPatient");
            }
        }
        report.warnings.push_back(
            "no ImagePositionPatient/ImageOrientationPatient: slices ordered by "
            "InstanceNumber, geometry from the header's spacing only");
    } else {
        report.warnings.push_back(
            "no ImagePositionPatient/ImageOrientationPatient: origin and direction unknown");
    }
    if (slices.front().position) {
        for (int i = 0; i < 3; ++i) v.origin[i] = (*slices.front().position)[i];
    }
    v.spacing[2] = declared_spacing(slices.front(), source, report);
    return Status::Ok();
}

// Gaps between neighbouring slices along the normal, sorted slices; none may be 0.
Result<std::vector<double>> gaps_between(const std::vector<Slice>& slices) {
    std::vector<double> gaps(slices.size() - 1);
    for (size_t i = 0; i + 1 < slices.size(); ++i) {
        gaps[i] = slices[i + 1].key - slices[i].key;
        if (gaps[i] < kDuplicateGapMm) {
            return Status::Corrupt("slice files " + slices[i].file + " and " + slices[i + 1].file +
                                   " are at the same position (" + number(slices[i].key) +
                                   " mm along the slice normal)");
        }
    }
    return gaps;
}

void warn_missing(const std::vector<Slice>& slices, const std::vector<double>& gaps, double median,
                  DicomReport& report) {
    for (size_t i = 0; i < gaps.size(); ++i) {
        if (gaps[i] > 1.5 * median) {
            const long missing = std::max(1L, std::lround(gaps[i] / median) - 1);
            report.warnings.push_back("gap of " + number(gaps[i]) + " mm between slice files " +
                                      slices[i].file + " and " + slices[i + 1].file + ", " +
                                      number(gaps[i] / median) + " times the median gap of " +
                                      number(median) + " mm: " + std::to_string(missing) +
                                      (missing == 1 ? " slice" : " slices") + " missing?");
        }
    }
}

// "slices 17 and 18 of 20 (IM83, IM82) are off by more than a tenth of a slice": the
// slices that lie further than that from where the grid puts them, first + k * spacing.
std::string displaced_slices(const std::vector<Slice>& slices, double spacing) {
    std::vector<size_t> off;
    for (size_t k = 0; k < slices.size(); ++k) {
        const double expected = slices.front().key + double(k) * spacing;
        if (std::fabs(slices[k].key - expected) > 0.1 * spacing) off.push_back(k);
    }
    if (off.empty()) return "every slice lies within a tenth of a slice of its place";
    const size_t named = std::min(off.size(), kMaxNamedSlices);
    std::string numbers, files;
    for (size_t i = 0; i < named; ++i) {
        if (i > 0) numbers += i + 1 == off.size() ? " and " : ", ";
        numbers += std::to_string(off[i] + 1);
        if (i > 0) files += ", ";
        files += slices[off[i]].file;
    }
    if (named < off.size()) numbers += " and " + std::to_string(off.size() - named) + " more";
    return (off.size() == 1 ? "slice " : "slices ") + numbers + " of " + std::to_string(slices.size()) +
           " (" + files + (named < off.size() ? ", ..." : "") + (off.size() == 1 ? ") is" : ") are") +
           " off by more than a tenth of a slice";
}

// Positions that wander across the slice plane (a tilted gantry) make a sheared volume,
// which a grid with the normal as z axis only approximates.
void warn_drift(const std::vector<Slice>& slices, const Vec3& normal, const Volume& v, DicomReport& report) {
    double drift = 0;
    for (const Slice& s : slices) {
        Vec3 d;
        for (int i = 0; i < 3; ++i) {
            d[i] =
                (*s.position)[i] - (*slices.front().position)[i] - (s.key - slices.front().key) * normal[i];
        }
        drift = std::max(drift, std::sqrt(dot(d, d)));
    }
    if (drift > 0.5 * std::min(v.spacing[0], v.spacing[1])) {
        report.warnings.push_back("slice positions drift up to " + number(drift) +
                                  " mm across the slice plane (tilted gantry?): the volume is not sheared "
                                  "to follow them");
    }
}

// Two or more sorted slices with positions: the z spacing from their gaps.
Status space_by_positions(const std::vector<Slice>& slices, const Vec3& normal, Volume& v,
                          DicomReport& report) {
    auto gaps = gaps_between(slices);
    if (!gaps.ok()) return gaps.status();
    report.min_gap = *std::min_element(gaps->begin(), gaps->end());
    report.max_gap = *std::max_element(gaps->begin(), gaps->end());
    std::vector<double> sorted = *gaps;
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    const bool even = !(report.max_gap - report.min_gap > 0.01 * median);
    v.spacing[2] = even ? (slices.back().key - slices.front().key) / double(slices.size() - 1) : median;
    warn_missing(slices, *gaps, median, report);
    if (!even) {
        report.warnings.push_back("uneven slice spacing: gaps from " + number(report.min_gap) + " to " +
                                  number(report.max_gap) + " mm; median " + number(median) + " mm used; " +
                                  displaced_slices(slices, median));
    }
    warn_drift(slices, normal, v, report);
    return Status::Ok();
}

}  // namespace

Status check_agreement(const std::vector<Slice>& slices) {
    const Slice& first = slices.front();
    auto differs = [&](const Slice& s, const char* field, const std::string& a, const std::string& b) {
        return Status(ErrorCode::kUnsupported, "slices of one series differ in " + std::string(field) + ": " +
                                                   a + " in " + first.file + ", " + b + " in " + s.file);
    };
    for (const Slice& s : slices) {
        if (s.rows != first.rows)
            return differs(s, "Rows", std::to_string(first.rows), std::to_string(s.rows));
        if (s.columns != first.columns) {
            return differs(s, "Columns", std::to_string(first.columns), std::to_string(s.columns));
        }
        if (!(s.pixels == first.pixels)) {
            return differs(s, "pixel format (BitsAllocated/BitsStored/HighBit, PixelRepresentation)",
                           first.pixels.text(), s.pixels.text());
        }
        for (const Field* f : {&kOrientation, &kPixelSpacing}) {
            const bool here = f == &kOrientation ? s.orientation.has_value() : s.pixel_spacing.has_value();
            const bool there =
                f == &kOrientation ? first.orientation.has_value() : first.pixel_spacing.has_value();
            if (here != there) {
                return Status::Corrupt(std::string(f->name) + " is missing in slice file " +
                                       (here ? first.file : s.file) + " but present in " +
                                       (here ? s.file : first.file));
            }
        }
        if (s.orientation) {
            for (int i = 0; i < 6; ++i) {
                if (std::fabs((*s.orientation)[i] - (*first.orientation)[i]) > kOrientationTolerance) {
                    return differs(s, kOrientation.name, values(*first.orientation, 6),
                                   values(*s.orientation, 6));
                }
            }
        }
        if (s.pixel_spacing) {
            for (int i = 0; i < 2; ++i) {
                const double a = (*first.pixel_spacing)[i], b = (*s.pixel_spacing)[i];
                if (std::fabs(a - b) > kSpacingTolerance * std::max(a, b)) {
                    return differs(s, kPixelSpacing.name, values(*first.pixel_spacing, 2),
                                   values(*s.pixel_spacing, 2));
                }
            }
        }
    }
    return Status::Ok();
}

Status arrange(std::vector<Slice>& slices, Source source, Volume& v, DicomReport& report) {
    const Slice& first = slices.front();
    if (first.pixel_spacing) {
        v.spacing[0] = (*first.pixel_spacing)[1];
        v.spacing[1] = (*first.pixel_spacing)[0];
    } else {
        report.warnings.push_back("no PixelSpacing: x and y spacing set to 1 mm");
    }
    Vec3 row{1, 0, 0}, col{0, 1, 0};
    if (first.orientation) {
        auto a = axes(first);
        if (!a.ok()) return a.status();
        row = (*a)[0];
        col = (*a)[1];
    }
    const Vec3 normal = cross(row, col);

    auto placed = [](const Slice& s) { return s.position && s.orientation; };
    const size_t with_geometry = size_t(std::count_if(slices.begin(), slices.end(), placed));
    if (with_geometry != 0 && with_geometry != slices.size()) {
        const auto lacking = std::find_if_not(slices.begin(), slices.end(), placed);
        return Status::Corrupt(std::string(lacking->position ? kOrientation.name : kPosition.name) +
                               " is missing in slice file " + lacking->file + " but " +
                               std::to_string(with_geometry) + " of the " + std::to_string(slices.size()) +
                               " slices have positions");
    }
    if (with_geometry == 0) {
        WVOL_RETURN_IF_ERROR(arrange_without_positions(slices, source, v, report));
    } else {
        for (Slice& s : slices) s.key = dot(*s.position, normal);
        std::stable_sort(slices.begin(), slices.end(),
                         [](const Slice& a, const Slice& b) { return a.key < b.key; });
        for (int i = 0; i < 3; ++i) v.origin[i] = (*slices.front().position)[i];
        if (slices.size() == 1) {
            v.spacing[2] = declared_spacing(slices.front(), source, report);
        } else {
            WVOL_RETURN_IF_ERROR(space_by_positions(slices, normal, v, report));
        }
    }
    // + 0.0 turns the -0 of a cross product into 0, which headers then print as such.
    for (int r = 0; r < 3; ++r) {
        v.direction[3 * r + 0] = row[r] + 0.0;
        v.direction[3 * r + 1] = col[r] + 0.0;
        v.direction[3 * r + 2] = normal[r] + 0.0;
    }
    return Status::Ok();
}

}  // namespace wvol::io::detail::dicom
