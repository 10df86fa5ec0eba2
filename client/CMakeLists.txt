# Client side: the command-line conventions every posecast program shares (cli/; here because
# server/ builds on client/, not the reverse), CPU skinning (skinning/), the client library
# (lib/), the viewer (view/).
foreach(sub cli skinning lib view)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt")
    add_subdirectory(${sub})
  endif()
endforeach()
