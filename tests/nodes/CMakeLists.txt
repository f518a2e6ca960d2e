file(GLOB GLINT_NODES_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_glint_test(nodes_test SOURCES ${GLINT_NODES_TESTS} DEPS glint_nodes glint_capture glint_core PkgConfig::ZMQ)

# Host and nodes in network namespaces of the test's own, joined by veth pairs (docs/nodes.md).
find_program(GLINT_PYTHON3 NAMES python3 REQUIRED)
add_test(NAME nodes.netns
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/nodes_netns_test.py --glint $<TARGET_FILE:glint>)
# About 1-2 min; it holds the real-time replay lock (its replays are paced in real time).
set_tests_properties(nodes.netns PROPERTIES TIMEOUT 300 SKIP_REGULAR_EXPRESSION "SKIPPED"
                     RESOURCE_LOCK glint_realtime_replay)
