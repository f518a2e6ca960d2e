file(GLOB_RECURSE GLINT_CAPTURE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
# The Aravis tests run fake GigE Vision cameras, each test process in its own private network
# namespace (live/private_network.cc), so they need no port lock.
file(GLOB GLINT_ARAVIS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/live/aravis_*_test.cc)
list(REMOVE_ITEM GLINT_CAPTURE_TESTS ${GLINT_ARAVIS_TESTS})
# Test helpers of the live-capture tests: the user-space V4L2 stand-in.
add_glint_test(capture_test SOURCES ${GLINT_CAPTURE_TESTS}
  ${CMAKE_CURRENT_SOURCE_DIR}/live/v4l2_fake_device.cc
  DEPS glint_capture glint_calibration glint_core ${OpenCV_LIBS})
target_include_directories(capture_test PRIVATE ${V4L2_INCLUDE_DIR})
add_glint_test(capture_aravis_test SOURCES ${GLINT_ARAVIS_TESTS}
  ${CMAKE_CURRENT_SOURCE_DIR}/live/private_network.cc
  DEPS glint_capture glint_core PkgConfig::ARAVIS)

# Aravis's standalone fake camera (a separate process) against glint live and arv-camera-test, in a
# network namespace of the test's own. Real-time: it holds the replay lock.
find_program(GLINT_PYTHON3 NAMES python3 REQUIRED)
add_test(NAME capture.aravis_standalone
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/aravis_standalone_test.py --glint $<TARGET_FILE:glint>)
set_tests_properties(capture.aravis_standalone PROPERTIES TIMEOUT 120 SKIP_REGULAR_EXPRESSION "SKIPPED"
                     RESOURCE_LOCK glint_realtime_replay)
# The same with 3 cameras, each in a network namespace of its own behind a veth pair.
add_test(NAME capture.aravis_standalone_netns
         COMMAND ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/aravis_standalone_test.py --glint $<TARGET_FILE:glint>
                 --netns 3)
set_tests_properties(capture.aravis_standalone_netns PROPERTIES TIMEOUT 120 SKIP_REGULAR_EXPRESSION "SKIPPED"
                     RESOURCE_LOCK glint_realtime_replay)
