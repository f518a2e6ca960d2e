# The glint command on the faults campaign's inputs (../shared/data/faults, issue 17): each must end
# at once with a clear message (the regular expression), never after minutes of work.
set(GLINT_FAULTS "${GLINT_DATA}/faults")
if(EXISTS "${GLINT_FAULTS}")
  # A motion beyond float range is refused before rendering, not when its truth.c3d is written.
  add_test(NAME cli.synth_motion_beyond_float
           COMMAND glint synth --motion ${GLINT_FAULTS}/c3d_b4_data_big_xyz.c3d --frames 2 --force
                   --out ${CMAKE_CURRENT_BINARY_DIR}/synth_beyond_float)
  set_tests_properties(cli.synth_motion_beyond_float PROPERTIES
                       PASS_REGULAR_EXPRESSION "cannot be rendered, its truth would not fit a C3D file" TIMEOUT 30)
endif()

# Output paths are checked before a take starts (issue 17 item 3), the refined rig's too.
add_test(NAME cli.live_refined_rig_folder_missing
         COMMAND glint live --rig ${PROJECT_SOURCE_DIR}/data/rigs/ring4.json --refined-rig /nonexistent-folder/rig.json)
set_tests_properties(cli.live_refined_rig_folder_missing PROPERTIES
                     PASS_REGULAR_EXPRESSION "--refined-rig /nonexistent-folder/rig.json: the folder /nonexistent-folder does not exist"
                     TIMEOUT 30)
