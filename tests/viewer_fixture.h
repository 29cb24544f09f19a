// A `wvol view` server in the test process, on a small synthetic CT-like volume, for the
// viewer's request tests and its stress test.
#pragma once

#include <cmath>
#include <memory>
#include <string>
#include <thread>

#include <doctest/doctest.h>

#include "http_client.h"
#include "temp_dir.h"
#include "test_util.h"
#include "wvol/viewer.h"

namespace wvol::test {

inline const std::string kViewerToken = "0123456789abcdef0123456789abcdef";

// A 48 x 40 x 36 head-like ball: air, skin-valued shell, bone-valued core (i16, HU).
inline std::string write_ball_volume(const TempDir& dir) {
    const Dims d{48, 40, 36};
    std::vector<int16_t> v(d.count());
    for (uint32_t z = 0; z < d.z; ++z)
        for (uint32_t y = 0; y < d.y; ++y)
            for (uint32_t x = 0; x < d.x; ++x) {
                const double r = std::hypot(x - 24.0, y - 20.0, (z - 18.0) * 1.2);
                v[(uint64_t(z) * d.y + y) * d.x + x] = int16_t(r < 9 ? 900 : r < 15 ? 40 : -1000);
            }
    VolumeView view = view_of(v, VoxelType::kI16, d);
    view.spacing[2] = 1.5;
    auto e = encode(view, lossy(10));
    REQUIRE(e.ok());
    return dir.write("ball.wvol", std::string(e->bytes.begin(), e->bytes.end()));
}

class ViewerFixture {
public:
    explicit ViewerFixture(viewer::ViewerOptions o = {}) {
        o.files = {write_ball_volume(dir)};
        o.token = kViewerToken;
        o.threads = 2;
        auto v = viewer::Viewer::open(o);
        REQUIRE_MESSAGE(v.ok(), v.status().message());
        viewer_ = std::move(*v);
        thread_ = std::thread([this] { viewer_->serve(); });
        port = viewer_->port();
        host = "127.0.0.1:" + std::to_string(port);
    }
    ~ViewerFixture() {
        viewer_->stop();
        thread_.join();
    }
    // A complete request with Host and token.
    std::string get(const std::string& target) const {
        return "GET " + target + " HTTP/1.1\r\nHost: " + host + "\r\nX-Wvol-Token: " + kViewerToken + "\r\n\r\n";
    }
    std::string post(const std::string& target, const std::string& body) const {
        return "POST " + target + " HTTP/1.1\r\nHost: " + host + "\r\nX-Wvol-Token: " + kViewerToken +
               "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" +
               body;
    }
    // A valid frame request body; `patch` ("key":value) is appended, and of duplicate keys
    // nlohmann keeps the last, so a test overrides one field at a time.
    static std::string frame_body(const std::string& patch = "", const std::string& quality = "still",
                                  uint64_t seq = 1, const std::string& tab = "t1") {
        std::string b = "{\"volume\":0,\"tab\":\"" + tab + "\",\"seq\":" + std::to_string(seq) + ",\"quality\":\"" +
                        quality +
                        "\",\"width\":64,\"height\":64,\"budget_ms\":30,"
                        "\"camera\":{\"eye\":[23.5,-150,26.25],\"at\":[23.5,19.5,26.25],\"up\":[0,0,1],\"fov\":30},"
                        "\"tf\":{\"name\":\"t\",\"color\":[[-1000,0,0,0],[0,0.9,0.7,0.6],[1000,1,1,1]],"
                        "\"opacity\":[[-1000,0],[0,0.2],[1000,0.9]]}";
        if (!patch.empty()) b += "," + patch;
        return b + "}";
    }

    TempDir dir{"wvol_viewer"};
    uint16_t port = 0;
    std::string host;

private:
    std::unique_ptr<viewer::Viewer> viewer_;
    std::thread thread_;
};

}  // namespace wvol::test
