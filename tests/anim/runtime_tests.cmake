# Runtime job tests (anim/*_job.cc, skeleton.cc, clip.cc): hand-built rigs, no importer.
foreach(name sampling_job blending_job local_to_model_job palette_job skeleton clip allocation capsule
             slerp key_poses)
  list(APPEND POSECAST_ANIM_TEST_SOURCES ${CMAKE_CURRENT_LIST_DIR}/${name}_test.cc)
endforeach()
# Prints the fast slerp's fitted coefficients (anim/slerp.h); a tool, not a test.
add_executable(slerp_fit_tool "${CMAKE_CURRENT_LIST_DIR}/slerp_fit_tool.cc")
posecast_defaults(slerp_fit_tool)
