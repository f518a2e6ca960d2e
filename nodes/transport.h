#pragma once
// ZeroMQ plumbing shared by the node's and the host's side (included by nodes/*.cc only: ZeroMQ
// types stay out of the public headers): the process's context and the socket options both sides
// set (docs/nodes.md, Transport).

#include <string>

#include <zmq.hpp>

namespace glint::nodes {

// One ZeroMQ context per process (its I/O thread serves every socket).
zmq::context_t& Context();

// Linger 0 (closing never waits for the peer), reconnection every 100 ms at most 500 ms apart,
// heartbeats every 250 ms with a 1 s timeout (a link that went silent is noticed and re-dialled).
void SetCommonOptions(zmq::socket_t& socket, int send_hwm, int receive_hwm);

// zmq::poll for at most `timeout_ms`; false when a signal interrupted it (EINTR: glint node's SIGTERM,
// glint live's Ctrl-C), which would otherwise throw out of the serving loop.
bool Poll(zmq::pollitem_t* items, int count, int timeout_ms);

// The payload of a message as bytes.
inline const uint8_t* Bytes(const zmq::message_t& m) { return static_cast<const uint8_t*>(m.data()); }

}  // namespace glint::nodes
