# Each fuzz target is one source defining LLVMFuzzerTestOneInput, with a kept corpus in
# corpus/<name>/ and, in corpus/<name>.reach, what each seed is for (fuzz_reach.h). POSECAST_FUZZ
# builds (clang) link each target with libFuzzer for .ci/fuzz. Normal builds compile every
# target once into one replay executable (fuzz_replay, the entry point renamed per target) and
# register one ctest per target that replays its corpus and checks each seed still reaches the
# code it was made for.
set(POSECAST_FUZZ_TARGETS "" CACHE INTERNAL "")
set(POSECAST_FUZZ_LIBS "")

# posecast_add_fuzzer(NAME LIBS lib...) — source is ${NAME}.cc, corpus corpus/${NAME}/
function(posecast_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  if(POSECAST_FUZZ)
    add_executable(${name} ${name}.cc)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    posecast_defaults(${name})
    target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  else()
    set_source_files_properties(${name}.cc PROPERTIES
                                COMPILE_DEFINITIONS "LLVMFuzzerTestOneInput=PosecastFuzz_${name}")
    set(POSECAST_FUZZ_LIBS ${POSECAST_FUZZ_LIBS} ${ARG_LIBS} PARENT_SCOPE)
  endif()
  set(POSECAST_FUZZ_TARGETS "${POSECAST_FUZZ_TARGETS};${name}" CACHE INTERNAL "")
endfunction()

file(GLOB POSECAST_FUZZ_LISTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cmake")
foreach(list ${POSECAST_FUZZ_LISTS})
  include(${list})
endforeach()

if(NOT POSECAST_FUZZ)
  set(names ${POSECAST_FUZZ_TARGETS})
  list(REMOVE_ITEM names "")
  set(table "")
  set(sources "")
  foreach(name ${names})
    string(APPEND table "POSECAST_FUZZ_TARGET(${name})\n")
    list(APPEND sources ${name}.cc)
  endforeach()
  file(CONFIGURE OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/fuzz_targets.inc" CONTENT "${table}")
  add_executable(fuzz_replay replay_main.cc ${sources})
  posecast_defaults(fuzz_replay)
  target_include_directories(fuzz_replay PRIVATE "${CMAKE_CURRENT_BINARY_DIR}")
  list(REMOVE_DUPLICATES POSECAST_FUZZ_LIBS)
  target_link_libraries(fuzz_replay PRIVATE ${POSECAST_FUZZ_LIBS})
  # Seeds for the protocol targets' predicted model matrix (make_protocol_seeds.cc), on demand.
  add_executable(make_protocol_seeds EXCLUDE_FROM_ALL make_protocol_seeds.cc)
  posecast_defaults(make_protocol_seeds)
  target_link_libraries(make_protocol_seeds PRIVATE posecast_protocol)
  foreach(name ${names})
    set(corpus "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}")
    add_test(NAME ${name}_corpus
             COMMAND fuzz_replay --target ${name} --reach "${corpus}.reach" "${corpus}")
  endforeach()
endif()
