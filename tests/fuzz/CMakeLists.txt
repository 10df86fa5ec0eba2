# Each fuzz target is one source defining LLVMFuzzerTestOneInput, with a kept corpus in
# corpus/<name>/. Normal builds link it with replay_main.cc and register a ctest that replays the
# corpus; POSECAST_FUZZ builds (clang) link it with libFuzzer for .ci/fuzz.
set(POSECAST_FUZZ_TARGETS "" CACHE INTERNAL "")

# posecast_add_fuzzer(NAME LIBS lib...) — source is ${NAME}.cc, corpus corpus/${NAME}/
function(posecast_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  set(corpus "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}")
  if(POSECAST_FUZZ)
    add_executable(${name} ${name}.cc)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${name} ${name}.cc replay_main.cc)
    add_test(NAME ${name}_corpus COMMAND ${name} "${corpus}")
  endif()
  posecast_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  set(POSECAST_FUZZ_TARGETS "${POSECAST_FUZZ_TARGETS};${name}" CACHE INTERNAL "")
endfunction()

file(GLOB POSECAST_FUZZ_LISTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(list ${POSECAST_FUZZ_LISTS})
  include(${list})
endforeach()
