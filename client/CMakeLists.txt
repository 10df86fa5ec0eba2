# Client side: CPU skinning (skinning/), the client library (lib/), the viewer (view/).
foreach(sub skinning lib view)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt")
    add_subdirectory(${sub})
  endif()
endforeach()
