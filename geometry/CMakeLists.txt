# geometry/: the math under everything that estimates: DLT and robust triangulation, the similarity /
# rigid fit of two point sets, SO(3) helpers, epipolar geometry, robust statistics. Only core below it.
file(GLOB GLINT_GEOMETRY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_glint_library(glint_geometry
  SOURCES ${GLINT_GEOMETRY_SOURCES}
  DEPS glint_core Eigen3::Eigen)
