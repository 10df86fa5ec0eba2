# Command lines, one executable: the conventions in cli/ (in process), and posecast, posecastd
# and posecast-view run as built (flags, outputs, exit statuses, import warnings on stderr).
set(sources command_line_test.cc)
set(libs posecast::cli)
set(programs FALSE)
if(TARGET posecast AND TARGET posecastd AND TARGET posecast-view)
  set(programs TRUE)
  list(APPEND sources programs_test.cc import_warnings_test.cc)
  list(APPEND libs nlohmann_json::nlohmann_json)
endif()
posecast_add_test(cli_test SOURCES ${sources} LIBS ${libs})
if(programs)
  add_dependencies(cli_test posecast posecastd posecast-view)
endif()
