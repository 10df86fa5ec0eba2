# Browser client test: node + playwright-core (tests/package.json) driving Debian's chromium
# against a test posecastd with --http. Skips (exit 77) when chromium, node, playwright-core or
# websocketpp are missing, unless CI is set (any non-empty value), where that is a failure.
find_program(POSECAST_NODE node)
set(POSECAST_WEB_MISSING "")
if(NOT POSECAST_NODE)
  set(POSECAST_WEB_MISSING "node is not installed")
elseif(NOT TARGET posecast_web OR NOT TARGET posecastd)
  set(POSECAST_WEB_MISSING "posecastd was built without websocketpp (libwebsocketpp-dev)")
endif()
# The C++ client's decode of the same stream, printed as JSON for the palette comparison.
add_executable(web_palette_probe palette_probe.cc)
posecast_defaults(web_palette_probe)
target_link_libraries(web_palette_probe PRIVATE posecast::client nlohmann_json::nlohmann_json)
if(POSECAST_WEB_MISSING)
  add_test(NAME web_viewer COMMAND sh -c
           "echo 'web_viewer: ${POSECAST_WEB_MISSING}'; [ -n \"$CI\" ] && exit 1; exit 77")
else()
  add_test(NAME web_viewer
           COMMAND "${POSECAST_NODE}" "${CMAKE_CURRENT_SOURCE_DIR}/web_test.mjs"
                   "$<TARGET_FILE:posecastd>" "$<TARGET_FILE:web_palette_probe>"
                   "${CMAKE_CURRENT_BINARY_DIR}/web_viewer.png")
endif()
set_tests_properties(web_viewer PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 180)
