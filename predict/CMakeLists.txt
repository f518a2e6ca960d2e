# predict/: gap filling (causal predictors, offline fillers, evaluation). Above reconstruct/ in the
# layer order; it uses geometry/align.h (point-set alignment) through that dependency.
file(GLOB GLINT_PREDICT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_glint_library(glint_predict
  SOURCES ${GLINT_PREDICT_SOURCES}
  DEPS glint_reconstruct glint_core Eigen3::Eigen)
