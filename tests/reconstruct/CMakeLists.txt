file(GLOB_RECURSE GLINT_RECONSTRUCT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
if(GLINT_RECONSTRUCT_TESTS)
  add_glint_test(reconstruct_test SOURCES ${GLINT_RECONSTRUCT_TESTS}
    DEPS glint_reconstruct glint_predict glint_calibration glint_capture glint_core ${OpenCV_LIBS})
endif()
