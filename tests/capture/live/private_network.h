#pragma once
// The Aravis tests run their fake GigE cameras inside a private network namespace, entered before
// main() by a static initialiser in private_network.cc (while the process has one thread). Every test
// process (ctest runs one per test) has its own loopback and its own 127.0.0.1:3956, so these tests
// need no port lock and run in parallel with anything.

#include <string>

namespace glint::testing {

// Empty if the namespace was entered, else why not.
const std::string& PrivateNetworkError();

}  // namespace glint::testing

#define REQUIRE_PRIVATE_NETWORK()                       \
  if (!::glint::testing::PrivateNetworkError().empty()) \
  GTEST_SKIP() << "cannot enter a private network namespace: " << ::glint::testing::PrivateNetworkError()
