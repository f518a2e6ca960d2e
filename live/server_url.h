#pragma once
// The URLs of the stream servers: "SCHEME://[ADDR][:PORT][?key=value&...]" (vrpn://, natnet://), the
// address to bind, an optional port and the query, with errors that name the URL and the field.

#include <string>
#include <utility>
#include <vector>

namespace glint::live {

struct ServerUrl {
  std::string address;                                     // empty: not given
  int port = -1;                                           // -1: not given
  std::vector<std::pair<std::string, std::string>> query;  // in order; a key without '=' has an empty value
};

// Splits `url`, which must start with `scheme` ("vrpn"); the port, when given, must be in 0..65535.
// Throws glint::Error naming the URL and what was expected.
ServerUrl ParseServerUrl(const std::string& url, const std::string& scheme);

// `text` as a whole decimal number in [lo, hi], else a glint::Error naming the URL and the field.
int ParseUrlInt(const std::string& url, const std::string& field, const std::string& text, int lo, int hi);

// Throws glint::Error "stream URL 'URL': WHAT".
[[noreturn]] void BadServerUrl(const std::string& url, const std::string& what);

// The `frame` key: "zup" (false) or "yup" (true), else a glint::Error naming the URL.
bool ParseYUp(const std::string& url, const std::string& value);

// "SCHEME://ADDR:PORT" followed by "?a=1&b=2" for the items added.
std::string WriteServerUrl(const std::string& scheme,
                           const std::string& address,
                           int port,
                           const std::vector<std::string>& items);

}  // namespace glint::live
