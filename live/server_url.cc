#include "live/server_url.h"

#include <cerrno>
#include <cstdlib>

#include "core/error.h"

namespace glint::live {

void BadServerUrl(const std::string& url, const std::string& what) { throw Error("stream URL '" + url + "': " + what); }

int ParseUrlInt(const std::string& url, const std::string& field, const std::string& text, int lo, int hi) {
  char* end = nullptr;
  errno = 0;
  const long v = text.empty() ? 0 : std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0 || v < lo || v > hi) {
    BadServerUrl(url,
                 field + " '" + text + "' is not a whole number in " + std::to_string(lo) + ".." + std::to_string(hi));
  }
  return static_cast<int>(v);
}

bool ParseYUp(const std::string& url, const std::string& value) {
  if (value != "zup" && value != "yup") BadServerUrl(url, "frame '" + value + "': expected zup or yup");
  return value == "yup";
}

std::string WriteServerUrl(const std::string& scheme,
                           const std::string& address,
                           int port,
                           const std::vector<std::string>& items) {
  std::string url = scheme + "://" + address + ":" + std::to_string(port);
  for (size_t i = 0; i < items.size(); ++i) url += (i == 0 ? "?" : "&") + items[i];
  return url;
}

ServerUrl ParseServerUrl(const std::string& url, const std::string& scheme) {
  const std::string prefix = scheme + "://";
  if (url.compare(0, prefix.size(), prefix) != 0) BadServerUrl(url, "expected " + prefix + "[ADDR][:PORT]");
  ServerUrl u;
  std::string rest = url.substr(prefix.size());
  const size_t question = rest.find('?');
  const std::string query = question == std::string::npos ? "" : rest.substr(question + 1);
  rest = rest.substr(0, question);
  const size_t colon = rest.find(':');
  if (colon != std::string::npos) {
    if (rest.find(':', colon + 1) != std::string::npos) BadServerUrl(url, "expected ADDR:PORT (IPv4 only)");
    u.port = ParseUrlInt(url, "port", rest.substr(colon + 1), 0, 65535);
    rest = rest.substr(0, colon);
  }
  u.address = rest;
  size_t begin = 0;
  while (begin < query.size()) {
    const size_t end = std::min(query.find('&', begin), query.size());
    const std::string item = query.substr(begin, end - begin);
    begin = end + 1;
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    u.query.emplace_back(item.substr(0, eq), eq == std::string::npos ? "" : item.substr(eq + 1));
  }
  return u;
}

}  // namespace glint::live
