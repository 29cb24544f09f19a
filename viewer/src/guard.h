// The checks every request passes before it reaches a route: the token and the Host.
#pragma once

#include <map>
#include <string>
#include <string_view>

namespace wvol::viewer::detail {

// 32 random bytes from the OS, as 64 hex digits.
std::string random_token();

// Equal length and bytes, in time that depends only on the lengths.
bool tokens_equal(std::string_view a, std::string_view b);

// Whether `host` (the Host header) names this server: "127.0.0.1:PORT" or
// "localhost:PORT" on a loopback address, the address itself on another, and on a
// wildcard address (0.0.0.0, ::) any IP literal with the port. A DNS name other than
// localhost never passes: a page that rebinds its name to 127.0.0.1 still sends its name.
bool host_allowed(std::string_view host, const std::string& listen, unsigned port);

// "a=1&b=x%20y" -> {a: "1", b: "x y"}; later duplicates are ignored. False on a bad
// escape or more than 32 pairs.
bool parse_query(std::string_view query, std::map<std::string, std::string>& out);

}  // namespace wvol::viewer::detail
