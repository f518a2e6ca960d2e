file(GLOB_RECURSE GLINT_CALIBRATION_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
if(GLINT_CALIBRATION_TESTS)
  add_glint_test(calibration_test SOURCES ${GLINT_CALIBRATION_TESTS}
    DEPS glint_calibration glint_capture glint_core glint_reconstruct ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
endif()
