// Compressed slices: the stream's header checked here, then decoded by GDCM in a child
// process (dicom_gdcm.h).
#include "dicom_gdcm.h"

#include <gdcmDataSet.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmTag.h>
#include <gdcmTransferSyntax.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>

namespace wvol::io::detail::dicom {
namespace {

const gdcm::Tag kPixelDataTag(kPixelData.group, kPixelData.element);

// What a compressed stream's own header says its image is.
struct StreamImage {
    uint64_t width = 0, height = 0, components = 0, precision = 0;
};

uint32_t be16(const std::vector<uint8_t>& head, size_t i) {
    return uint32_t(head[i]) << 8 | head[i + 1];
}
uint32_t be32(const std::vector<uint8_t>& head, size_t i) {
    return be16(head, i) << 16 | be16(head, i + 2);
}

// A J2K codestream: SOC, then SIZ with the image and tile sizes.
Result<StreamImage> j2k_image(const std::vector<uint8_t>& head, const std::string& what) {
    if (head.size() < 43 || be16(head, 0) != 0xff4f || be16(head, 2) != 0xff51) {
        return Status::Corrupt(what + " is not a JPEG 2000 codestream (no SOC and SIZ markers)");
    }
    StreamImage im;
    im.width = uint64_t(be32(head, 8)) - std::min<uint32_t>(be32(head, 8), be32(head, 16));
    im.height = uint64_t(be32(head, 12)) - std::min<uint32_t>(be32(head, 12), be32(head, 20));
    im.components = be16(head, 40);
    im.precision = (head[42] & 0x7f) + 1u;
    return im;
}

// JPEG and JPEG-LS: marker segments from SOI to the start of scan, with nothing between
// them (GDCM asserts on any warning libjpeg gives about the header).
Result<StreamImage> jpeg_image(const std::vector<uint8_t>& head, const std::string& what) {
    if (head.size() < 4 || be16(head, 0) != 0xffd8)
        return Status::Corrupt(what + " does not start with a JPEG SOI marker");
    StreamImage im;
    bool have_frame = false;
    for (size_t i = 2;;) {
        if (i >= head.size() || head[i] != 0xff)
            return Status::Corrupt(what + " has stray bytes between JPEG markers");
        while (i < head.size() && head[i] == 0xff) ++i;  // fill bytes
        if (i + 3 > head.size())
            return Status::Corrupt(what + " has no JPEG start of scan in its first 64 KiB");
        const uint8_t marker = head[i];
        if (marker == 0xda) break;
        if (marker == 0x01 || (marker >= 0xd0 && marker <= 0xd7)) {  // no length field
            ++i;
            continue;
        }
        if (marker == 0x00 || marker == 0xd8 || marker == 0xd9) {
            return Status::Corrupt(what + " has a misplaced JPEG marker before its scan");
        }
        const size_t length = be16(head, i + 1);
        if (length < 2 || i + 1 + length > head.size())
            return Status::Corrupt(what + " has a cut JPEG marker segment");
        const bool frame =
            (marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 && marker != 0xc8 && marker != 0xcc) ||
            marker == 0xf7;
        if (frame) {
            if (have_frame || length < 8)
                return Status::Corrupt(what + " has a bad or second JPEG frame header");
            im.precision = head[i + 3];
            im.height = be16(head, i + 4);
            im.width = be16(head, i + 6);
            im.components = head[i + 8];
            have_frame = true;
        }
        if (marker == 0xe0 && length >= 8 && std::memcmp(&head[i + 3], "JFIF\0", 5) == 0 &&
            head[i + 8] != 1) {
            return Status::Corrupt(what + " has a JFIF marker of an unknown major version");
        }
        i += 1 + length;
    }
    if (!have_frame) return Status::Corrupt(what + " has no JPEG frame header before its scan");
    return im;
}

// GDCM's JPEG, JPEG-LS and JPEG 2000 paths assert when the stream's image is larger
// than Rows x Columns says, so the stream's own header is read first and must agree.
Status check_compressed_header(const Slice& s) {
    const std::string& ts = s.storage.transfer_syntax;
    const bool jpeg = ts.rfind("1.2.840.10008.1.2.4.", 0) == 0;
    const bool j2k = jpeg && (ts == "1.2.840.10008.1.2.4.90" || ts == "1.2.840.10008.1.2.4.91");
    const bool known_jpeg = ts == "1.2.840.10008.1.2.4.50" || ts == "1.2.840.10008.1.2.4.51" ||
                            ts == "1.2.840.10008.1.2.4.57" || ts == "1.2.840.10008.1.2.4.70" ||
                            ts == "1.2.840.10008.1.2.4.80" || ts == "1.2.840.10008.1.2.4.81";
    if (!jpeg || (!j2k && !known_jpeg)) {
        return unsupported("slice file " + s.file + " uses the compressed transfer syntax " + ts +
                           ", which is not supported (JPEG, JPEG-LS, JPEG 2000 and RLE are)");
    }
    const std::string what = "compressed pixel data of slice file " + s.file;
    const auto& fragments = s.storage.fragments;
    if (fragments.size() < 2) return Status::Corrupt(what + " has no fragment after the offset table");
    std::vector<uint8_t> head(std::min<size_t>(fragments[1].second, size_t(1) << 16));
    InputFile in;
    WVOL_RETURN_IF_ERROR(in.open(s.path, "slice file " + s.file));
    auto got = in.read_at(fragments[1].first, head.data(), head.size());
    if (!got.ok()) return got.status();
    head.resize(*got);
    auto image = j2k ? j2k_image(head, what) : jpeg_image(head, what);
    if (!image.ok()) return image.status();
    const uint64_t bytes_per_sample = (image->precision + 7) / 8;
    if (image->width != s.columns || image->height != s.rows || image->components != 1 ||
        bytes_per_sample != s.pixels.bits_allocated / 8u) {
        return Status::Corrupt(what + " holds a " + std::to_string(image->width) + "x" +
                               std::to_string(image->height) + " image of " +
                               std::to_string(image->components) + " components at " +
                               std::to_string(image->precision) + " bits, the header says " +
                               std::to_string(s.columns) + "x" + std::to_string(s.rows) + ", 1 sample, " +
                               std::to_string(s.pixels.bits_allocated) + " bits allocated");
    }
    return Status::Ok();
}

// GDCM decodes the compressed transfer syntaxes other than RLE.
Status decode_with_gdcm(const Slice& s, std::vector<char>& buffer) {
    gdcm::ImageReader reader;
    reader.SetFileName(s.path.c_str());
    if (!reader.Read()) return Status::Corrupt("GDCM cannot read the image in slice file " + s.file);
    const gdcm::Image& image = reader.GetImage();
    const char* syntax = reader.GetFile().GetHeader().GetDataSetTransferSyntax().GetString();
    const std::string in_syntax = std::string(" (transfer syntax ") + (syntax ? syntax : "unknown") + ")";
    const unsigned* dims = image.GetDimensions();
    const unsigned ndims = image.GetNumberOfDimensions();
    if (ndims < 2 || ndims > 3 || (ndims == 3 && dims[2] != 1) || dims[0] != s.columns || dims[1] != s.rows) {
        return Status::Corrupt("GDCM reads slice file " + s.file + " as an image of other dimensions " +
                               "than its Rows and Columns");
    }
    const size_t bytes = size_t(s.rows) * s.columns * (s.pixels.bits_allocated / 8);
    if (image.GetBufferLength() != bytes) {
        return Status::Corrupt("slice file " + s.file + " decodes to " +
                               std::to_string(image.GetBufferLength()) + " bytes, Rows x Columns need " +
                               std::to_string(bytes) + in_syntax);
    }
    // Raw pixel data shorter than the image: GDCM would read past it or fail vaguely.
    const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
    if (!ds.FindDataElement(kPixelDataTag))
        return Status::Corrupt("slice file " + s.file + " has no pixel data");
    if (const gdcm::ByteValue* bv = ds.GetDataElement(kPixelDataTag).GetByteValue();
        bv && bv->GetLength() < bytes) {
        return Status(ErrorCode::kTruncated,
                      "slice file " + s.file + " has " + std::to_string(bv->GetLength()) +
                          " bytes of pixel data, Rows x Columns need " + std::to_string(bytes));
    }
    if (!image.GetBuffer(buffer.data())) {
        return Status::Corrupt("GDCM cannot decode the pixel data of slice file " + s.file + in_syntax);
    }
    return Status::Ok();
}

// GDCM's JPEG, JPEG-LS and JPEG 2000 codecs still crash on some damaged streams that pass
// check_compressed_header (a JPEG 2000 header, found by dicom_fuzzer), so compressed
// slices are decoded in a child process: a crash, abort or hang there becomes an error
// naming the slice, and the caller's process never runs GDCM's codecs. The pixels come
// back through a shared mapping; the cost is one fork per compressed slice.
Status decode_with_gdcm_isolated(const Slice& s, std::vector<char>& buffer) {
    struct Reply {
        int code;
        char message[1000];
    };
    const size_t size = sizeof(Reply) + buffer.size();
    void* shared = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (shared == MAP_FAILED)
        return Status(ErrorCode::kOutOfMemory, "cannot map memory to decode slice file " + s.file);
    struct Unmap {
        void* p;
        size_t n;
        ~Unmap() { ::munmap(p, n); }
    } unmap{shared, size};
    auto* reply = static_cast<Reply*>(shared);
    reply->code = -1;
    const pid_t pid = ::fork();
    if (pid < 0) return Status(ErrorCode::kOutOfMemory, "cannot fork to decode slice file " + s.file);
    // CharLS spent 19 s on a damaged 8 x 6 JPEG-LS slice of 572 bytes (dicom_fuzzer), so the
    // child gets 2 s plus 1 s per million pixels, ample for a real slice's decode.
    const unsigned limit_s = unsigned(2 + uint64_t(s.rows) * s.columns / 1000000);
    if (pid == 0) {
        // The child dies by the signal itself: no sanitizer or fuzzer handler may report
        // GDCM's crash as ours, and a hang ends at the alarm.
        for (int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL, SIGALRM}) ::signal(sig, SIG_DFL);
        ::alarm(limit_s);
        std::vector<char> pixels(buffer.size());
        Status st = guarded(s.file, [&] { return decode_with_gdcm(s, pixels); });
        if (st.ok()) std::memcpy(reply + 1, pixels.data(), pixels.size());
        std::snprintf(reply->message, sizeof reply->message, "%s", st.message().c_str());
        reply->code = int(st.code());
        ::_exit(0);
    }
    int wstatus = 0;
    while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
    }
    if (WIFSIGNALED(wstatus) && WTERMSIG(wstatus) == SIGALRM)
        return Status::Corrupt("GDCM took over " + std::to_string(limit_s) +
                               " s decoding the compressed pixel data of slice file " + s.file +
                               " (a damaged stream?)");
    if (WIFSIGNALED(wstatus) || !WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0 || reply->code < 0) {
        const std::string how =
            WIFSIGNALED(wstatus) ? "signal " + std::to_string(WTERMSIG(wstatus)) : "an exit";
        return Status::Corrupt("GDCM failed (" + how + ") decoding the compressed pixel data of slice file " +
                               s.file);
    }
    if (reply->code != 0) return Status(ErrorCode(reply->code), reply->message);
    std::memcpy(buffer.data(), reply + 1, buffer.size());
    return Status::Ok();
}

}  // namespace

Status decode_compressed(const Slice& s, std::vector<char>& buffer) {
    WVOL_RETURN_IF_ERROR(check_compressed_header(s));
    return decode_with_gdcm_isolated(s, buffer);
}

}  // namespace wvol::io::detail::dicom
