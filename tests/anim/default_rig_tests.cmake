# Tests of the generated default character (anim/default_rig), through the real importer and
# runtime jobs. The export test also runs the `posecast` tool and the Khronos validator (node).
if(TARGET posecast_default_rig AND TARGET posecast_anim_import)
  foreach(part math mesh clips export)
    list(APPEND POSECAST_ANIM_TEST_SOURCES ${CMAKE_CURRENT_LIST_DIR}/default_rig_${part}_test.cc)
  endforeach()
  list(APPEND POSECAST_ANIM_TEST_LIBS posecast_default_rig posecast_anim_import
       posecast::protocol nlohmann_json::nlohmann_json)
endif()
