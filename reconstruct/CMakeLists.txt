# reconstruct/: undistorted rays, multi-view correspondence, triangulation, tracking with persistent IDs,
# rigid bodies, and the offline pipeline over recorded footage.
file(GLOB GLINT_RECONSTRUCT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_glint_library(glint_reconstruct
  SOURCES ${GLINT_RECONSTRUCT_SOURCES}
  DEPS glint_capture glint_geometry glint_core
  PRIVATE_DEPS ${OpenCV_LIBS} nlohmann_json::nlohmann_json Threads::Threads)
