#pragma once
// The HTTP and WebSocket server of glint studio, over civetweb (Debian's libcivetweb-dev): the built
// web app's files from one folder, and one WebSocket endpoint (/ws, RFC 6455) per connected browser.
//
// Sending never blocks the caller: every client has its own bounded queue of messages and its own
// sender thread; a message that finds the queue full is dropped and counted (a picture), so a slow
// or stalled browser costs the caller one failed push. Messages are shared between clients (one
// encoding, many sends).
//
// Security: binds one address (127.0.0.1 by default); a non-empty token is then required as
// `?token=...` on the page and on /ws (403 otherwise). A request's path is served only when it is a
// plain name below the web folder (letters, digits, '.', '_', '-' and '/', no "..", no hidden
// names); anything else is 404. Messages from a browser are handed to the receive handler as text
// (binary, fragmented or oversized messages are refused with an error message to that client).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace glint::studio {

struct WebServerOptions {
  std::string bind = "127.0.0.1";  // listening address (IPv4)
  int port = 8080;                 // TCP port; 0: any free port (port() tells which)
  std::string web_root;            // folder of the built web app (index.html, assets/)
  std::string token;               // non-empty: required as ?token= on the page and /ws
  int max_clients = 8;             // WebSocket connections at once; more are refused
  int send_queue = 32;             // messages waiting per client; more are dropped (counted)
  int max_message_bytes = 65536;   // largest message accepted from a browser

  std::string Check() const;  // empty if usable, else what is wrong, in words
};

// A message to send: text (JSON) or binary (a picture), shared by every client it goes to.
struct OutMessage {
  bool binary = false;
  std::string data;
  bool droppable = true;  // false: a reply or state that must not be dropped for a picture (it may
                          // still be dropped when the queue is full of undroppable messages)
};
using OutMessagePtr = std::shared_ptr<const OutMessage>;

struct ClientStats {
  int id = 0;
  std::string address;
  int64_t sent = 0;     // messages written to the socket
  int64_t dropped = 0;  // messages dropped because the queue was full
  int64_t bytes = 0;    // bytes written
  int queued = 0;       // messages waiting now
};

class WebServer {
 public:
  using ConnectHandler = std::function<void(int client)>;                      // a browser connected
  using ReceiveHandler = std::function<void(int client, const std::string&)>;  // a text message

  // Starts listening. Throws glint::Error naming the address and port when it cannot (in use, bad
  // address), or when the options fail Check(). Handlers run one at a time, in order, on the
  // server's dispatcher thread (a flood of more than 256 waiting messages is refused).
  WebServer(const WebServerOptions& options, ConnectHandler on_connect, ReceiveHandler on_receive);
  ~WebServer();
  WebServer(const WebServer&) = delete;
  WebServer& operator=(const WebServer&) = delete;

  int port() const;  // the port listened on

  // Queues a message for one client (false: no such client, or dropped) or for every client.
  bool Send(int client, const OutMessagePtr& message);
  void Broadcast(const OutMessagePtr& message);

  int NumClients() const;
  std::vector<ClientStats> Clients() const;
  int64_t ClientsServed() const;  // connections accepted since the start

 private:
  void StopDispatcher();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Convenience: a shared text / binary message.
OutMessagePtr TextMessage(std::string text, bool droppable = false);
OutMessagePtr BinaryMessage(std::string bytes, bool droppable = true);

// A random token of `bytes` bytes as hex, from the kernel's random source (getrandom).
std::string RandomToken(int bytes = 16);

// True when `path` (a URL path without query) names a file that may be served from a web folder:
// starts with '/', only [A-Za-z0-9._/-], no empty, "." or ".." segment, no segment starting with '.'.
bool IsServablePath(const std::string& path);

}  // namespace glint::studio
