file(GLOB GLINT_NODES_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_glint_test(nodes_test SOURCES ${GLINT_NODES_TESTS} DEPS glint_nodes glint_capture glint_core PkgConfig::ZMQ ${OpenCV_LIBS})

# Host and nodes in network namespaces of the test's own, joined by veth pairs (docs/nodes.md).
find_program(GLINT_PYTHON3 NAMES python3 REQUIRED)
add_test(NAME nodes.netns
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/nodes_netns_test.py --glint $<TARGET_FILE:glint>)
# About 1-2 min; it holds the real-time replay lock (its replays are paced in real time).
set_tests_properties(nodes.netns PROPERTIES TIMEOUT 300 SKIP_REGULAR_EXPRESSION "SKIPPED"
                     RESOURCE_LOCK glint_realtime_replay)

# A node's pictures in glint studio, its recording on its own disk (a tmpfs that fills), in user, mount
# and network namespaces of the test's own. About 30 s.
add_test(NAME nodes.pictures_record
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/nodes_pictures_record_test.py --glint $<TARGET_FILE:glint>)
set_tests_properties(nodes.pictures_record PROPERTIES TIMEOUT 300 SKIP_REGULAR_EXPRESSION "SKIPPED"
                     RESOURCE_LOCK glint_realtime_replay)

# glint bench nodes over veth pairs, each node a process in its own network and time namespace
# (issue 18 item 5), and the same with linuxptp's ptp4l (-S) giving the nodes' clocks (item 3). About
# 15 s each; they fail on lost frames or clock errors, not on latency (a loaded machine's).
add_test(NAME nodes.veth_bench
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/nodes_veth_bench.py --glint $<TARGET_FILE:glint>)
add_test(NAME nodes.ptp
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/nodes_veth_bench.py --glint $<TARGET_FILE:glint>
                 --ptp --nodes 2 --duration 8)
# The same with 2 % of the packets on the node links dropped both ways by nftables (numgen random:
# tc netem is not in every kernel, and tc eBPF needs the real root): the clock stays within 100 us
# and every frame not delivered is counted.
add_test(NAME nodes.loss
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/nodes_veth_bench.py --glint $<TARGET_FILE:glint>
                 --loss 2 --nodes 2 --duration 8)
set_tests_properties(nodes.veth_bench nodes.ptp nodes.loss PROPERTIES TIMEOUT 180 SKIP_REGULAR_EXPRESSION "SKIPPED"
                     RESOURCE_LOCK glint_realtime_replay)

# The host's controls to its nodes (protocol v4) with real processes in a network namespace of the
# test's own: glint live --record and the studio's record button record on the nodes' disks (the
# frames counted back), the studio's threshold, mask and device controls reach the node. About 30 s.
add_test(NAME nodes.control
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/nodes_control_test.py --glint $<TARGET_FILE:glint>)
set_tests_properties(nodes.control PROPERTIES TIMEOUT 300 SKIP_REGULAR_EXPRESSION "SKIPPED"
                     RESOURCE_LOCK glint_realtime_replay)
