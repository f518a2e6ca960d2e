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

# Found walking the docs as a new user (session 18): each bad input refused at once, naming the flag.
add_test(NAME cli.studio_refined_rig_folder_missing
         COMMAND glint studio --recording /nonexistent-folder/take --refined-rig /nonexistent-folder/rig.json)
set_tests_properties(cli.studio_refined_rig_folder_missing PROPERTIES
                     PASS_REGULAR_EXPRESSION "--refined-rig /nonexistent-folder/rig.json: the folder /nonexistent-folder does not exist"
                     TIMEOUT 30)
# --record-to is a folder the page's takes go in: a file there was accepted and failed at the first take.
add_test(NAME cli.studio_record_to_is_a_file
         COMMAND glint studio --recording /nonexistent-folder/take --record-to ${PROJECT_SOURCE_DIR}/data/rigs/ring4.json)
set_tests_properties(cli.studio_record_to_is_a_file PROPERTIES
                     PASS_REGULAR_EXPRESSION "--record-to [^ ]*data/rigs/ring4.json: is a file; expected a folder"
                     TIMEOUT 30)
# A body name is part of its pose file's name (OUT.<name>.csv): a / was refused only after the work.
add_test(NAME cli.rigid_body_name_with_slash
         COMMAND glint reconstruct --define-rigid-body a/b --markers M1,M2,M3 /nonexistent-folder/t.c3d --out body.json)
set_tests_properties(cli.rigid_body_name_with_slash PROPERTIES
                     PASS_REGULAR_EXPRESSION "--define-rigid-body: rigid body name \"a/b\": expected a name without /"
                     TIMEOUT 30)
# NaN passes CLI::Range; it was taken as the default.
add_test(NAME cli.fill_max_edge_nan COMMAND glint fill --max-edge nan a.c3d b.c3d)
set_tests_properties(cli.fill_max_edge_nan PROPERTIES
                     PASS_REGULAR_EXPRESSION "--max-edge: expected a finite number in \\[0, 1e\\+06\\], found \"nan\""
                     TIMEOUT 30)
# A wrong focal length was reported as a missing one.
add_test(NAME cli.calibrate_wand_negative_focal
         COMMAND glint calibrate wand /nonexistent-folder/take --focal -5 --out rig.json)
set_tests_properties(cli.calibrate_wand_negative_focal PROPERTIES
                     PASS_REGULAR_EXPRESSION "--focal: expected a finite number in \\[1, 1e\\+06\\], found \"-5\"" TIMEOUT 30)
# A camera field the pipeline reads later ("mirrored", "time_offset_s") was refused without the file's
# name, and glint info did not check it at all.
add_test(NAME cli.info_rig_mirrored_not_boolean COMMAND glint info ${CMAKE_CURRENT_SOURCE_DIR}/rig_mirrored_yes.json)
set_tests_properties(cli.info_rig_mirrored_not_boolean PROPERTIES
                     PASS_REGULAR_EXPRESSION "rig_mirrored_yes.json: rig camera \"cam1\": \"mirrored\" is \"yes\"; expected true"
                     TIMEOUT 30)
# studio and calibrate read the rig the same way (before, studio asked for the first camera's source).
add_test(NAME cli.studio_rig_mirrored_not_boolean COMMAND glint studio --rig ${CMAKE_CURRENT_SOURCE_DIR}/rig_mirrored_yes.json)
set_tests_properties(cli.studio_rig_mirrored_not_boolean PROPERTIES
                     PASS_REGULAR_EXPRESSION "rig_mirrored_yes.json: rig camera \"cam1\": \"mirrored\" is \"yes\"; expected true"
                     TIMEOUT 30)
add_test(NAME cli.calibrate_floor_rig_mirrored_not_boolean
         COMMAND glint calibrate floor ${CMAKE_CURRENT_SOURCE_DIR}/rig_mirrored_yes.json /nonexistent-folder/lframe --out x.json)
set_tests_properties(cli.calibrate_floor_rig_mirrored_not_boolean PROPERTIES
                     PASS_REGULAR_EXPRESSION "rig_mirrored_yes.json: rig camera \"cam1\": \"mirrored\" is \"yes\"; expected true"
                     TIMEOUT 30)
