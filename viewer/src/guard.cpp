#include "guard.h"

#include <arpa/inet.h>

#include <cstdio>
#include <random>

namespace wvol::viewer::detail {

std::string random_token() {
    std::random_device os;  // /dev/urandom on Linux
    std::string hex;
    for (int i = 0; i < 8; ++i) {
        char word[9];
        std::snprintf(word, sizeof word, "%08x", unsigned(os()));
        hex += word;
    }
    return hex;
}

bool tokens_equal(std::string_view a, std::string_view b) {
    if (a.size() != b.size()) return false;
    unsigned char diff = 0;
    for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
    return diff == 0;
}

namespace {

bool is_ip_literal(std::string_view name) {
    const bool bracketed = name.size() > 2 && name.front() == '[' && name.back() == ']';
    const std::string text(bracketed ? name.substr(1, name.size() - 2) : name);
    unsigned char address[16];
    return bracketed ? inet_pton(AF_INET6, text.c_str(), address) == 1 : inet_pton(AF_INET, text.c_str(), address) == 1;
}

}  // namespace

bool host_allowed(std::string_view host, const std::string& listen, unsigned port) {
    std::string suffix = std::to_string(port);
    suffix.insert(suffix.begin(), ':');
    if (host.size() <= suffix.size() || host.substr(host.size() - suffix.size()) != suffix) return false;
    const std::string_view name = host.substr(0, host.size() - suffix.size());
    const bool wildcard = listen == "0.0.0.0" || listen == "::";
    const bool loopback = listen.rfind("127.", 0) == 0 || listen == "::1";
    if (name == "localhost") return loopback || wildcard;
    if (wildcard) return is_ip_literal(name);
    if (listen.find(':') != std::string::npos)
        return name.size() == listen.size() + 2 && name.front() == '[' && name.back() == ']' &&
               name.substr(1, listen.size()) == listen;
    return name == listen;
}

namespace {

int hex_value(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

bool percent_decode(std::string_view in, std::string& out) {
    out.clear();
    for (size_t i = 0; i < in.size(); ++i) {
        if (in[i] == '+') {
            out += ' ';
        } else if (in[i] == '%') {
            if (i + 2 >= in.size()) return false;
            const int hi = hex_value(in[i + 1]), lo = hex_value(in[i + 2]);
            if (hi < 0 || lo < 0) return false;
            out += char(hi * 16 + lo);
            i += 2;
        } else {
            out += in[i];
        }
    }
    return true;
}

}  // namespace

bool parse_query(std::string_view query, std::map<std::string, std::string>& out) {
    out.clear();
    int pairs = 0;
    while (!query.empty()) {
        const size_t amp = query.find('&');
        const std::string_view pair = query.substr(0, amp);
        query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
        if (pair.empty()) continue;
        if (++pairs > 32) return false;
        const size_t eq = pair.find('=');
        std::string key, value;
        if (!percent_decode(pair.substr(0, eq), key)) return false;
        if (eq != std::string_view::npos && !percent_decode(pair.substr(eq + 1), value)) return false;
        out.emplace(std::move(key), std::move(value));
    }
    return true;
}

}  // namespace wvol::viewer::detail
