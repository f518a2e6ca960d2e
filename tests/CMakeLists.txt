include(GoogleTest)
# One test executable per source folder; tests/<folder>/foo_test.cc tests <folder>/foo.cc.
add_subdirectory(core)
add_subdirectory(capture)
add_subdirectory(predict)
add_subdirectory(calibration)
add_subdirectory(reconstruct)
add_subdirectory(live)
add_subdirectory(studio)
