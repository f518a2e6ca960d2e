# studio/: glint studio, the browser UI's server side: an HTTP + WebSocket server (civetweb), the
# JSON/picture protocol, the picture encoder tapped off the live pipeline, recorded-footage review.
# Above live/ in the layer order (it runs a LivePipeline); apps/ stays a thin layer over it.
file(GLOB GLINT_STUDIO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_glint_library(glint_studio
  SOURCES ${GLINT_STUDIO_SOURCES}
  DEPS glint_live glint_predict glint_reconstruct glint_calibration glint_nodes glint_capture glint_core Threads::Threads
  PRIVATE_DEPS civetweb::civetweb nlohmann_json::nlohmann_json ${OpenCV_LIBS})

# The web app (studio/web/: vite + three.js), built into the build folder and served from there by
# the glint binary. npm ci runs again when the lock file changes, the build when a web source does.
set(GLINT_STUDIO_WEB ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(GLINT_STUDIO_DIST ${CMAKE_CURRENT_BINARY_DIR}/web)
find_program(NPM_PROGRAM npm REQUIRED)
file(GLOB_RECURSE GLINT_STUDIO_WEB_SOURCES CONFIGURE_DEPENDS ${GLINT_STUDIO_WEB}/src/*)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/npm-ci.stamp
  COMMAND ${NPM_PROGRAM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_CURRENT_BINARY_DIR}/npm-ci.stamp
  WORKING_DIRECTORY ${GLINT_STUDIO_WEB}
  DEPENDS ${GLINT_STUDIO_WEB}/package.json ${GLINT_STUDIO_WEB}/package-lock.json
  COMMENT "studio/web: npm ci")
add_custom_command(OUTPUT ${GLINT_STUDIO_DIST}/index.html
  COMMAND ${NPM_PROGRAM} run --silent build -- --outDir ${GLINT_STUDIO_DIST} --emptyOutDir --logLevel warn
  WORKING_DIRECTORY ${GLINT_STUDIO_WEB}
  DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/npm-ci.stamp ${GLINT_STUDIO_WEB_SOURCES} ${GLINT_STUDIO_WEB}/index.html
          ${GLINT_STUDIO_WEB}/vite.config.js
  COMMENT "studio/web: vite build")
add_custom_target(glint_studio_web ALL DEPENDS ${GLINT_STUDIO_DIST}/index.html)
add_dependencies(glint_studio glint_studio_web)
target_compile_definitions(glint_studio PRIVATE GLINT_STUDIO_WEB_DIR="${GLINT_STUDIO_DIST}")
