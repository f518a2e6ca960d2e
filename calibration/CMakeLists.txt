# calibration/: intrinsics from boards, multi-camera board and wand calibration refined with Ceres,
# floor and origin, calibration reports, and the calibration workflow (calibration_session.h: wand and
# L-frame blobs from recordings or the renderer, through the calibration). Above capture/, which it uses.
file(GLOB GLINT_CALIBRATION_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_glint_library(glint_calibration
  SOURCES ${GLINT_CALIBRATION_SOURCES}
  DEPS glint_capture glint_geometry glint_core
  PRIVATE_DEPS ${OpenCV_LIBS} Ceres::ceres nlohmann_json::nlohmann_json)
