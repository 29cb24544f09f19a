// wvol view: a local web server that renders a compressed volume as the user drags.
//
// The page and everything it loads come from this library (no CDN, no network). Frames
// are rendered from the .wvol on request: under a frame budget, at reduced resolution and
// with the automatic level of detail while the camera moves (JPEG), at full quality when
// it stops (PNG, the same pixels `wvol render` writes). Each browser tab has its own camera
// (renderers are pooled, one per frame in flight); a tab's new frame request cancels the
// one it has in flight.
// Slices (axial, coronal, sagittal, in the patient frame) are decoded through random
// access, only the cells the plane crosses.
//
// Built shut: it binds 127.0.0.1 unless told otherwise; every request must carry the
// secret token of the printed URL (compared in constant time); a Host header other than
// the listening address (or, on a wildcard address, an IP literal) is refused, against
// DNS rebinding; no CORS; it serves only the files it was given, and no request names a
// path. Request sizes, header fields, connections, tabs and frames in flight are capped,
// slow clients are cut off, and malformed requests get a 4xx.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wvol/status.h"

namespace wvol::viewer {

struct ViewerOptions {
    std::vector<std::string> files;  // .wvol files, at least one
    std::string listen = "127.0.0.1";
    uint16_t port = 0;               // 0: any free port
    int threads = 0;                 // render threads per frame, 0: all cores
    uint32_t max_connections = 128;
    uint32_t max_tabs = 256;         // tabs tracked; the least recently used idle one is forgotten
    uint32_t max_frames_in_flight = 2;  // renders at once over all tabs
    uint32_t max_image_side = 4096;  // frame requests above it are refused
    double read_timeout_s = 10;      // to send one whole request; slower clients are cut off
    // For tests: a fixed token instead of a random one (at least 16 characters).
    std::string token;
};

class Viewer {
public:
    // Opens every file (errors name the file) and binds the address.
    static Result<std::unique_ptr<Viewer>> open(const ViewerOptions& options);
    ~Viewer();

    uint16_t port() const;
    // http://ADDRESS:PORT/?t=TOKEN, for the address it listens on (a wildcard address is
    // shown as 127.0.0.1).
    std::string url() const;
    // Serves until stop().
    void serve();
    // From any thread; serve() returns when the connections are closed.
    void stop();

    struct Impl;

private:
    explicit Viewer(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace wvol::viewer
