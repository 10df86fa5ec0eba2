# Command lines: the conventions in cli/ (in process), and posecast, posecastd and posecast-view
# run as built (flags, outputs, exit statuses, import warnings on stderr).
posecast_add_test(cli_command_line_test SOURCES command_line_test.cc LIBS posecast::cli)
if(TARGET posecast AND TARGET posecastd AND TARGET posecast-view)
  posecast_add_test(cli_programs_test SOURCES programs_test.cc import_warnings_test.cc
                    LIBS nlohmann_json::nlohmann_json)
  add_dependencies(cli_programs_test posecast posecastd posecast-view)
endif()
