// NodeServerOptions::Check: what glint node's --listen and --host are refused for, before anything binds.

#include "nodes/node_server.h"

#include <string>

#include <gtest/gtest.h>

namespace glint::nodes {
namespace {

std::string ProblemWith(const std::string& listen, const std::string& host = "") {
  NodeServerOptions o;
  o.listen = listen;
  o.host = host;
  return o.Check();
}

TEST(NodeServerOptions, ListenNeedsAPortInRangeOrAnyFreeOne) {
  EXPECT_EQ(ProblemWith("tcp://127.0.0.1:7300"), "");
  EXPECT_EQ(ProblemWith("tcp://127.0.0.1:*"), "");
  EXPECT_EQ(ProblemWith("tcp://127.0.0.1:0"), "");  // ZeroMQ takes 0 as * (endpoint() gives the port)
  EXPECT_EQ(ProblemWith("tcp://[::1]:7300"), "");
  // ZeroMQ would bind 99999 as 34463 (modulo 65536) and say "Invalid argument" for a missing port.
  for (const char* bad : {"tcp://127.0.0.1:99999", "tcp://127.0.0.1:", "tcp://127.0.0.1:x1"}) {
    const std::string why = ProblemWith(bad);
    EXPECT_NE(why.find("--listen"), std::string::npos) << bad << ": " << why;
    EXPECT_NE(why.find("expected 1..65535"), std::string::npos) << bad << ": " << why;
  }
  EXPECT_NE(ProblemWith("tcp://127.0.0.1").find("expected tcp://ADDR:PORT"), std::string::npos);
  EXPECT_NE(ProblemWith("tcp://[::1]").find("expected tcp://ADDR:PORT"), std::string::npos);
  EXPECT_NE(ProblemWith("udp://127.0.0.1:7300").find("--listen"), std::string::npos);
}

TEST(NodeServerOptions, HostMustBeAnAddress) {
  EXPECT_EQ(ProblemWith("tcp://127.0.0.1:7300", "10.0.0.1"), "");
  // The node's sockets are IPv4: an IPv6 host address would never match a peer.
  EXPECT_NE(ProblemWith("tcp://127.0.0.1:7300", "fe80::1").find("IPv4"), std::string::npos);
  // A name never equals a peer address: such a node would serve no host and say nothing.
  const std::string why = ProblemWith("tcp://127.0.0.1:7300", "hostname");
  EXPECT_NE(why.find("--host"), std::string::npos) << why;
  EXPECT_NE(why.find("IPv4 address"), std::string::npos) << why;
}

}  // namespace
}  // namespace glint::nodes
