# capacity_loadgen: one process playing many posecastd viewers (reads frames, acknowledges
# compact blocks, decodes nothing) for tests/bench/capacity.sh, which searches the largest number
# of Fox entities the daemon ticks within the p99 budget. The full search is run by hand (see
# capacity.sh); ctest only runs its short smoke variant (4 entities, 2 viewers, 2 s), which checks
# that frames flow and the figures are read, not the figure itself.
add_executable(capacity_loadgen "${CMAKE_CURRENT_LIST_DIR}/capacity_loadgen.cc")
posecast_defaults(capacity_loadgen)
target_link_libraries(capacity_loadgen PRIVATE posecast::protocol nlohmann_json::nlohmann_json)
if(POSECAST_BUILD_TESTS AND TARGET posecastd)
  add_test(NAME capacity_smoke
           COMMAND bash "${CMAKE_CURRENT_LIST_DIR}/capacity.sh" --smoke
                   --posecastd "$<TARGET_FILE:posecastd>" --loadgen "$<TARGET_FILE:capacity_loadgen>"
                   --shared "${POSECAST_SHARED_DIR}")
  set_tests_properties(capacity_smoke PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()
