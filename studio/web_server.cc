#include "studio/web_server.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <thread>

#include <civetweb.h>
#include <dlfcn.h>
#include <pthread.h>
#include <sys/random.h>

#include "core/error.h"

// civetweb (1.15, as Debian builds it) starts its threads with 100 KiB of stack, and glibc carves a
// thread's static TLS out of its stack (glibc bug 11787): the libraries glint links hold ~60 KiB of
// it (glog, metis), which leaves too little for civetweb's own WebSocket handshake (it overflows in
// vsnprintf). So every stack size asked for in this process is raised to at least 1 MiB; the call
// otherwise goes to glibc's function (the executable's definition interposes on the shared library's).
extern "C" int pthread_attr_setstacksize(pthread_attr_t* attr, size_t size) {
  using Fn = int (*)(pthread_attr_t*, size_t);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "pthread_attr_setstacksize"));
  if (!real) return EINVAL;
  return real(attr, std::max<size_t>(size, size_t{1} << 20));
}

namespace glint::studio {
namespace {

const char* MimeType(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".woff2") return "font/woff2";
  return "application/octet-stream";
}

// Equal strings in a time that does not depend on where they differ.
bool SameToken(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// The bytes of a regular file (false: missing, not a regular file, or unreadable).
bool ReadWholeFile(const std::string& path, std::string* out) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return false;
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return !in.bad();
}

bool IsLoopback(const std::string& address) { return address.rfind("127.", 0) == 0 || address == "localhost"; }

}  // namespace

std::string WebServerOptions::Check() const {
  if (bind.empty()) return "bind: empty; expected an IPv4 address such as 127.0.0.1";
  for (char ch : bind)
    if (!(std::isdigit(static_cast<unsigned char>(ch)) || ch == '.'))
      return "bind \"" + bind + "\": expected an IPv4 address such as 127.0.0.1 or 0.0.0.0";
  if (port < 0 || port > 65535) return "port " + std::to_string(port) + ": expected 0..65535";
  if (web_root.empty()) return "web_root: empty; expected the folder of the built web app";
  if (bind != "127.0.0.1" && token.empty())
    return "bind " + bind + ": a token is required on any address but 127.0.0.1";
  if (max_clients < 1 || max_clients > 64) return "max_clients " + std::to_string(max_clients) + ": expected 1..64";
  if (send_queue < 2) return "send_queue " + std::to_string(send_queue) + ": expected at least 2";
  if (max_message_bytes < 256) return "max_message_bytes: expected at least 256";
  return "";
}

bool IsServablePath(const std::string& path) {
  if (path.empty() || path[0] != '/' || path.size() > 512) return false;
  size_t start = 1;
  while (start <= path.size()) {
    size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    const std::string segment = path.substr(start, end - start);
    if (segment.empty() || segment[0] == '.') return false;
    for (char ch : segment)
      if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '.' || ch == '_' || ch == '-')) return false;
    start = end + 1;
  }
  return true;
}

std::string RandomToken(int bytes) {
  std::string raw(static_cast<size_t>(bytes), '\0');
  size_t got = 0;
  while (got < raw.size()) {
    const ssize_t n = getrandom(raw.data() + got, raw.size() - got, 0);
    if (n < 0) throw Error(std::string("random token: getrandom failed: ") + std::strerror(errno));
    got += static_cast<size_t>(n);
  }
  static const char* kHex = "0123456789abcdef";
  std::string hex;
  for (unsigned char b : raw) {
    hex += kHex[b >> 4];
    hex += kHex[b & 15];
  }
  return hex;
}

OutMessagePtr TextMessage(std::string text, bool droppable) {
  auto m = std::make_shared<OutMessage>();
  m->binary = false;
  m->data = std::move(text);
  m->droppable = droppable;
  return m;
}

OutMessagePtr BinaryMessage(std::string bytes, bool droppable) {
  auto m = std::make_shared<OutMessage>();
  m->binary = true;
  m->data = std::move(bytes);
  m->droppable = droppable;
  return m;
}

struct Client {
  int id = 0;
  mg_connection* conn = nullptr;
  std::string address;
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<OutMessagePtr> queue;           // under mutex
  bool closing = false;                      // under mutex: the connection is going away
  bool broken = false;                       // under mutex: a write failed; nothing more is sent
  int64_t sent = 0, dropped = 0, bytes = 0;  // under mutex
  std::thread sender;

  // The sender thread: writes queued messages in order; a write may block on a slow browser.
  void SendLoop() {
    for (;;) {
      OutMessagePtr m;
      {
        std::unique_lock<std::mutex> lock(mutex);
        wake.wait(lock, [this] { return closing || (!broken && !queue.empty()); });
        if (closing) return;
        m = std::move(queue.front());
        queue.pop_front();
      }
      const int n = mg_websocket_write(
          conn, m->binary ? MG_WEBSOCKET_OPCODE_BINARY : MG_WEBSOCKET_OPCODE_TEXT, m->data.data(), m->data.size());
      std::lock_guard<std::mutex> lock(mutex);
      if (n <= 0) {
        broken = true;
        dropped += static_cast<int64_t>(queue.size()) + 1;
        queue.clear();
      } else {
        ++sent;
        bytes += static_cast<int64_t>(m->data.size());
      }
    }
  }

  // Queues `m`; a full queue drops it, or (undroppable) the oldest droppable message instead.
  bool Push(const OutMessagePtr& m, int capacity) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (closing || broken) {
        ++dropped;
        return false;
      }
      if (static_cast<int>(queue.size()) >= capacity) {
        bool made_room = false;
        if (!m->droppable) {
          for (auto it = queue.begin(); it != queue.end(); ++it) {
            if ((*it)->droppable) {
              queue.erase(it);
              made_room = true;
              break;
            }
          }
        }
        ++dropped;
        if (!made_room) return false;
      }
      queue.push_back(m);
    }
    wake.notify_one();
    return true;
  }
};

struct WebServer::Impl {
  WebServerOptions options;
  ConnectHandler on_connect;
  ReceiveHandler on_receive;
  mg_context* ctx = nullptr;
  int port = 0;
  mutable std::mutex mutex;
  std::map<int, std::shared_ptr<Client>> clients;  // under mutex
  int next_id = 1;                                 // under mutex
  int64_t served = 0;                              // under mutex
  int pending = 0;                                 // under mutex: accepted, not yet ready
  std::string last_log;                            // under mutex: civetweb's last log line

  // Connections and messages are handed to the handlers on one dispatcher thread (a normal stack,
  // and the handlers never run concurrently), in order.
  struct Event {
    int client = 0;
    bool connect = false;
    std::string text;
  };
  std::mutex event_mutex;
  std::condition_variable event_wake;
  std::deque<Event> events;  // under event_mutex
  bool events_stop = false;  // under event_mutex
  std::thread dispatcher;
  static constexpr size_t kMaxEvents = 256;

  bool Post(Event e) {
    {
      std::lock_guard<std::mutex> lock(event_mutex);
      if (events.size() >= kMaxEvents) return false;
      events.push_back(std::move(e));
    }
    event_wake.notify_one();
    return true;
  }

  void DispatchLoop() {
    for (;;) {
      Event e;
      {
        std::unique_lock<std::mutex> lock(event_mutex);
        event_wake.wait(lock, [this] { return events_stop || !events.empty(); });
        if (events_stop) return;
        e = std::move(events.front());
        events.pop_front();
      }
      if (e.connect) {
        if (on_connect) on_connect(e.client);
      } else if (on_receive) {
        on_receive(e.client, e.text);
      }
    }
  }

  bool TokenOk(const mg_request_info* info) const {
    if (options.token.empty()) return true;
    if (!info->query_string) return false;
    char value[128] = {0};
    const int n = mg_get_var(info->query_string, std::strlen(info->query_string), "token", value, sizeof(value));
    return n > 0 && SameToken(value, options.token);
  }

  // On the loopback address, the Host header must name it (a page of another site that rebinds its
  // DNS name to 127.0.0.1 is refused).
  bool HostOk(const mg_connection* conn) const {
    if (!IsLoopback(options.bind)) return true;
    const char* host = mg_get_header(conn, "Host");
    if (!host) return false;
    std::string h = host;
    const size_t colon = h.rfind(':');
    if (colon != std::string::npos) h = h.substr(0, colon);
    return h == "localhost" || h.rfind("127.", 0) == 0;
  }

  // civetweb's worker threads have 100 KiB of stack, most of it used before a handler runs: the
  // handlers build their answers on the heap and write them with mg_write only.
  static int Reply(mg_connection* conn, int code, const std::string& type, const std::string& body, bool head) {
    const char* reason = code == 200   ? "OK"
                         : code == 403 ? "Forbidden"
                         : code == 404 ? "Not Found"
                                       : "Method Not Allowed";
    auto out =
        std::make_unique<std::string>("HTTP/1.1 " + std::to_string(code) + " " + reason + "\r\nContent-Type: " + type +
                                      "\r\nContent-Length: " + std::to_string(body.size()) +
                                      "\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\n"
                                      "Connection: close\r\n\r\n");
    if (!head) *out += body;
    mg_write(conn, out->data(), out->size());
    return code;
  }

  int ServeFile(mg_connection* conn) {
    const mg_request_info* info = mg_get_request_info(conn);
    const bool head = std::strcmp(info->request_method, "HEAD") == 0;
    if (!HostOk(conn)) return Reply(conn, 403, "text/plain", "Forbidden: unexpected Host header\n", head);
    if (std::strcmp(info->request_method, "GET") != 0 && !head)
      return Reply(conn, 405, "text/plain", "Only GET\n", false);
    auto path = std::make_unique<std::string>(info->local_uri_raw ? info->local_uri_raw : "/");
    if (*path == "/") *path = "/index.html";
    if (*path == "/index.html" && !TokenOk(info))
      return Reply(conn, 403, "text/plain", "Forbidden: open the URL with the token glint studio printed\n", head);
    if (!IsServablePath(*path)) return Reply(conn, 404, "text/plain", "Not found\n", head);
    auto file = std::make_unique<std::string>(options.web_root + *path);
    auto body = std::make_unique<std::string>();
    if (!ReadWholeFile(*file, body.get())) return Reply(conn, 404, "text/plain", "Not found\n", head);
    return Reply(conn, 200, MimeType(*path), *body, head);
  }

  int Connect(const mg_connection* conn) {
    const mg_request_info* info = mg_get_request_info(conn);
    if (!HostOk(conn) || !TokenOk(info)) return 1;
    std::lock_guard<std::mutex> lock(mutex);
    if (static_cast<int>(clients.size()) + pending >= options.max_clients) return 1;
    ++pending;
    return 0;
  }

  void Ready(mg_connection* conn) {
    auto client = std::make_shared<Client>();
    client->conn = conn;
    client->address = mg_get_request_info(conn)->remote_addr;
    {
      std::lock_guard<std::mutex> lock(mutex);
      --pending;
      client->id = next_id++;
      ++served;
      clients[client->id] = client;
    }
    mg_set_user_connection_data(conn, client.get());
    Client* raw = client.get();
    client->sender = std::thread([raw] { raw->SendLoop(); });
    Post({client->id, true, {}});
  }

  int Data(mg_connection* conn, int bits, char* data, size_t length) {
    auto* client = static_cast<Client*>(mg_get_user_connection_data(conn));
    if (!client) return 1;
    const int opcode = bits & 0x0f;
    const bool final = (bits & 0x80) != 0;
    if (opcode == MG_WEBSOCKET_OPCODE_CONNECTION_CLOSE) return 0;
    if (opcode == MG_WEBSOCKET_OPCODE_PING || opcode == MG_WEBSOCKET_OPCODE_PONG) return 1;
    std::string error;
    if (opcode != MG_WEBSOCKET_OPCODE_TEXT || !final)
      error = "only unfragmented text (JSON) messages are accepted";
    else if (length > static_cast<size_t>(options.max_message_bytes))
      error = "message of " + std::to_string(length) + " bytes; at most " + std::to_string(options.max_message_bytes);
    if (!error.empty()) {
      client->Push(TextMessage("{\"type\":\"error\",\"message\":\"" + error + "\"}"), options.send_queue);
      return 1;
    }
    if (!Post({client->id, false, std::string(data, length)}))
      client->Push(TextMessage("{\"type\":\"error\",\"message\":\"server busy: message dropped\"}"),
                   options.send_queue);
    return 1;
  }

  void Close(const mg_connection* conn) {
    auto* raw = static_cast<Client*>(mg_get_user_connection_data(conn));
    if (!raw) return;
    std::shared_ptr<Client> client;
    {
      std::lock_guard<std::mutex> lock(mutex);
      auto it = clients.find(raw->id);
      if (it == clients.end()) return;
      client = it->second;
      clients.erase(it);
    }
    {
      std::lock_guard<std::mutex> lock(client->mutex);
      client->closing = true;
    }
    client->wake.notify_all();
    if (client->sender.joinable()) client->sender.join();
  }
};

WebServer::WebServer(const WebServerOptions& options, ConnectHandler on_connect, ReceiveHandler on_receive)
    : impl_(std::make_unique<Impl>()) {
  const std::string why = options.Check();
  if (!why.empty()) throw Error("glint studio: " + why);
  if (!std::filesystem::is_regular_file(std::filesystem::path(options.web_root) / "index.html"))
    throw Error("glint studio: " + options.web_root + "/index.html: missing; build the web app (cmake --build build)");
  Impl& m = *impl_;
  m.options = options;
  m.on_connect = std::move(on_connect);
  m.on_receive = std::move(on_receive);
  mg_init_library(MG_FEATURES_WEBSOCKET);
  const std::string ports = options.bind + ":" + std::to_string(options.port);
  const std::string threads = std::to_string(options.max_clients + 4);
  const char* config[] = {"listening_ports",
                          ports.c_str(),
                          "num_threads",
                          threads.c_str(),
                          "enable_websocket_ping_pong",
                          "yes",
                          "websocket_timeout_ms",
                          "10000",
                          "request_timeout_ms",
                          "10000",
                          "tcp_nodelay",
                          "1",
                          "enable_directory_listing",
                          "no",
                          nullptr};
  mg_callbacks callbacks{};
  callbacks.log_message = [](const mg_connection* conn, const char* message) {
    auto* impl = static_cast<Impl*>(mg_get_user_data(mg_get_context(conn)));
    if (impl) {
      std::lock_guard<std::mutex> lock(impl->mutex);
      impl->last_log = message;
    }
    return 1;
  };
  m.dispatcher = std::thread([&m] { m.DispatchLoop(); });
  m.ctx = mg_start(&callbacks, &m, config);
  if (!m.ctx) {
    StopDispatcher();
    throw Error("glint studio: cannot listen on " + ports + " (in use, or not an address of this host)");
  }
  mg_set_request_handler(
      m.ctx, "/", [](mg_connection* conn, void* data) { return static_cast<Impl*>(data)->ServeFile(conn); }, &m);
  mg_set_websocket_handler(
      m.ctx,
      "/ws",
      [](const mg_connection* conn, void* data) { return static_cast<Impl*>(data)->Connect(conn); },
      [](mg_connection* conn, void* data) { static_cast<Impl*>(data)->Ready(conn); },
      [](mg_connection* conn, int bits, char* d, size_t n, void* data) {
        return static_cast<Impl*>(data)->Data(conn, bits, d, n);
      },
      [](const mg_connection* conn, void* data) { static_cast<Impl*>(data)->Close(conn); },
      &m);
  mg_server_port list[4];
  const int n = mg_get_server_ports(m.ctx, 4, list);
  m.port = n > 0 ? list[0].port : options.port;
}

void WebServer::StopDispatcher() {
  {
    std::lock_guard<std::mutex> lock(impl_->event_mutex);
    impl_->events_stop = true;
  }
  impl_->event_wake.notify_all();
  if (impl_->dispatcher.joinable()) impl_->dispatcher.join();
}

WebServer::~WebServer() {
  if (impl_->ctx) mg_stop(impl_->ctx);  // closes every connection (Close joins its sender)
  StopDispatcher();
}

int WebServer::port() const { return impl_->port; }

bool WebServer::Send(int client, const OutMessagePtr& message) {
  std::shared_ptr<Client> c;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    auto it = impl_->clients.find(client);
    if (it == impl_->clients.end()) return false;
    c = it->second;
  }
  return c->Push(message, impl_->options.send_queue);
}

void WebServer::Broadcast(const OutMessagePtr& message) {
  std::vector<std::shared_ptr<Client>> all;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (const auto& [id, c] : impl_->clients) all.push_back(c);
  }
  for (const auto& c : all) c->Push(message, impl_->options.send_queue);
}

int WebServer::NumClients() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return static_cast<int>(impl_->clients.size());
}

std::vector<ClientStats> WebServer::Clients() const {
  std::vector<std::shared_ptr<Client>> all;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    for (const auto& [id, c] : impl_->clients) all.push_back(c);
  }
  std::vector<ClientStats> out;
  for (const auto& c : all) {
    std::lock_guard<std::mutex> lock(c->mutex);
    out.push_back({c->id, c->address, c->sent, c->dropped, c->bytes, static_cast<int>(c->queue.size())});
  }
  return out;
}

int64_t WebServer::ClientsServed() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->served;
}

}  // namespace glint::studio
