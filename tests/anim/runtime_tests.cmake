# Runtime job tests (anim/*_job.cc, skeleton.cc, clip.cc): hand-built rigs, no importer.
foreach(name sampling_job blending_job local_to_model_job palette_job skeleton clip allocation)
  list(APPEND POSECAST_ANIM_TEST_SOURCES ${CMAKE_CURRENT_LIST_DIR}/${name}_test.cc)
endforeach()
