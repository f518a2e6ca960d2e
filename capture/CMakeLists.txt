# capture/: camera sources (V4L2, Aravis, recorded footage, the synthetic renderer), blob detection.
file(GLOB_RECURSE GLINT_CAPTURE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_glint_library(glint_capture
  SOURCES ${GLINT_CAPTURE_SOURCES}
  DEPS glint_geometry glint_core
  PRIVATE_DEPS ${OpenCV_LIBS} nlohmann_json::nlohmann_json PkgConfig::ARAVIS)
# V4L2 and Aravis headers are used by capture's .cc files only (never by a public header).
target_include_directories(glint_capture PRIVATE ${V4L2_INCLUDE_DIR})
