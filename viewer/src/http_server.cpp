#include "http_server.h"

#include <sys/socket.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <thread>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

namespace wvol::viewer::detail {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

const std::string& HttpRequest::header(const std::string& name) const {
    static const std::string none;
    for (const auto& h : headers)
        if (h.first == name) return h.second;
    return none;
}

HttpResponse text_response(int status, std::string message) {
    HttpResponse r;
    r.status = status;
    r.body = std::move(message);
    r.body += '\n';
    return r;
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr int64_t kNoDeadline = std::numeric_limits<int64_t>::max();

int64_t now_ns() { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(); }

// A live connection as the reaper sees it. Blocking Asio reads ignore SO_RCVTIMEO (they
// poll again), so deadlines are kept here and enforced by shutting the socket down, which
// makes the blocked read or write return.
struct Connection {
    int fd;
    std::atomic<int64_t> deadline{kNoDeadline};
    explicit Connection(int f) : fd(f) {}
    void arm(double seconds) { deadline = now_ns() + int64_t(seconds * 1e9); }
    void disarm() { deadline = kNoDeadline; }
};

}  // namespace

struct HttpServer::Impl {
    net::io_context ioc;
    tcp::acceptor acceptor{ioc};
    HttpLimits limits;
    HttpHandler handler;

    std::mutex mutex;
    std::condition_variable changed;
    std::vector<std::shared_ptr<Connection>> live;
    int threads = 0;
    bool stopping = false;
    std::thread reaper;

    void reap();
    void serve(tcp::socket& socket, Connection& conn);
    void refuse(tcp::socket& socket, int status, const char* why) const;
    void send(tcp::socket& socket, Connection& conn, const HttpResponse& r, unsigned version, bool keep_alive,
              beast::error_code& ec) const;
};

void HttpServer::Impl::reap() {
    std::unique_lock lock(mutex);
    while (!stopping) {
        changed.wait_for(lock, std::chrono::milliseconds(100));
        const int64_t t = now_ns();
        for (auto& c : live) {
            if (c->deadline.load() < t) {
                ::shutdown(c->fd, SHUT_RDWR);  // under the lock: the fd is still this socket's
                c->disarm();
            }
        }
    }
}

namespace {

// The status a parse failure earns, or 0 where the peer went away (nothing to answer).
int parse_error_status(const beast::error_code& ec) {
    if (ec == http::error::header_limit) return 431;
    if (ec == http::error::body_limit) return 413;
    if (ec == http::error::end_of_stream || ec == http::error::partial_message) return 0;
    if (ec.category() == http::make_error_code(http::error::bad_target).category()) return 400;
    return 0;
}

HttpRequest to_request(const http::request<http::string_body>& m) {
    HttpRequest r;
    r.method = std::string(m.method_string());
    const std::string target(m.target());
    const size_t q = target.find('?');
    r.path = target.substr(0, q);
    if (q != std::string::npos) r.query = target.substr(q + 1);
    for (const auto& f : m) {
        std::string name(f.name_string());
        std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return char(std::tolower(c)); });
        r.headers.emplace_back(std::move(name), std::string(f.value()));
    }
    r.body = m.body();
    return r;
}

}  // namespace

void HttpServer::Impl::send(tcp::socket& socket, Connection& conn, const HttpResponse& r, unsigned version,
                            bool keep_alive, beast::error_code& ec) const {
    http::response<http::string_body> res{http::status(unsigned(r.status)), version};
    res.set(http::field::content_type, r.content_type);
    // Nothing here is for caches, frames of other sites or guessing at types.
    res.set(http::field::cache_control, "no-store");
    res.set("X-Content-Type-Options", "nosniff");
    res.set("X-Frame-Options", "DENY");
    res.set("Referrer-Policy", "no-referrer");
    for (const auto& h : r.headers) res.set(h.first, h.second);
    res.body() = r.body;
    res.keep_alive(keep_alive);
    res.prepare_payload();
    conn.arm(limits.write_timeout_s);
    http::write(socket, res, ec);
    conn.disarm();
}

void HttpServer::Impl::refuse(tcp::socket& socket, int status, const char* why) const {
    Connection unwatched(socket.native_handle());
    beast::error_code ec;
    send(socket, unwatched, text_response(status, why), 11, false, ec);
}

void HttpServer::Impl::serve(tcp::socket& socket, Connection& conn) {
    beast::flat_buffer buffer(size_t(limits.max_header_bytes) + limits.max_body_bytes);
    for (;;) {
        http::request_parser<http::string_body> parser;
        parser.header_limit(limits.max_header_bytes);
        parser.body_limit(limits.max_body_bytes);
        beast::error_code ec;
        conn.arm(limits.read_timeout_s);
        http::read(socket, buffer, parser, ec);
        conn.disarm();
        if (ec) {
            if (const int status = parse_error_status(ec)) refuse(socket, status, "malformed or oversized request");
            return;
        }
        const auto& message = parser.get();
        if (size_t(std::distance(message.begin(), message.end())) > limits.max_header_fields) {
            refuse(socket, 431, "too many header fields");
            return;
        }
        HttpResponse response;
        try {
            response = handler(to_request(message));
        } catch (const std::exception&) {
            response = text_response(500, "internal error");
        }
        const bool keep = message.keep_alive();
        send(socket, conn, response, message.version(), keep, ec);
        if (ec || !keep) return;
    }
}

HttpServer::HttpServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

HttpServer::~HttpServer() {
    stop();
    if (impl_->reaper.joinable()) impl_->reaper.join();
}

Result<std::unique_ptr<HttpServer>> HttpServer::bind(const std::string& address, uint16_t port,
                                                    const HttpLimits& limits, HttpHandler handler) {
    auto impl = std::make_unique<Impl>();
    impl->limits = limits;
    impl->handler = std::move(handler);
    beast::error_code ec;
    const auto ip = net::ip::make_address(address, ec);
    if (ec) return Status(ErrorCode::kInvalidArgument, "'" + address + "' is not an IP address");
    const tcp::endpoint endpoint(ip, port);
    auto& a = impl->acceptor;
    a.open(endpoint.protocol(), ec);
    if (!ec) a.set_option(net::socket_base::reuse_address(true), ec);
    if (!ec) a.bind(endpoint, ec);
    if (!ec) a.listen(net::socket_base::max_listen_connections, ec);
    if (ec)
        return Status(ErrorCode::kIo, "cannot listen on " + address + ":" + std::to_string(port) + ": " + ec.message());
    Impl* raw = impl.get();
    impl->reaper = std::thread([raw] { raw->reap(); });
    return std::unique_ptr<HttpServer>(new HttpServer(std::move(impl)));
}

uint16_t HttpServer::port() const { return impl_->acceptor.local_endpoint().port(); }

void HttpServer::run() {
    Impl& s = *impl_;
    for (;;) {
        tcp::socket socket(s.ioc);
        beast::error_code ec;
        s.acceptor.accept(socket, ec);
        {
            std::lock_guard lock(s.mutex);
            if (s.stopping) break;
        }
        if (ec) {  // out of descriptors, a reset before accept: wait a little, go on
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            continue;
        }
        std::unique_lock lock(s.mutex);
        if (s.live.size() >= s.limits.max_connections) {
            lock.unlock();
            s.refuse(socket, 503, "too many connections");
            continue;
        }
        auto conn = std::make_shared<Connection>(socket.native_handle());
        s.live.push_back(conn);
        ++s.threads;
        lock.unlock();
        try {
            std::thread([&s, conn, sock = std::move(socket)]() mutable {
                s.serve(sock, *conn);
                {
                    std::lock_guard guard(s.mutex);
                    s.live.erase(std::find(s.live.begin(), s.live.end(), conn));
                }
                beast::error_code ignored;
                sock.shutdown(tcp::socket::shutdown_both, ignored);
                sock.close(ignored);
                std::lock_guard guard(s.mutex);
                --s.threads;
                s.changed.notify_all();
            }).detach();
        } catch (const std::system_error&) {  // no thread to be had: drop this one
            std::lock_guard guard(s.mutex);
            s.live.erase(std::find(s.live.begin(), s.live.end(), conn));
            --s.threads;
        }
    }
    std::unique_lock lock(s.mutex);
    s.changed.wait(lock, [&] { return s.threads == 0; });
}

void HttpServer::stop() {
    Impl& s = *impl_;
    std::lock_guard lock(s.mutex);
    if (s.stopping) return;
    s.stopping = true;
    ::shutdown(s.acceptor.native_handle(), SHUT_RDWR);  // wakes the blocked accept()
    for (auto& c : s.live) ::shutdown(c->fd, SHUT_RDWR);
    s.changed.notify_all();
}

}  // namespace wvol::viewer::detail
