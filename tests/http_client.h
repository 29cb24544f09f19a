// A raw HTTP/1.1 client over a blocking socket, for the viewer's tests: it sends exactly
// the bytes given (malformed ones too) and reads one response.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <string>

namespace wvol::test {

struct RawResponse {
    int status = 0;  // 0: no status line (closed or timed out)
    std::string head, body;
    bool closed = false;  // the server closed the connection
    bool has_header(const std::string& lower_name) const {
        std::string h;
        for (char c : head) h += char(std::tolower(static_cast<unsigned char>(c)));
        return h.find("\r\n" + lower_name + ":") != std::string::npos;
    }
    std::string header(const std::string& name) const {
        const size_t at = head.find("\r\n" + name + ": ");
        if (at == std::string::npos) return "";
        const size_t start = at + name.size() + 4, end = head.find("\r\n", start);
        return head.substr(start, end - start);
    }
};

class RawSocket {
public:
    explicit RawSocket(uint16_t port) {
        fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(port);
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
            ::close(fd_);
            fd_ = -1;
        }
    }
    ~RawSocket() {
        if (fd_ >= 0) ::close(fd_);
    }
    RawSocket(const RawSocket&) = delete;
    RawSocket& operator=(const RawSocket&) = delete;
    bool ok() const { return fd_ >= 0; }

    bool send(const std::string& bytes) {
        size_t done = 0;
        while (done < bytes.size()) {
            const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
            if (n <= 0) return false;
            done += size_t(n);
        }
        return true;
    }

    // Reads one response (by Content-Length), waiting at most `timeout_s` in all.
    RawResponse read(double timeout_s = 10) {
        RawResponse r;
        std::string data;
        const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
        size_t want = std::string::npos;
        for (;;) {
            const size_t head_end = data.find("\r\n\r\n");
            if (head_end != std::string::npos && want == std::string::npos) {
                r.head = data.substr(0, head_end + 2);
                if (r.head.size() > 12) r.status = std::atoi(r.head.c_str() + 9);
                const std::string len = r.header("Content-Length");
                want = head_end + 4 + (len.empty() ? 0 : std::stoull(len));
            }
            if (want != std::string::npos && data.size() >= want) {
                r.body = data.substr(r.head.size() + 2, want - r.head.size() - 2);
                return r;
            }
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
            if (left.count() <= 0) return r;
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, int(left.count())) <= 0) return r;
            char buf[65536];
            const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
            if (n <= 0) {
                r.closed = true;
                return r;
            }
            data.append(buf, size_t(n));
        }
    }

private:
    int fd_ = -1;
};

// One request on a fresh connection.
inline RawResponse raw_request(uint16_t port, const std::string& bytes, double timeout_s = 10) {
    RawSocket s(port);
    if (!s.ok() || !s.send(bytes)) return {};
    return s.read(timeout_s);
}

}  // namespace wvol::test
