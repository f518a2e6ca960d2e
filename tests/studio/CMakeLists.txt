file(GLOB GLINT_STUDIO_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_glint_test(studio_test SOURCES ${GLINT_STUDIO_TESTS}
  DEPS glint_studio glint_live glint_core nlohmann_json::nlohmann_json)

# The page in a real browser (Debian's chromium through Playwright) against `glint studio` on a
# rendered recording: studio/web/test/studio.test.mjs. About 40 s.
find_program(NODE_PROGRAM node REQUIRED)
add_test(NAME studio_browser
  COMMAND ${NODE_PROGRAM} --test --test-reporter=spec test/
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/studio/web)
# It replays in real time, as the interop tests do: never at the same time as them (RESOURCE_LOCK).
set_tests_properties(studio_browser PROPERTIES TIMEOUT 180 RESOURCE_LOCK glint_realtime_replay
  ENVIRONMENT "GLINT_BIN=$<TARGET_FILE:glint>;GLINT_STUDIO_SCREENSHOT=${PROJECT_BINARY_DIR}/studio/studio.png")
