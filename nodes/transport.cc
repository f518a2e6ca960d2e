#include "nodes/transport.h"

#include <cerrno>
#include <chrono>

namespace glint::nodes {

zmq::context_t& Context() {
  static zmq::context_t context(1);
  return context;
}

void SetCommonOptions(zmq::socket_t& socket, int send_hwm, int receive_hwm) {
  socket.set(zmq::sockopt::linger, 0);
  socket.set(zmq::sockopt::sndhwm, send_hwm);
  socket.set(zmq::sockopt::rcvhwm, receive_hwm);
  socket.set(zmq::sockopt::reconnect_ivl, 100);
  socket.set(zmq::sockopt::reconnect_ivl_max, 500);
  socket.set(zmq::sockopt::heartbeat_ivl, 250);
  socket.set(zmq::sockopt::heartbeat_timeout, 1000);
}

bool Poll(zmq::pollitem_t* items, int count, int timeout_ms) {
  try {
    zmq::poll(items, static_cast<size_t>(count), std::chrono::milliseconds(timeout_ms));
    return true;
  } catch (const zmq::error_t& e) {
    if (e.num() != EINTR) throw;
    for (int i = 0; i < count; ++i) items[i].revents = 0;
    return false;
  }
}

}  // namespace glint::nodes
