file(GLOB GLINT_LIVE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
if(GLINT_LIVE_TESTS)
  add_glint_test(live_test SOURCES ${GLINT_LIVE_TESTS}
    DEPS glint_live glint_predict glint_reconstruct glint_capture glint_core PkgConfig::LIBLO)
  target_compile_definitions(live_test PRIVATE GLINT_PEERS_DIR="${GLINT_PEERS}")
endif()
