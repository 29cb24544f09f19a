// A small HTTP/1.1 server over Boost.Beast, built shut: bounded header bytes and fields,
// bounded bodies, a deadline on every read and write (slow clients are cut off), a cap on
// connections. It knows nothing of the viewer: each parsed request goes to one handler.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "wvol/status.h"

namespace wvol::viewer::detail {

struct HttpRequest {
    std::string method;  // "GET", "POST", ...
    std::string path;    // the target before '?', percent-decoding not applied
    std::string query;   // after '?', raw
    std::vector<std::pair<std::string, std::string>> headers;  // names lower-cased
    std::string body;
    // The first value of header `name` (lower case), or "" when absent.
    const std::string& header(const std::string& name) const;
};

struct HttpResponse {
    int status = 200;
    std::string content_type = "text/plain; charset=utf-8";
    std::string body;
    std::vector<std::pair<std::string, std::string>> headers;
};

HttpResponse text_response(int status, std::string message);

struct HttpLimits {
    uint32_t max_header_bytes = 16 * 1024;  // request line and all fields
    uint32_t max_header_fields = 64;
    uint32_t max_body_bytes = 1 << 20;
    uint32_t max_connections = 128;
    double read_timeout_s = 10;   // to read one whole request, idle keep-alive included
    double write_timeout_s = 10;  // to write one whole response
};

using HttpHandler = std::function<HttpResponse(const HttpRequest&)>;

class HttpServer {
public:
    // Binds `address` (an IP literal) and `port` (0: any free one); serves nothing until run().
    static Result<std::unique_ptr<HttpServer>> bind(const std::string& address, uint16_t port,
                                                    const HttpLimits& limits, HttpHandler handler);
    ~HttpServer();
    uint16_t port() const;
    // Accepts and serves until stop(); each connection on its own thread.
    void run();
    // From any thread (a signal waiter): stops accepting, cuts every connection and makes
    // run() return once their threads are done.
    void stop();

    struct Impl;

private:
    explicit HttpServer(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace wvol::viewer::detail
