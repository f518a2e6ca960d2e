file(GLOB GLINT_STUDIO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_glint_test(studio_test SOURCES ${GLINT_STUDIO_TESTS}
  DEPS glint_studio glint_live glint_core nlohmann_json::nlohmann_json)

# The page in a real browser (Debian's chromium through Playwright) against `glint studio` on a
# rendered recording: studio/web/test/studio.test.mjs. About a minute on a quiet machine.
find_program(NODE_PROGRAM node REQUIRED)
add_test(NAME studio_browser
  COMMAND ${NODE_PROGRAM} --test --test-reporter=spec test/studio.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/studio/web)
# It replays in real time, as the interop tests do: never at the same time as them (RESOURCE_LOCK).
set_tests_properties(studio_browser PROPERTIES TIMEOUT 300 RESOURCE_LOCK glint_realtime_replay
  ENVIRONMENT "GLINT_BIN=$<TARGET_FILE:glint>;GLINT_STUDIO_SCREENSHOT=${PROJECT_BINARY_DIR}/studio/studio.png")

# The calibration wizard against `glint studio` replaying a rendered wand take and then an L-frame:
# coverage, calibration, floor, save, compared with `glint calibrate wand` (studio/web/test/wizard.test.mjs).
add_test(NAME studio_browser_wizard
  COMMAND ${NODE_PROGRAM} --test --test-reporter=spec test/wizard.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/studio/web)
set_tests_properties(studio_browser_wizard PROPERTIES TIMEOUT 240 RESOURCE_LOCK glint_realtime_replay
  ENVIRONMENT "GLINT_BIN=$<TARGET_FILE:glint>;GLINT_STUDIO_WIZARD_SCREENSHOT=${PROJECT_BINARY_DIR}/studio/wizard.png")

# Board calibration through the page on a rendered board take (`glint synth --scene board`), compared
# with `glint calibrate board` on the same take and with the truth (studio/web/test/board.test.mjs).
add_test(NAME studio_browser_board
  COMMAND ${NODE_PROGRAM} --test --test-reporter=spec test/board.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/studio/web)
set_tests_properties(studio_browser_board PROPERTIES TIMEOUT 180 RESOURCE_LOCK glint_realtime_replay
  ENVIRONMENT "GLINT_BIN=$<TARGET_FILE:glint>;GLINT_STUDIO_BOARD_SCREENSHOT=${PROJECT_BINARY_DIR}/studio/board.png")

# A camera bumped mid-take (glint synth --bump): the page shows
# it moved within 5 s, back in use, and saves the refined rig (studio/web/test/drift.test.mjs).
add_test(NAME studio_browser_drift
  COMMAND ${NODE_PROGRAM} --test --test-reporter=spec test/drift.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/studio/web)
set_tests_properties(studio_browser_drift PROPERTIES TIMEOUT 240 RESOURCE_LOCK glint_realtime_replay
  ENVIRONMENT "GLINT_BIN=$<TARGET_FILE:glint>;GLINT_STUDIO_DRIFT_SCREENSHOTS=${PROJECT_BINARY_DIR}/studio")

# One Aravis fake GigE camera on 127.0.0.1 (real GVCP/GVSP over loopback) for the device tests:
# exposure, gain and frame rate set from the page and read back from the camera; the camera unplugged
# and plugged in again while the page is open (studio/web/test/devices.test.mjs).
add_executable(studio_fake_camera studio_fake_camera.cc)
target_compile_options(studio_fake_camera PRIVATE ${GLINT_WARNINGS})
target_link_libraries(studio_fake_camera PRIVATE glint_capture glint_core)
add_test(NAME studio_browser_devices
  COMMAND ${NODE_PROGRAM} --test --test-reporter=spec test/devices.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/studio/web)
# The fake camera holds 127.0.0.1:3956 (GVCP) outside a private network namespace.
set_tests_properties(studio_browser_devices PROPERTIES TIMEOUT 120 RESOURCE_LOCK "glint_realtime_replay;gvcp_127.0.0.1"
  ENVIRONMENT "GLINT_BIN=$<TARGET_FILE:glint>;GLINT_FAKE_CAMERA=$<TARGET_FILE:studio_fake_camera>")
