// wvol view's server: the request checks (token, Host, Origin), the limits (header bytes
// and fields, bodies, connections, slow clients) and the frame request's validation, each
// with a request that must be refused, and the routes' answers to valid requests.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include "frame_request.h"
#include "guard.h"
#include "viewer_fixture.h"

using namespace wvol;
using namespace wvol::test;

TEST_SUITE("viewer") {

TEST_CASE("viewer: tokens compare by length and every byte") {
    using viewer::detail::tokens_equal;
    CHECK(tokens_equal("abcdef", "abcdef"));
    CHECK_FALSE(tokens_equal("abcdef", "abcdeg"));
    CHECK_FALSE(tokens_equal("abcdef", "abcde"));
    CHECK_FALSE(tokens_equal("", "a"));
    const std::string t = viewer::detail::random_token();
    CHECK(t.size() == 64);
    CHECK(t != viewer::detail::random_token());
}

TEST_CASE("viewer: Host must name the listening address") {
    using viewer::detail::host_allowed;
    CHECK(host_allowed("127.0.0.1:8080", "127.0.0.1", 8080));
    CHECK(host_allowed("localhost:8080", "127.0.0.1", 8080));
    CHECK_FALSE(host_allowed("127.0.0.1:8081", "127.0.0.1", 8080));
    CHECK_FALSE(host_allowed("evil.example:8080", "127.0.0.1", 8080));
    CHECK_FALSE(host_allowed("127.0.0.1.evil.example:8080", "127.0.0.1", 8080));
    CHECK_FALSE(host_allowed("", "127.0.0.1", 8080));
    CHECK_FALSE(host_allowed("127.0.0.1", "127.0.0.1", 8080));
    // On a wildcard address any IP literal passes, never a DNS name (rebinding).
    CHECK(host_allowed("192.168.1.7:8080", "0.0.0.0", 8080));
    CHECK(host_allowed("[::1]:8080", "::", 8080));
    CHECK_FALSE(host_allowed("attacker.example:8080", "0.0.0.0", 8080));
    CHECK(host_allowed("[::1]:9", "::1", 9));
    CHECK_FALSE(host_allowed("::1:9", "::1", 9));
}

TEST_CASE("viewer: queries decode and refuse bad escapes") {
    std::map<std::string, std::string> q;
    REQUIRE(viewer::detail::parse_query("a=1&b=x%20y+z&&c", q));
    CHECK(q["a"] == "1");
    CHECK(q["b"] == "x y z");
    CHECK(q.count("c") == 1);
    CHECK_FALSE(viewer::detail::parse_query("a=%zz", q));
    CHECK_FALSE(viewer::detail::parse_query("a=%2", q));
    std::string many;
    for (int i = 0; i < 40; ++i) many += "k" + std::to_string(i) + "=1&";
    CHECK_FALSE(viewer::detail::parse_query(many, q));
}

TEST_CASE("viewer: absurd frame requests are refused field by field") {
    using viewer::detail::parse_frame_request;
    REQUIRE(parse_frame_request(ViewerFixture::frame_body(), 4096).ok());
    const char* bad[] = {
        "\"width\":100000",
        "\"width\":0",
        "\"height\":-5",
        "\"width\":1.5e308",
        "\"camera\":{\"eye\":[1e308,0,0],\"at\":[0,0,0],\"up\":[0,0,1]}",
        "\"camera\":{\"eye\":[0,0,0],\"at\":[1,0,0]}",
        "\"camera\":{\"eye\":[0,0,0],\"at\":[1,0,0],\"up\":[0,0]}",
        "\"camera\":{\"eye\":[0,0,0],\"at\":[1,0,0],\"up\":[0,0,1],\"fov\":0}",
        "\"camera\":{\"eye\":[0,0,0],\"at\":[1,0,0],\"up\":[0,0,1],\"fov\":180}",
        "\"camera\":{\"eye\":[0,0,0],\"at\":[1,0,0],\"up\":[0,0,1],\"ortho\":true,\"scale\":0}",
        "\"camera\":{\"eye\":[\"0\",0,0],\"at\":[1,0,0],\"up\":[0,0,1]}",
        "\"tf\":{\"color\":[[0,1,1,1]],\"opacity\":[]}",
        "\"tf\":{\"color\":[[0,2,1,1]],\"opacity\":[[0,1]]}",
        "\"tf\":{\"color\":[[0,1,1,1]],\"opacity\":[[10,1],[0,0.5]]}",
        "\"tf\":{\"color\":[[0,1,1,1]],\"opacity\":[[0,1]],\"unit\":0}",
        "\"tab\":\"../etc\"",
        "\"tab\":\"\"",
        "\"seq\":-1",
        "\"quality\":\"best\"",
        "\"volume\":\"0\"",
        "\"budget_ms\":0",
    };
    for (const char* patch : bad) {
        CAPTURE(patch);
        CHECK_FALSE(parse_frame_request(ViewerFixture::frame_body(patch), 4096).ok());
    }
    std::string many = "\"tf\":{\"color\":[[0,1,1,1]],\"opacity\":[";
    for (int i = 0; i < 1100; ++i) many += (i ? "," : "") + std::string("[") + std::to_string(i) + ",0.5]";
    CHECK_FALSE(parse_frame_request(ViewerFixture::frame_body(many + "]}"), 4096).ok());
    CHECK_FALSE(parse_frame_request("[1,2,3]", 4096).ok());
    CHECK_FALSE(parse_frame_request("{\"volume\":NaN}", 4096).ok());
    CHECK_FALSE(parse_frame_request(std::string(30000, '[') + std::string(30000, ']'), 4096).ok());
    CHECK_FALSE(parse_frame_request("", 4096).ok());
}

TEST_CASE("viewer: every request needs the token, the right Host and our Origin") {
    ViewerFixture f;
    const std::string t = kViewerToken;
    CHECK(raw_request(f.port, f.get("/?t=" + t)).status == 200);
    CHECK(raw_request(f.port, "GET / HTTP/1.1\r\nHost: " + f.host + "\r\n\r\n").status == 403);
    CHECK(raw_request(f.port, "GET /?t=" + t.substr(1) + " HTTP/1.1\r\nHost: " + f.host + "\r\n\r\n").status == 403);
    CHECK(raw_request(f.port, "GET /?t=" + t + "0 HTTP/1.1\r\nHost: " + f.host + "\r\n\r\n").status == 403);
    CHECK(raw_request(f.port, "GET /api/volumes HTTP/1.1\r\nHost: " + f.host + "\r\nX-Wvol-Token: nope\r\n\r\n").status ==
          403);
    // DNS rebinding: the page of evil.example resolved to 127.0.0.1 sends its own name.
    CHECK(raw_request(f.port, "GET /?t=" + t + " HTTP/1.1\r\nHost: evil.example:" + std::to_string(f.port) + "\r\n\r\n")
              .status == 403);
    CHECK(raw_request(f.port, "GET /?t=" + t + " HTTP/1.0\r\n\r\n").status == 403);
    std::string cross = f.post("/api/frame", ViewerFixture::frame_body());
    cross.insert(cross.find("\r\n") + 2, "Origin: http://evil.example\r\n");
    CHECK(raw_request(f.port, cross).status == 403);
    const RawResponse page = raw_request(f.port, f.get("/?t=" + t));
    CHECK(page.header("Content-Security-Policy").find("default-src 'none'") == 0);
    CHECK_FALSE(page.has_header("access-control-allow-origin"));
    const RawResponse preflight = raw_request(
        f.port, "OPTIONS /api/frame HTTP/1.1\r\nHost: " + f.host + "\r\nOrigin: http://evil.example\r\n\r\n");
    CHECK(preflight.status == 403);
    CHECK_FALSE(preflight.has_header("access-control-allow-origin"));
}

TEST_CASE("viewer: no request names a file on disk") {
    ViewerFixture f;
    for (const char* target : {"/../../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "//etc/passwd",
                               "/api/../../etc/passwd", "/ball.wvol", "/api/volumes/../../etc/passwd"}) {
        CAPTURE(target);
        const RawResponse r = raw_request(f.port, f.get(target));
        CHECK(r.status == 404);
        CHECK(r.body.find("root:") == std::string::npos);
    }
    for (const char* target : {"/api/slice?v=../../etc/passwd&axis=axial&i=0", "/api/slice?v=1&axis=axial&i=0",
                               "/api/slice?v=0&axis=/etc/passwd&i=0", "/api/slice?v=0&axis=axial&i=99999",
                               "/api/slice?v=0&axis=axial&i=-1", "/api/histogram?v=%00", "/api/slice?v=0&i=%zz"}) {
        CAPTURE(target);
        CHECK(raw_request(f.port, f.get(target)).status == 400);
    }
}

TEST_CASE("viewer: oversized and malformed requests get a 4xx and the server goes on") {
    viewer::ViewerOptions o;
    o.read_timeout_s = 1;
    o.max_connections = 8;
    ViewerFixture f(o);
    const std::string head = "GET /api/volumes HTTP/1.1\r\nHost: " + f.host + "\r\nX-Wvol-Token: " + kViewerToken;
    CHECK(raw_request(f.port, head + "\r\nX-Big: " + std::string(20000, 'a') + "\r\n\r\n").status == 431);
    std::string fields;
    for (int i = 0; i < 100; ++i) fields += "\r\nX-F" + std::to_string(i) + ": 1";
    CHECK(raw_request(f.port, head + fields + "\r\n\r\n").status == 431);
    CHECK(raw_request(f.port, "GET /" + std::string(20000, 'a') + " HTTP/1.1\r\nHost: " + f.host + "\r\n\r\n").status ==
          431);
    // A body above the server's cap is refused from its Content-Length, before it is sent.
    CHECK(raw_request(f.port, "POST /api/frame HTTP/1.1\r\nHost: " + f.host + "\r\nX-Wvol-Token: " + kViewerToken +
                                  "\r\nContent-Length: 50000000\r\n\r\n")
              .status == 413);
    CHECK(raw_request(f.port, f.post("/api/frame", std::string(100000, ' '))).status == 413);
    CHECK(raw_request(f.port, f.post("/api/tf", std::string(300000, ' '))).status == 413);
    CHECK(raw_request(f.port, f.post("/api/frame", "{not json")).status == 400);
    CHECK(raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body("\"width\":100000"))).status == 400);
    // Reaches the renderer's own checks: eye on the target, up along the view.
    CHECK(raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body(
                                                       "\"camera\":{\"eye\":[1,2,3],\"at\":[1,2,3],\"up\":[0,0,1]}")))
              .status == 400);
    CHECK(raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body(
                                                       "\"camera\":{\"eye\":[0,0,0],\"at\":[0,0,5],\"up\":[0,0,1]}")))
              .status == 400);
    CHECK(raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body(
                                                       "\"camera\":{\"eye\":[0,0,0],\"at\":[0,0,5],\"up\":[0,0,0]}")))
              .status == 400);
    CHECK(raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body("\"volume\":3"))).status == 400);
    CHECK(raw_request(f.port, f.post("/api/tf", "<VolumeProperties><broken")).status == 400);
    CHECK(raw_request(f.port, f.post("/api/nothing", "{}")).status == 405);
    CHECK(raw_request(f.port, "DELETE / HTTP/1.1\r\nHost: " + f.host + "\r\nX-Wvol-Token: " + kViewerToken + "\r\n\r\n")
              .status == 405);
    CHECK(raw_request(f.port, std::string("\x01\x02 GARBAGE\r\n\r\n", 14)).status == 400);
    CHECK(raw_request(f.port, "GET / HTTP/9.9\r\n\r\n").status == 400);
    // A slow client is cut off after the read timeout, answering nothing.
    {
        RawSocket slow(f.port);
        REQUIRE(slow.send("GET /api/volumes HTTP/1.1\r\nHost: "));
        const auto t0 = std::chrono::steady_clock::now();
        const RawResponse r = slow.read(5);
        CHECK(r.closed);
        CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(3));
    }
    // Connections above the cap are answered 503 and closed; the held ones still work.
    {
        std::vector<std::unique_ptr<RawSocket>> held;
        for (int i = 0; i < 8; ++i) held.push_back(std::make_unique<RawSocket>(f.port));
        // The server takes the held connections in its own time (seconds under a sanitizer
        // on a loaded machine): until it has, a ninth is still served.
        int status = 0;
        for (int tries = 0; tries < 50 && status != 503; ++tries) {
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
            status = raw_request(f.port, f.get("/api/volumes")).status;
        }
        CHECK(status == 503);
        REQUIRE(held[0]->send(f.get("/api/volumes")));
        CHECK(held[0]->read().status == 200);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    CHECK(raw_request(f.port, f.get("/api/volumes")).status == 200);
}

TEST_CASE("viewer: routes answer valid requests") {
    ViewerFixture f;
    const RawResponse volumes = raw_request(f.port, f.get("/api/volumes"));
    REQUIRE(volumes.status == 200);
    const auto facts = nlohmann::json::parse(volumes.body);
    REQUIRE(facts.size() == 1);
    CHECK(facts[0]["dims"] == nlohmann::json({48, 40, 36}));
    CHECK(facts[0]["slices"]["axial"]["count"] == 36);
    CHECK(facts[0]["views"].contains("front"));

    const RawResponse h = raw_request(f.port, f.get("/api/histogram?v=0"));
    REQUIRE(h.status == 200);
    uint64_t total = 0;
    const auto histogram = nlohmann::json::parse(h.body);
    for (uint64_t c : histogram["counts"]) total += c;
    CHECK(total == 48u * 40u * 36u);

    const RawResponse s = raw_request(f.port, f.get("/api/slice?v=0&axis=axial&i=18"));
    REQUIRE(s.status == 200);
    CHECK(s.header("X-Wvol-Type") == "i16");
    CHECK(s.body.size() == size_t(std::stoul(s.header("X-Wvol-Width")) * std::stoul(s.header("X-Wvol-Height")) * 2));

    const RawResponse still = raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body()));
    REQUIRE(still.status == 200);
    CHECK(still.header("Content-Type") == "image/png");
    CHECK(still.body.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0);
    CHECK(nlohmann::json::parse(still.header("X-Wvol-Stats"))["samples"].get<uint64_t>() > 0);
    const RawResponse moving =
        raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body("", "moving", 2)));
    REQUIRE(moving.status == 200);
    CHECK(moving.header("Content-Type") == "image/jpeg");
    CHECK(moving.body.compare(0, 3, "\xff\xd8\xff") == 0);
    // An older request of the same tab than one already seen is dropped unrendered.
    CHECK(raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body("", "still", 1))).status == 409);

    const RawResponse presets = raw_request(f.port, f.get("/api/presets"));
    REQUIRE(presets.status == 200);
    CHECK(nlohmann::json::parse(presets.body).size() >= 3);
    const std::string paraview = R"([{"Name":"x","RGBPoints":[0,0,0,0,1,1,1,1],"Points":[0,0,0.5,0,1,1,0.5,0]}])";
    const RawResponse tf = raw_request(f.port, f.post("/api/tf", paraview));
    REQUIRE(tf.status == 200);
    CHECK(nlohmann::json::parse(tf.body)["name"] == "x");
}

}  // TEST_SUITE

TEST_CASE("viewer: a tab's newer request cancels its frame in flight") {
    viewer::ViewerOptions o;
    o.max_image_side = 4096;
    ViewerFixture f(o);
    // A 4096^2 still takes far longer than the request that overtakes it (the ball renders
    // 64^2 in about a millisecond); the first must come back superseded, unfinished.
    const std::string big = ViewerFixture::frame_body("\"width\":4096,\"height\":4096", "still", 10, "tab");
    RawSocket first(f.port);
    REQUIRE(first.send(f.post("/api/frame", big)));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const auto t0 = std::chrono::steady_clock::now();
    const RawResponse newer = raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body("", "still", 11, "tab")));
    const RawResponse older = first.read(60);
    CHECK(newer.status == 200);
    CHECK(older.status == 409);
    CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5));
    // Another tab's frame is not cancelled by it.
    RawSocket other(f.port);
    REQUIRE(other.send(f.post("/api/frame", ViewerFixture::frame_body("\"width\":512,\"height\":512", "still", 1, "b"))));
    CHECK(raw_request(f.port, f.post("/api/frame", ViewerFixture::frame_body("", "still", 12, "tab"))).status == 200);
    CHECK(other.read(60).status == 200);
}
