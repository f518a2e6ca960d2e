file(GLOB GLINT_GEOMETRY_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
# The triangulation tests take their rigs from the synthetic ring layouts (capture/synthetic/).
add_glint_test(geometry_test SOURCES ${GLINT_GEOMETRY_TESTS} DEPS glint_geometry glint_capture glint_core)
