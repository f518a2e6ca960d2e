# Interoperability with software Glint did not write: the third-party peers in ../shared/peers (GLINT_PEERS),
# built here from their own folders and never copied. Where a peer is missing the test says so and skips.

find_program(GLINT_PYTHON3 NAMES python3 REQUIRED)

# vrpn/: VRPN's client library and vrpn_print_devices against `glint live --stream vrpn://`.
if(EXISTS "${GLINT_PEERS}/vrpn/CMakeLists.txt")
  add_subdirectory("${GLINT_PEERS}/vrpn" "${CMAKE_BINARY_DIR}/vrpn-peer")
  add_executable(vrpn_test_client vrpn_test_client.cc)
  target_link_libraries(vrpn_test_client PRIVATE vrpn_client)
  add_test(NAME interop.vrpn
           COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/vrpn_interop_test.py --glint $<TARGET_FILE:glint>
                   --print-devices $<TARGET_FILE:vrpn_print_devices> --client $<TARGET_FILE:vrpn_test_client>)
  set_tests_properties(interop.vrpn PROPERTIES TIMEOUT 120 RESOURCE_LOCK glint_realtime_replay)
else()
  add_test(NAME interop.vrpn COMMAND ${CMAKE_COMMAND} -E echo
           "SKIPPED: no VRPN peer at ${GLINT_PEERS}/vrpn (set -DGLINT_PEERS=...)")
  set_tests_properties(interop.vrpn PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED")
endif()

# natnet/: python_natnet (discovery, connect, clock sync, frames) against `glint live --stream natnet://`.
if(EXISTS "${GLINT_PEERS}/natnet/src/natnet/__init__.py")
  add_test(NAME interop.natnet
           COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/natnet_interop_test.py --glint $<TARGET_FILE:glint>
                   --peer ${GLINT_PEERS}/natnet/src)
  set_tests_properties(interop.natnet PROPERTIES TIMEOUT 120 RESOURCE_LOCK glint_realtime_replay)
else()
  add_test(NAME interop.natnet COMMAND ${CMAKE_COMMAND} -E echo
           "SKIPPED: no python_natnet peer at ${GLINT_PEERS}/natnet (set -DGLINT_PEERS=...)")
  set_tests_properties(interop.natnet PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED")
endif()

# liblo's oscdump (liblo-tools) against `glint live --stream osc://` in both dialects.
add_test(NAME interop.osc
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/osc_interop_test.py --glint $<TARGET_FILE:glint>)
set_tests_properties(interop.osc PROPERTIES TIMEOUT 120 SKIP_REGULAR_EXPRESSION "SKIPPED"
                     RESOURCE_LOCK glint_realtime_replay)
